"""Warp kernels of the collapse of our binary BVH into the ``BVH_WIDTH``-wide tree the ray queries
traverse (host side: :func:`raytrace.accel.bvh_build.collapse_wide`).

Each wide node takes a binary node's two children and keeps opening its inner child of largest
area until it has ``BVH_WIDTH``. ``queue[k]`` is the binary node behind wide node k; child 0 marks
an empty slot (node 0 is the root). Node k's box planes go to ``planes[6k … 6k + 5]`` (lox, loy,
loz, hix, hiy, hiz of its children, the layout the queries read) and its child orders to
``words[8k … 8k + 7]``. ``pending[k]`` is what the traversal stack may hold on arrival at node k
(the sum of children − 1 over its ancestors).

The top of the wide tree is made breadth first on one thread (``collapse_top_kernel``) until
enough nodes wait; each of those then roots a subtree that one thread of a concurrent launch
makes depth first (``collapse_subtree_kernel``), numbering the nodes it makes from blocks of
``ID_BLOCK`` numbers it takes from a shared counter. The numbers left unused at the
end of a thread's last block are empty nodes (every child 0) that no node refers to.
"""
import warp as wp

from raytrace.accel.bvh_build_kernels import half_area
from raytrace.accel.bvh_traverse import BVH_WIDTH, ORDER_BITS, WIDE_STACK, BvhNode, vec_wide, vec_wide_i
from raytrace.accel.work_queue import fetch_add

wp.set_module_options({"enable_backward": False})

vec_wide_d = wp.types.vector(length=BVH_WIDTH, dtype=wp.float64)
vec_dfs_i = wp.types.vector(length=WIDE_STACK, dtype=wp.int32)
#: Node numbers a subtree's thread takes from the shared counter at a time: taking them one node
#: at a time, the threads wrote neighbouring entries and two cores ran slower than one.
ID_BLOCK = 64


mat_planes = wp.types.matrix(shape=(6, BVH_WIDTH), dtype=wp.float32)


@wp.struct
class WideNode:
    """A wide node being made: its children's box planes (rows lox, loy, loz, hix, hiy, hiz, one
    column per slot), references and count."""
    planes: mat_planes
    refs: vec_wide_i
    m: int


@wp.func
def set_slot(p: mat_planes, q: int, lo: wp.vec3, hi: wp.vec3) -> mat_planes:
    """``p`` with slot q's box set to (lo, hi)."""
    r = p
    for a in range(3):
        r[a, q] = lo[a]
        r[3 + a, q] = hi[a]
    return r


@wp.func
def open_node(nodes: wp.array(dtype=BvhNode), b: int) -> WideNode:
    """The wide node of binary node b: its two children, inner children of largest area opened
    until there are ``BVH_WIDTH`` (or only leaves are left; the other slots stay 0: empty)."""
    nb = nodes[b]
    refs = vec_wide_i()
    refs[0] = nb.c0
    refs[1] = nb.c1
    p = set_slot(set_slot(mat_planes(), 0, nb.lo0, nb.hi0), 1, nb.lo1, nb.hi1)
    m = int(2)
    while m < BVH_WIDTH:
        best = int(-1)
        best_a = float(-1.0)
        for q in range(m):
            if refs[q] >= 0:
                a = half_area(wp.vec3(p[0, q], p[1, q], p[2, q]), wp.vec3(p[3, q], p[4, q], p[5, q]))
                if a > best_a:
                    best_a = a
                    best = q
        if best < 0:
            break
        nc = nodes[refs[best]]
        refs[best] = nc.c0
        refs[m] = nc.c1
        p = set_slot(set_slot(p, best, nc.lo0, nc.hi0), m, nc.lo1, nc.hi1)
        m += 1
    w = WideNode()
    w.planes = p
    w.refs = refs
    w.m = m
    return w


@wp.func
def store_node(w: WideNode, ch: vec_wide_i, k: int, planes: wp.array(dtype=vec_wide),
               child: wp.array(dtype=vec_wide_i), words: wp.array(dtype=wp.int32)):
    """Write wide node k (children ``ch``) and its ``WideBvh.order`` words: per ray octant its slots
    by group (empty, inner, leaf), then farthest first by the corner key (in float64), ties by slot."""
    pl = w.planes
    for r in range(6):
        planes[6 * k + r] = pl[r]
    child[k] = ch
    for octant in range(8):
        key = vec_wide_d()
        grp = vec_wide_i()
        idx = vec_wide_i()
        for q in range(BVH_WIDTH):
            cx = wp.where(octant & 1 == 0, wp.float64(pl[0, q]), -wp.float64(pl[3, q]))
            cy = wp.where(octant & 2 == 0, wp.float64(pl[1, q]), -wp.float64(pl[4, q]))
            cz = wp.where(octant & 4 == 0, wp.float64(pl[2, q]), -wp.float64(pl[5, q]))
            key[q] = cx + cy + cz
            grp[q] = wp.where(ch[q] == 0, 0, wp.where(ch[q] > 0, 1, 2))
            idx[q] = q
        # stable insertion sort of the slots by (group ascending, key descending)
        for a in range(1, BVH_WIDTH):
            j = a
            while j > 0:
                p = idx[j - 1]
                c = idx[j]
                if grp[p] > grp[c] or (grp[p] == grp[c] and key[p] < key[c]):
                    idx[j - 1] = c
                    idx[j] = p
                    j -= 1
                else:
                    j = 0
        word = int(0)
        for q in range(BVH_WIDTH):
            word = word | (idx[q] << (ORDER_BITS * q))
        words[8 * k + octant] = word


@wp.kernel
def collapse_top_kernel(nodes: wp.array(dtype=BvhNode), waiting_max: int,
                        queue: wp.array(dtype=wp.int32), pending: wp.array(dtype=wp.int32),
                        planes: wp.array(dtype=vec_wide), child: wp.array(dtype=vec_wide_i),
                        words: wp.array(dtype=wp.int32), count: wp.array(dtype=wp.int32)):
    """On one thread, breadth first from the root, until ``waiting_max`` numbered nodes wait to be
    made (or none); ``count`` gets the nodes numbered, the most stack any visit needs (+ children),
    and the nodes made (those from it to the first are waiting)."""
    qn = int(1)
    queue[0] = 0
    pending[0] = 0
    k = int(0)
    need = int(0)
    while k < qn and qn - k < waiting_max:
        w = open_node(nodes, queue[k])
        m = w.m
        refs = w.refs
        need = wp.max(need, pending[k] + m)
        out = vec_wide_i()
        for q in range(m):
            r = refs[q]
            if r >= 0:
                queue[qn] = r
                pending[qn] = pending[k] + m - 1
                out[q] = qn
                qn += 1
            else:
                out[q] = r
        store_node(w, out, k, planes, child, words)
        k += 1
    count[0] = qn
    count[1] = need
    count[2] = k


@wp.kernel
def collapse_subtree_kernel(nodes: wp.array(dtype=BvhNode), first: int, offset: int,
                            queue: wp.array(dtype=wp.int32), pending: wp.array(dtype=wp.int32),
                            planes: wp.array(dtype=vec_wide), child: wp.array(dtype=vec_wide_i),
                            words: wp.array(dtype=wp.int32), counter: wp.array(dtype=wp.int32),
                            need_out: wp.array(dtype=wp.int32)):
    """The subtree under waiting node ``first`` + tid + offset, depth first; ``need_out[tid + offset]``
    gets the most stack a visit in it needs, ``WIDE_STACK`` + 1 where that exceeds the stack (the
    subtree is then left unfinished: the host refuses the tree)."""
    t = wp.tid() + offset
    stack = vec_dfs_i()
    stack[0] = first + t
    sp = int(1)
    need = int(0)
    pool = int(0)
    pool_end = int(0)
    while sp > 0:
        sp -= 1
        k = stack[sp]
        w = open_node(nodes, queue[k])
        m = w.m
        refs = w.refs
        need = wp.max(need, pending[k] + m)
        inner = int(0)
        for q in range(m):
            if refs[q] >= 0:
                inner += 1
        if need > WIDE_STACK or sp + inner > WIDE_STACK:
            need_out[t] = WIDE_STACK + 1
            return
        out = vec_wide_i()
        for q in range(m):
            r = refs[q]
            if r >= 0:
                if pool == pool_end:
                    pool = fetch_add(counter, ID_BLOCK)
                    pool_end = pool + ID_BLOCK
                queue[pool] = r
                pending[pool] = pending[k] + m - 1
                out[q] = pool
                stack[sp] = pool
                sp += 1
                pool += 1
            else:
                out[q] = r
        store_node(w, out, k, planes, child, words)
    need_out[t] = need
