"""Kernels that look again at the pairs whose visibility rays all agreed while a neighbouring
pair's did not (host side: :mod:`radiosity.ff_refine`)."""
import warp as wp

from raytrace.accel.intersect import Bvh

from radiosity.ff_kernels import PAIR_HIDDEN, PAIR_MIXED, PAIR_SEEN, per_point_ff

# No kernel here is differentiated: without the adjoint code the module compiles several times
# faster on a user's first run (docs/performance.md, Start-up).
wp.set_module_options({"enable_backward": False})


@wp.kernel
def per_point_kernel(g: Bvh, corners: wp.array2d(dtype=wp.vec3), normals: wp.array(dtype=wp.vec3),
                     points: wp.array2d(dtype=wp.vec3), targets: wp.array2d(dtype=wp.vec3),
                     sizes: wp.array(dtype=float), src: wp.array(dtype=wp.int32), dst: wp.array(dtype=wp.int32),
                     n: int, first: int, F: wp.array(dtype=float)):
    """Pair k (src[k] < dst[k]), whose s rays all agreed while a neighbour's did not
    (``radiosity.ff_refine.suspect_pairs``): F_ij and F_ji rewritten with ``per_point_ff``, rays
    from each sample point to its own targets on the other patch. A second look by s more rays
    each way, and per-point rays only where those disagreed, let through the partly hidden pairs
    whose 2s rays all agreed again (probability v^2s + (1 − v)^2s for a visible share v): they
    counted as all seen, and rows of the cube rooms stayed 2–3e-3 off at 4 samples. F holds their
    unoccluded form factors on entry (the kernel's, hidden pairs not yet zeroed)."""
    k = first + wp.tid()
    if k >= src.shape[0]:
        return
    i = src[k]
    j = dst[k]
    s = float(points.shape[1])
    F[i * n + j] = per_point_ff(g, points, targets, corners, normals, sizes, i, j, F[i * n + j]) / s
    F[j * n + i] = per_point_ff(g, points, targets, corners, normals, sizes, j, i, F[j * n + i]) / s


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
