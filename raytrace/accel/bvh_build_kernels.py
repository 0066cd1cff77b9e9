"""Warp kernels of our BVH builder (see :mod:`raytrace.accel.bvh_build` for the host side).

A top-down binned-SAH build over item boxes. One thread builds one subtree from a task (a range
of the item permutation ``idx``, the parent node and the side it hangs from), depth first with an
explicit stack, partitioning ``idx`` in place; below ``emit_below`` items it hands a range back as
a new task instead (never its own task's range). The host runs the tasks in waves on every core,
from the root down, until the last wave builds the remaining subtrees whole.

Inner node ``n`` keeps both children's boxes (``lo0``/``hi0`` and ``lo1``/``hi1``) and references
(``c0``/``c1``): a reference ``>= 0`` is an inner node, ``< 0`` a leaf ``-(start·8 + count − 1) − 1``
over ``idx[start:start + count]`` (1 ≤ count ≤ 8).
"""
import warp as wp

from raytrace.accel.bvh_traverse import BvhNode
from raytrace.accel.work_queue import fetch_add

# No kernel here is differentiated: without the adjoint code the module compiles several times
# faster on a user's first run (docs/performance.md, Start-up).
wp.set_module_options({"enable_backward": False})

#: Bins per axis of the SAH sweep.
NBINS = 16
#: Slots of the builder's task stack (a subtree's depth can grow by one per level).
BUILD_STACK = 64

#: A stack entry: start, count, parent, side, depth, and 1 when its bounds are on the stack.
vec_entry_i = wp.types.vector(length=6, dtype=wp.int32)
mat_stack_i = wp.types.matrix(shape=(BUILD_STACK, 6), dtype=wp.int32)
mat_stack_f = wp.types.matrix(shape=(BUILD_STACK, 3), dtype=wp.float32)
vec_bins_i = wp.types.vector(length=3 * NBINS, dtype=wp.int32)
vec_bins_f = wp.types.vector(length=3 * NBINS, dtype=wp.float32)
#: One item box, lo then hi.
vec_box = wp.types.vector(length=6, dtype=wp.float32)

BIG = 3.0e38


@wp.func
def half_area(lo: wp.vec3, hi: wp.vec3) -> float:
    e = hi - lo
    return e[0] * e[1] + e[1] * e[2] + e[2] * e[0]


@wp.func
def leaf_ref(start: int, count: int) -> int:
    return -(start * 8 + count - 1) - 1


@wp.func
def bin_of(c: float, cmin: float, scale: float, nb: int) -> int:
    b = int((c - cmin) * scale)
    return wp.clamp(b, 0, nb - 1)


@wp.func
def centre(lo: wp.vec3, hi: wp.vec3) -> wp.vec3:
    """An item's box centre, the point the SAH bins and partitions it by."""
    return 0.5 * lo + 0.5 * hi


@wp.struct
class Bounds:
    """The box (lo, hi) and the centre bounds (clo, chi) of a range of items."""
    lo: wp.vec3
    hi: wp.vec3
    clo: wp.vec3
    chi: wp.vec3


@wp.func
def range_bounds(lo: wp.array(dtype=wp.vec3), hi: wp.array(dtype=wp.vec3), idx: wp.array(dtype=wp.int32),
                 start: int, end: int) -> Bounds:
    """Bounds of the items ``idx[start:end]``."""
    r = Bounds()
    r.lo = wp.vec3(BIG)
    r.hi = wp.vec3(-BIG)
    r.clo = wp.vec3(BIG)
    r.chi = wp.vec3(-BIG)
    for i in range(start, end):
        lj = lo[idx[i]]
        hj = hi[idx[i]]
        r.lo = wp.min(r.lo, lj)
        r.hi = wp.max(r.hi, hj)
        r.clo = wp.min(r.clo, centre(lj, hj))
        r.chi = wp.max(r.chi, centre(lj, hj))
    return r


@wp.func
def spread_bits(x: wp.int64) -> wp.int64:
    """The low 10 bits of ``x`` moved to every third bit (bit k to bit 3k)."""
    v = x & wp.int64(0x3FF)
    v = (v | (v << wp.int64(16))) & wp.int64(0x030000FF)
    v = (v | (v << wp.int64(8))) & wp.int64(0x0300F00F)
    v = (v | (v << wp.int64(4))) & wp.int64(0x030C30C3)
    v = (v | (v << wp.int64(2))) & wp.int64(0x09249249)
    return v


@wp.kernel
def morton_key_kernel(lo: wp.array(dtype=wp.vec3), hi: wp.array(dtype=wp.vec3), cmin: wp.vec3, scale: wp.vec3,
                      offset: int, keys: wp.array(dtype=wp.int64), box: wp.array(dtype=vec_box)):
    """``keys[i]``: the 30-bit Morton code of item i's box centre (10 bits per axis over the centre
    bounds ``cmin`` + [0, 1024 / scale)) in the high word, i in the low word, so sorting the keys
    sorts the items along the Morton curve, ties by index; ``box[i]`` item i's box in one record
    (the gather after the sort then reads one cache line per item instead of two)."""
    i = wp.tid() + offset
    l = lo[i]
    h = hi[i]
    c = centre(l, h)
    code = wp.int64(0)
    for a in range(3):
        q = wp.clamp(int((c[a] - cmin[a]) * scale[a]), 0, 1023)
        code = code | (spread_bits(wp.int64(q)) << wp.int64(a))
    keys[i] = (code << wp.int64(32)) | wp.int64(i)
    box[i] = vec_box(l[0], l[1], l[2], h[0], h[1], h[2])


@wp.kernel
def gather_sorted_kernel(box: wp.array(dtype=vec_box), keys: wp.array(dtype=wp.int64), offset: int,
                         lo_s: wp.array(dtype=wp.vec3), hi_s: wp.array(dtype=wp.vec3), item: wp.array(dtype=wp.int32)):
    """Slot i of the sorted arrays: the box and index of the item of sorted key i."""
    i = wp.tid() + offset
    j = int(keys[i] & wp.int64(0xFFFFFFFF))
    b = box[j]
    lo_s[i] = wp.vec3(b[0], b[1], b[2])
    hi_s[i] = wp.vec3(b[3], b[4], b[5])
    item[i] = j


@wp.kernel
def build_kernel(lo: wp.array(dtype=wp.vec3), hi: wp.array(dtype=wp.vec3),
                 idx: wp.array(dtype=wp.int32),
                 task_start: wp.array(dtype=wp.int32), task_count: wp.array(dtype=wp.int32),
                 task_parent: wp.array(dtype=wp.int32), task_side: wp.array(dtype=wp.int32),
                 task_depth: wp.array(dtype=wp.int32), task_node_base: wp.array(dtype=wp.int32),
                 offset: int, emit_below: int, leaf_max: int, sah_depth_max: int, trav_cost: float,
                 out_start: wp.array(dtype=wp.int32), out_count: wp.array(dtype=wp.int32),
                 out_parent: wp.array(dtype=wp.int32), out_side: wp.array(dtype=wp.int32),
                 out_depth: wp.array(dtype=wp.int32), out_n: wp.array(dtype=wp.int32),
                 nodes: wp.array(dtype=BvhNode), nodes_used: wp.array(dtype=wp.int32), max_depth: wp.array(dtype=wp.int32)):
    tid = wp.tid() + offset
    st = mat_stack_i()
    # a pushed range's box and centre bounds, found while partitioning its parent
    st_bl = mat_stack_f()
    st_bh = mat_stack_f()
    st_cl = mat_stack_f()
    st_ch = mat_stack_f()
    st[0] = vec_entry_i(task_start[tid], task_count[tid], task_parent[tid], task_side[tid], task_depth[tid], 0)
    sp = int(1)
    node_next = task_node_base[tid]
    deepest = int(0)
    first = int(1)
    while sp > 0:
        sp -= 1
        e = st[sp]
        s = e[0]
        c = e[1]
        p = e[2]
        side = e[3]
        depth = e[4]
        deepest = wp.max(deepest, depth)
        emit = p >= 0 and c <= emit_below and first == 0
        first = 0
        if emit:
            k = fetch_add(out_n, 1)
            out_start[k] = s
            out_count[k] = c
            out_parent[k] = p
            out_side[k] = side
            out_depth[k] = depth
            continue
        if p >= 0 and c == 1:
            if side == 0:
                nodes[p].c0 = leaf_ref(s, 1)
            else:
                nodes[p].c1 = leaf_ref(s, 1)
            continue
        # node box and centroid bounds
        blo_n = wp.vec3(BIG)
        bhi_n = wp.vec3(-BIG)
        cmin = wp.vec3(BIG)
        cmax = wp.vec3(-BIG)
        if e[5] != 0:
            blo_n = st_bl[sp]
            bhi_n = st_bh[sp]
            cmin = st_cl[sp]
            cmax = st_ch[sp]
        else:
            bn = range_bounds(lo, hi, idx, s, s + c)
            blo_n = bn.lo
            bhi_n = bn.hi
            cmin = bn.clo
            cmax = bn.chi
        ext = cmax - cmin
        nb = wp.min(NBINS, wp.max(4, c))  # fewer bins for small ranges: their set-up dominates there
        scale = wp.vec3(0.0)
        for a in range(3):
            if ext[a] > 0.0:
                scale[a] = float(nb) * 0.99999 / ext[a]
        best_cost = float(BIG)
        best_axis = int(-1)
        best_bin = int(0)
        if depth < sah_depth_max:
            bcnt = vec_bins_i()
            blx = vec_bins_f()
            bly = vec_bins_f()
            blz = vec_bins_f()
            bhx = vec_bins_f()
            bhy = vec_bins_f()
            bhz = vec_bins_f()
            rcost = vec_bins_f()
            for a in range(3):  # only the nb bins in use (a small range's set-up is most of its cost)
                for b in range(nb):
                    q = a * NBINS + b
                    blx[q] = BIG
                    bly[q] = BIG
                    blz[q] = BIG
                    bhx[q] = -BIG
                    bhy[q] = -BIG
                    bhz[q] = -BIG
            for i in range(s, s + c):
                j = idx[i]
                lj = lo[j]
                hj = hi[j]
                cj = centre(lj, hj)
                for a in range(3):
                    if scale[a] > 0.0:
                        q = a * NBINS + bin_of(cj[a], cmin[a], scale[a], nb)
                        bcnt[q] = bcnt[q] + 1
                        blx[q] = wp.min(blx[q], lj[0])
                        bly[q] = wp.min(bly[q], lj[1])
                        blz[q] = wp.min(blz[q], lj[2])
                        bhx[q] = wp.max(bhx[q], hj[0])
                        bhy[q] = wp.max(bhy[q], hj[1])
                        bhz[q] = wp.max(bhz[q], hj[2])
            for a in range(3):
                if scale[a] > 0.0:
                    rl = wp.vec3(BIG)
                    rh = wp.vec3(-BIG)
                    rn = int(0)
                    for bb in range(nb - 1):
                        b = nb - 1 - bb
                        q = a * NBINS + b
                        rl = wp.min(rl, wp.vec3(blx[q], bly[q], blz[q]))
                        rh = wp.max(rh, wp.vec3(bhx[q], bhy[q], bhz[q]))
                        rn += bcnt[q]
                        rcost[q] = wp.where(rn > 0, half_area(rl, rh) * float(rn), 0.0)
                    ll = wp.vec3(BIG)
                    lh = wp.vec3(-BIG)
                    ln = int(0)
                    for b in range(1, nb):
                        q = a * NBINS + b - 1
                        ll = wp.min(ll, wp.vec3(blx[q], bly[q], blz[q]))
                        lh = wp.max(lh, wp.vec3(bhx[q], bhy[q], bhz[q]))
                        ln += bcnt[q]
                        if ln > 0 and ln < c:
                            cost = half_area(ll, lh) * float(ln) + rcost[q + 1]
                            if cost < best_cost:
                                best_cost = cost
                                best_axis = a
                                best_bin = b
        area = half_area(blo_n, bhi_n)
        split_cost = trav_cost + best_cost / wp.max(area, 1.0e-30)
        if p >= 0 and c <= leaf_max and float(c) <= split_cost:
            if side == 0:
                nodes[p].c0 = leaf_ref(s, c)
            else:
                nodes[p].c1 = leaf_ref(s, c)
            continue
        nl = int(0)
        l0 = wp.vec3(BIG)
        h0 = wp.vec3(-BIG)
        l1 = wp.vec3(BIG)
        h1 = wp.vec3(-BIG)
        k0 = wp.vec3(BIG)
        m0 = wp.vec3(-BIG)
        k1 = wp.vec3(BIG)
        m1 = wp.vec3(-BIG)
        if best_axis >= 0:
            i = s
            jj = s + c - 1
            while i <= jj:
                j = idx[i]
                lj = lo[j]
                hj = hi[j]
                cj = centre(lj, hj)
                if bin_of(cj[best_axis], cmin[best_axis], scale[best_axis], nb) < best_bin:
                    l0 = wp.min(l0, lj)
                    h0 = wp.max(h0, hj)
                    k0 = wp.min(k0, cj)
                    m0 = wp.max(m0, cj)
                    i += 1
                else:
                    l1 = wp.min(l1, lj)
                    h1 = wp.max(h1, hj)
                    k1 = wp.min(k1, cj)
                    m1 = wp.max(m1, cj)
                    idx[i] = idx[jj]
                    idx[jj] = j
                    jj -= 1
            nl = i - s
        else:
            # no SAH split (too deep, or every centroid equal): halve the range as it stands
            nl = c // 2
            b0 = range_bounds(lo, hi, idx, s, s + nl)
            b1 = range_bounds(lo, hi, idx, s + nl, s + c)
            l0 = b0.lo
            h0 = b0.hi
            k0 = b0.clo
            m0 = b0.chi
            l1 = b1.lo
            h1 = b1.hi
            k1 = b1.clo
            m1 = b1.chi
        n = node_next
        node_next += 1
        if p >= 0:
            if side == 0:
                nodes[p].c0 = n
            else:
                nodes[p].c1 = n
        nodes[n].lo0 = l0
        nodes[n].hi0 = h0
        nodes[n].lo1 = l1
        nodes[n].hi1 = h1
        # right below left, so the left subtree is built (and numbered) first
        st[sp] = vec_entry_i(s + nl, c - nl, n, 1, depth + 1, 1)
        st_bl[sp] = l1
        st_bh[sp] = h1
        st_cl[sp] = k1
        st_ch[sp] = m1
        sp += 1
        st[sp] = vec_entry_i(s, nl, n, 0, depth + 1, 1)
        st_bl[sp] = l0
        st_bh[sp] = h0
        st_cl[sp] = k0
        st_ch[sp] = m0
        sp += 1
    nodes_used[tid] = node_next - task_node_base[tid]
    max_depth[tid] = deepest
