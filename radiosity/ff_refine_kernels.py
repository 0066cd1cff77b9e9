"""Kernels that look again at the pairs whose visibility rays all agreed while a neighbouring
pair's did not (host side: :mod:`radiosity.ff_refine`)."""
import warp as wp

from raytrace.accel.intersect import Bvh

from radiosity.ff_kernels import PAIR_HIDDEN, PAIR_MIXED, PAIR_SEEN, pair_kernel, per_point_ff, visible

# No kernel here is differentiated: without the adjoint code the module compiles several times
# faster on a user's first run (docs/performance.md, Start-up).
wp.set_module_options({"enable_backward": False})


@wp.func
def rays_agree(g: Bvh, points: wp.array2d(dtype=wp.vec3), targets: wp.array2d(dtype=wp.vec3),
               normals: wp.array(dtype=wp.vec3), sizes: wp.array(dtype=float), i: int, j: int, seen: bool) -> bool:
    """Do the rays from i's points p_k to j's targets of round 1 (t_{s+k}; round 0 if there is only
    one), those with kernel > 0, all find j as ``seen`` says (unblocked, or blocked)?"""
    ni = normals[i]
    nj = normals[j]
    s = points.shape[1]
    base = s * (1 % (targets.shape[1] / s))
    for k in range(s):
        p = points[i, k]
        t = targets[j, base + k]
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
    (``radiosity.form_factors.suspect_pairs``): s more rays each way, to the other patch's next
    round of targets; where they too agree with ``cls`` the pair keeps F (0 if hidden), else F_ij
    and F_ji are rewritten with ``per_point_ff``."""
    k = first + wp.tid()
    if k >= src.shape[0]:
        return
    i = src[k]
    j = dst[k]
    seen = int(cls[i * n + j]) == PAIR_SEEN
    if rays_agree(g, points, targets, normals, sizes, i, j, seen) and \
            rays_agree(g, points, targets, normals, sizes, j, i, seen):
        return
    s = float(points.shape[1])
    F[i * n + j] = per_point_ff(g, points, targets, corners, normals, sizes, i, j) / s
    F[j * n + i] = per_point_ff(g, points, targets, corners, normals, sizes, j, i) / s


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
