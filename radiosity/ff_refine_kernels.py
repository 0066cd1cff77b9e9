"""Kernels that look again at the pairs whose visibility rays all agreed while a neighbouring
pair's did not (host side: :mod:`radiosity.ff_refine`)."""
import warp as wp

from raytrace.accel.intersect import Bvh

from radiosity.ff_kernels import PAIR_HIDDEN, PAIR_MIXED, PAIR_SEEN, PER_POINT_HI, per_point_ff
from radiosity.ff_visibility import pair_kernel, visible

# No kernel here is differentiated: without the adjoint code the module compiles several times
# faster on a user's first run (docs/performance.md, Start-up).
wp.set_module_options({"enable_backward": False})


#: The check of a pair looked at again: each sample point casts rays to CHECK_K·F of the other
#: patch's targets (1 … ``ff_kernels.PER_POINT_HI``), F the pair's unoccluded form factor. At
#: 2500 rows of the cube rooms were 1.15e-3 off at 4 samples, at 5000 7.9–9.1e-4.
CHECK_K = 5000.0


@wp.func
def rays_agree(g: Bvh, points: wp.array2d(dtype=wp.vec3), targets: wp.array2d(dtype=wp.vec3),
               normals: wp.array(dtype=wp.vec3), sizes: wp.array(dtype=float), i: int, j: int, f: float,
               seen: bool) -> bool:
    """Do the rays from each of i's points p_k to its own CHECK_K·f of j's targets past the first
    s (at most PER_POINT_HI; those with kernel > 0) all find j as ``seen`` says (unblocked, or
    blocked)?"""
    ni = normals[i]
    nj = normals[j]
    s = points.shape[1]
    nt = targets.shape[1]
    per = wp.min(wp.static(PER_POINT_HI), wp.max(1, int(f * wp.static(CHECK_K))))
    for k in range(s):
        p = points[i, k]
        for m in range(per):
            t = targets[j, (s + k * per + m) % nt]
            if pair_kernel(p, ni, t, nj) > 0.0:
                if (visible(g, p, ni, sizes[i], t, nj, sizes[j]) > 0.0) != seen:
                    return False
    return True


@wp.kernel
def per_point_kernel(g: Bvh, corners: wp.array2d(dtype=wp.vec3), normals: wp.array(dtype=wp.vec3),
                     points: wp.array2d(dtype=wp.vec3), targets: wp.array2d(dtype=wp.vec3),
                     sizes: wp.array(dtype=float), src: wp.array(dtype=wp.int32), dst: wp.array(dtype=wp.int32),
                     cls: wp.array(dtype=wp.int8), n: int, first: int, F: wp.array(dtype=float)):
    """Pair k (src[k] < dst[k]), whose s rays all agreed while a neighbour's did not
    (``radiosity.ff_refine.suspect_pairs``). F holds its unoccluded form factors on entry (the
    kernel's, hidden pairs not yet zeroed). Rays from each sample point to CHECK_K·F more targets
    (``rays_agree``): where they agree with ``cls`` too the pair keeps F (0 if hidden), else F_ij
    and F_ji are rewritten with ``per_point_ff``. A check by s more rays each way let through the
    partly hidden pairs whose 2s rays all agreed again (probability v^2s + (1 − v)^2s for a
    visible share v): they counted as all seen, and rows of the cube rooms stayed 2–3e-3 off at 4
    samples."""
    k = first + wp.tid()
    if k >= src.shape[0]:
        return
    i = src[k]
    j = dst[k]
    fij = F[i * n + j]
    fji = F[j * n + i]
    seen = int(cls[i * n + j]) == PAIR_SEEN
    if rays_agree(g, points, targets, normals, sizes, i, j, fij, seen) and \
            rays_agree(g, points, targets, normals, sizes, j, i, fji, seen):
        if not seen:
            F[i * n + j] = 0.0
            F[j * n + i] = 0.0
        return
    s = float(points.shape[1])
    F[i * n + j] = per_point_ff(g, points, targets, corners, normals, sizes, i, j, fij) / s
    F[j * n + i] = per_point_ff(g, points, targets, corners, normals, sizes, j, i, fji) / s


@wp.func
def differs(cls: wp.array(dtype=wp.int8), at: int, c: int) -> bool:
    """Is the class at ``at`` one whose rays were cast (seen, hidden or mixed) and not ``c``?"""
    o = int(cls[at])
    return o != c and (o == PAIR_SEEN or o == PAIR_HIDDEN or o == PAIR_MIXED)


@wp.kernel
def suspect_kernel(cls: wp.array(dtype=wp.int8), nb: wp.array2d(dtype=wp.int32), n: int, first: int,
                   out: wp.array(dtype=wp.int8)):
    """out[i·n + j] = 1 for a pair i < j whose rays all agreed (``cls`` seen or hidden) while the
    pair of i with a neighbour of j, or of j with a neighbour of i (``nb``, −1 pads), found
    otherwise; 0 elsewhere."""
    pair = first + wp.tid()
    if pair >= n * n:
        return
    out[pair] = wp.int8(0)
    i = pair / n
    j = pair % n
    if i >= j:
        return
    c = int(cls[pair])
    if c != PAIR_SEEN and c != PAIR_HIDDEN:
        return
    for k in range(nb.shape[1]):
        a = nb[j, k]
        b = nb[i, k]
        if (a >= 0 and differs(cls, i * n + a, c)) or (b >= 0 and differs(cls, j * n + b, c)):
            out[pair] = wp.int8(1)
            return
