"""Form-factor kernels: one thread per (i, j) patch pair, visibility by shadow rays on the BVH.

* ``analytic_kernel``: for each sample point p_k on patch i, Lambert's point-to-polygon form factor
  to patch j clipped to the half-space in front of patch i (exact and finite for touching patches);
  their mean is the unoccluded F_ij, and it is multiplied by the share of the pair's kernel
  cos θ cos θ'/r² that the visibility rays find unblocked (one ray p_k → q_k per sample; where those
  disagree, or a patch is partly buried, the pair is partly hidden and each p_k casts rays to its
  own K·F targets on j, 4 … 32: ``per_point_ff``). One thread computes both F_ij and F_ji: where
  both patches are all open, each ray serves both. It records what the rays found (``PAIR_*``),
  and the host gives per-point rays to the agreed pairs beside a disagreeing one
  (``radiosity.ff_refine``).
* The visibility ray of sample k aims at q_k, or, where q_k lies behind the source's plane, at the
  centroid of the receiver's part in front of it, and starts off each patch by a *local* offset
  (:mod:`radiosity.ff_visibility`: ``clipped_target``, ``radiosity_origin``).
* ``--form-factors montecarlo`` casts rays instead (``radiosity.form_factors.shoot_form_factors``).

A receiver that faces away from p contributes 0 (one-sided patches).
"""
import warp as wp

from raytrace.accel.intersect import Bvh

from radiosity.ff_visibility import clipped_target, lambert_clipped, pair_kernel, visible

# No kernel here is differentiated: without the adjoint code the module compiles several times
# faster on a user's first run (docs/performance.md, Start-up).
wp.set_module_options({"enable_backward": False})

#: What ``analytic_kernel`` found of a pair's visibility (its ``cls`` output): no ray cast, every
#: ray unblocked, every ray blocked, or the rays disagreed (or a patch is partly buried) and each
#: sample point cast its own rays (``per_point_ff``).
PAIR_UNTESTED = wp.constant(0)
PAIR_SEEN = wp.constant(1)
PAIR_HIDDEN = wp.constant(2)
PAIR_MIXED = wp.constant(3)


@wp.func
def pair_indices(pair: int, n: int, F: wp.array(dtype=float)) -> wp.vec2i:
    """(i, j) of a flat pair index, after zeroing F[pair]; (-1, -1) past the end or for i == j
    (a planar patch does not see itself)."""
    if pair >= n * n:
        return wp.vec2i(-1, -1)
    F[pair] = 0.0
    i = pair / n
    j = pair % n
    if i == j:
        return wp.vec2i(-1, -1)
    return wp.vec2i(i, j)


@wp.func
def point_polygon_ff(g: Bvh, src_points: wp.array2d(dtype=wp.vec3), src_normals: wp.array(dtype=wp.vec3),
                     src_sizes: wp.array(dtype=float), i: int, corners: wp.array2d(dtype=wp.vec3),
                     normals: wp.array(dtype=wp.vec3), points: wp.array2d(dtype=wp.vec3),
                     sizes: wp.array(dtype=float), j: int, use_visibility: int) -> float:
    """F from source patch i to receiver triangle j: the mean over i's sample points p_k of the clipped
    Lambert form factor to j, each times the visibility of the ray p_k → q_k (q_k: j's k-th point,
    or the clipped part's centroid, see ``clipped_target``).
    Source and receiver may come from different patch sets (fine patches to clusters)."""
    a = corners[j, 0]
    b = corners[j, 1]
    c = corners[j, 2]
    ni = src_normals[i]
    nj = normals[j]
    s = src_points.shape[1]
    total = float(0.0)
    for k in range(s):
        p = src_points[i, k]
        if wp.dot(p - a, nj) <= 0.0:
            continue  # p is behind the receiver
        f = lambert_clipped(p, ni, a, b, c)
        if f <= 0.0:
            continue
        if use_visibility != 0:
            q = clipped_target(p, ni, a, b, c, points[j, k])
            f = f * visible(g, p, ni, src_sizes[i], q, nj, sizes[j])
        total += f
    return total / float(s)


@wp.func
def clipped_mean(g: Bvh, points: wp.array2d(dtype=wp.vec3), targets: wp.array2d(dtype=wp.vec3),
                 corners: wp.array2d(dtype=wp.vec3), normals: wp.array(dtype=wp.vec3),
                 sizes: wp.array(dtype=float), i: int, j: int) -> float:
    """F_ij as the plain mean over i's points p_k of the clipped Lambert form factor to j times the
    visibility of one ray to j's k-th target, or to the clipped part's centroid where that target
    lies behind p_k's plane (``clipped_target``)."""
    ni = normals[i]
    nj = normals[j]
    a = corners[j, 0]
    b = corners[j, 1]
    c = corners[j, 2]
    s = points.shape[1]
    total = float(0.0)
    for k in range(s):
        p = points[i, k]
        if wp.dot(p - a, nj) <= 0.0:
            continue
        f = lambert_clipped(p, ni, a, b, c)
        if f > 0.0:
            t = clipped_target(p, ni, a, b, c, targets[j, k])
            total += f * visible(g, p, ni, sizes[i], t, nj, sizes[j])
    return total / float(s)


#: Targets each sample point of a partly hidden pair aims at (``per_point_ff``): K·F of the pair's
#: unoccluded F, within [LO, HI]. The error a pair's visible share leaves in a row goes as
#: F/√(rays), so rays in proportion to F spend them where rows need them: with s targets per
#: point at s = 4, rows of the closed cube rooms were 2.3–3.0e-3 off even with every pair
#: per-point, 5e-4 with 32, and 8.6e-4 with K·F in [4, 32] at about a third of those rays.
PER_POINT_LO = 4
PER_POINT_HI = 32
PER_POINT_K = 1e4


@wp.func
def per_point_targets(f: float) -> int:
    """How many of the receiver's targets each sample point of a partly hidden pair aims at, for
    the pair's unoccluded form factor f (``PER_POINT_K``)."""
    return wp.min(wp.static(PER_POINT_HI), wp.max(wp.static(PER_POINT_LO), int(f * wp.static(PER_POINT_K))))


@wp.func
def per_point_ff(g: Bvh, points: wp.array2d(dtype=wp.vec3), targets: wp.array2d(dtype=wp.vec3),
                 corners: wp.array2d(dtype=wp.vec3), normals: wp.array(dtype=wp.vec3),
                 sizes: wp.array(dtype=float), i: int, j: int, f_open: float) -> float:
    """s·F_ij for a partly hidden pair: the sum over i's points p_k of the clipped Lambert form
    factor to j times the visible share of p_k's kernel to j, Σ_m K·V / Σ_m K over rays to
    ``per_point_targets(F)`` of j's targets (``pair_kernel``; F: ``f_open``, the pair's unoccluded
    form factor, or computed here when it is < 0); a point whose rays all have kernel 0 takes one
    ray to the clipped part (``clipped_target``).

    ``targets`` holds T points per patch (one stratified sequence, ``form_factors.target_rounds``):
    point k aims at the ``per`` from k·per on (mod T), so the pair's rays reach distinct targets.
    With the same s targets for every point their errors are shared by all the points, and the
    pair's visible share is known no better than from s rays: rows of a closed room with a cube
    standing in it were off by up to 4.6e-3 at 4 samples, most of it from the floor patches the
    cube half covers."""
    ni = normals[i]
    nj = normals[j]
    a = corners[j, 0]
    b = corners[j, 1]
    c = corners[j, 2]
    s = points.shape[1]
    nt = targets.shape[1]
    f_all = f_open   # the unoccluded F_ij when the caller knows it, else < 0
    if f_all < 0.0:
        f_all = float(0.0)
        for k in range(s):
            p = points[i, k]
            if wp.dot(p - a, nj) > 0.0:
                f_all += wp.max(lambert_clipped(p, ni, a, b, c), 0.0) / float(s)
    per = per_point_targets(f_all)
    total = float(0.0)
    for k in range(s):
        p = points[i, k]
        if wp.dot(p - a, nj) <= 0.0:
            continue
        f = lambert_clipped(p, ni, a, b, c)
        if f <= 0.0:
            continue
        w = float(0.0)
        wv = float(0.0)
        base = (k * per) % nt
        for m in range(per):
            t = targets[j, (base + m) % nt]
            km = pair_kernel(p, ni, t, nj)
            if km > 0.0:
                v = visible(g, p, ni, sizes[i], t, nj, sizes[j])
                w += km
                wv += km * v
        if w > 0.0:
            total += f * (wv / w)
        else:
            v = visible(g, p, ni, sizes[i], clipped_target(p, ni, a, b, c, targets[j, 0]), nj, sizes[j])
            total += f * v
    return total


@wp.func
def point_polygon_ff_both(g: Bvh, points: wp.array2d(dtype=wp.vec3), targets: wp.array2d(dtype=wp.vec3),
                          corners: wp.array2d(dtype=wp.vec3),
                          normals: wp.array(dtype=wp.vec3), sizes: wp.array(dtype=float),
                          partial: wp.array(dtype=wp.int32), i: int, j: int, use_visibility: int) -> wp.vec3:
    """(F_ij, F_ji): the unoccluded form factors (the mean over each patch's sample points of the
    clipped Lambert form factor to the other) times the share of the pair's kernel that is visible.

    That share is a ratio over the s visibility rays p_k → t_k (p_k: i's k-th point, t_k: j's k-th
    target) weighted by the kernel cos θ_p cos θ_t / r² of each (``pair_kernel``): an estimate of
    ∫∫ K·V / ∫∫ K over the two patches, exact where the receiver is all visible or all hidden. The
    plain mean of F(p_k → j)·V(p_k → t_k) weighs the receiver's visible part by its area instead,
    and was biased wherever that part lies nearer or farther than the hidden one: a wall's rows fell
    0.5 % short from floor patches half under a cube (their visible half is the one nearer the
    wall), whatever the sample count. The kernel is symmetric, so where both patches are all open
    (``targets`` = ``points``) one ray serves both directions and F_ij, F_ji share the factor.
    Pairs whose rays all have kernel 0 (each sample behind the other's plane, though a sliver of
    the receiver is in front) fall back to the plain mean with rays to the clipped part
    (``clipped_target``).

    A pair with a partly buried patch (``partial``, :mod:`radiosity.openness`) is partly hidden
    whatever its s rays say, and takes ``per_point_ff`` at once: when its s rays all agreed, its
    buried part counted as seen (or its open part as hidden), and rows of a closed room with a
    cube standing in it were biased by about 1e-3 from the floor patches at the cube's foot."""
    if use_visibility != 0 and (partial[i] != 0 or partial[j] != 0):
        return wp.vec3(per_point_ff(g, points, targets, corners, normals, sizes, i, j, -1.0) / float(points.shape[1]),
                       per_point_ff(g, points, targets, corners, normals, sizes, j, i, -1.0) / float(points.shape[1]),
                       float(PAIR_MIXED))
    ni = normals[i]
    nj = normals[j]
    si = sizes[i]
    sj = sizes[j]
    s = points.shape[1]
    fij = float(0.0)
    fji = float(0.0)
    w1 = float(0.0)    # Σ kernel of the rays i → j, and of those unblocked
    v1 = float(0.0)
    w2 = float(0.0)
    v2 = float(0.0)
    for k in range(s):
        p = points[i, k]
        q = points[j, k]
        f1 = float(0.0)
        f2 = float(0.0)
        if wp.dot(p - corners[j, 0], nj) > 0.0:
            f1 = wp.max(lambert_clipped(p, ni, corners[j, 0], corners[j, 1], corners[j, 2]), 0.0)
        if wp.dot(q - corners[i, 0], ni) > 0.0:
            f2 = wp.max(lambert_clipped(q, nj, corners[i, 0], corners[i, 1], corners[i, 2]), 0.0)
        fij += f1
        fji += f2
        if use_visibility != 0:
            t1 = targets[j, k]
            t2 = targets[i, k]
            k1 = pair_kernel(p, ni, t1, nj)
            k2 = pair_kernel(q, nj, t2, ni)
            if wp.length(t1 - q) == 0.0 and wp.length(t2 - p) == 0.0:
                if k1 > 0.0:
                    v = visible(g, p, ni, si, q, nj, sj)
                    w1 += k1
                    v1 += k1 * v
                    w2 += k1
                    v2 += k1 * v
            else:
                if k1 > 0.0:
                    w1 += k1
                    v1 += k1 * visible(g, p, ni, si, t1, nj, sj)
                if k2 > 0.0:
                    w2 += k2
                    v2 += k2 * visible(g, q, nj, sj, t2, ni, si)
    cls = PAIR_UNTESTED
    if use_visibility != 0:
        if (v1 > 0.0 and v1 < w1) or (v2 > 0.0 and v2 < w2):
            # partly hidden: each sample point against every target of the other patch
            fij = per_point_ff(g, points, targets, corners, normals, sizes, i, j, fij / float(s))
            fji = per_point_ff(g, points, targets, corners, normals, sizes, j, i, fji / float(s))
            cls = PAIR_MIXED
        else:
            # a pair found all hidden keeps its unoccluded form factors here, for the host to weigh
            # whether it is worth a closer look (radiosity.form_factors.suspect_pairs), then zeroes them
            if w1 > 0.0 or w2 > 0.0:
                if v1 + v2 > 0.0:
                    cls = PAIR_SEEN
                else:
                    cls = PAIR_HIDDEN
            if fij > 0.0 and w1 <= 0.0:
                fij = clipped_mean(g, points, targets, corners, normals, sizes, i, j) * float(s)
            elif w1 > 0.0 and cls != PAIR_HIDDEN:
                fij = fij * (v1 / w1)
            if fji > 0.0 and w2 <= 0.0:
                fji = clipped_mean(g, points, targets, corners, normals, sizes, j, i) * float(s)
            elif w2 > 0.0 and cls != PAIR_HIDDEN:
                fji = fji * (v2 / w2)
    return wp.vec3(fij / float(s), fji / float(s), float(cls))


@wp.kernel
def analytic_kernel(g: Bvh, corners: wp.array2d(dtype=wp.vec3), normals: wp.array(dtype=wp.vec3),
                    points: wp.array2d(dtype=wp.vec3), targets: wp.array2d(dtype=wp.vec3),
                    sizes: wp.array(dtype=float), partial: wp.array(dtype=wp.int32), n: int, first_pair: int,
                    use_visibility: int, F: wp.array(dtype=float), cls: wp.array(dtype=wp.int8)):
    """Pair i·n + j with i < j writes F_ij and F_ji (F starts zeroed; i ≥ j does nothing), and the
    pair's class (``PAIR_*``) at both places of ``cls``."""
    pair = first_pair + wp.tid()
    if pair >= n * n:
        return
    i = pair / n
    j = pair % n
    if i >= j:
        return
    both = point_polygon_ff_both(g, points, targets, corners, normals, sizes, partial, i, j, use_visibility)
    F[pair] = both[0]
    F[j * n + i] = both[1]
    c = wp.int8(int(both[2]))
    cls[pair] = c
    cls[j * n + i] = c


@wp.kernel
def far_field_kernel(g: Bvh, points: wp.array2d(dtype=wp.vec3), normals: wp.array(dtype=wp.vec3),
                     sizes: wp.array(dtype=float), cluster_of: wp.array(dtype=wp.int32), far: wp.array2d(dtype=wp.int8),
                     c_corners: wp.array2d(dtype=wp.vec3), c_normals: wp.array(dtype=wp.vec3),
                     c_points: wp.array2d(dtype=wp.vec3), c_sizes: wp.array(dtype=float), m: int,
                     first_pair: int,
                     F: wp.array(dtype=float)):
    """F[i·m + J]: patch i to cluster J where ``far[I, J]`` is 1 (no visibility rays needed) or 2
    (with visibility rays); 0 elsewhere."""
    pair = first_pair + wp.tid()
    if pair >= F.shape[0]:
        return
    F[pair] = 0.0
    i = pair / m
    cj = pair % m
    mode = int(far[cluster_of[i], cj])
    if mode == 0:
        return
    F[pair] = point_polygon_ff(g, points, normals, sizes, i, c_corners, c_normals, c_points, c_sizes, cj, mode - 1)


@wp.kernel
def pair_list_kernel(g: Bvh, corners: wp.array2d(dtype=wp.vec3), normals: wp.array(dtype=wp.vec3),
                     points: wp.array2d(dtype=wp.vec3), targets: wp.array2d(dtype=wp.vec3),
                     sizes: wp.array(dtype=float), src: wp.array(dtype=wp.int32),
                     dst: wp.array(dtype=wp.int32), cluster_of: wp.array(dtype=wp.int32),
                     rays: wp.array2d(dtype=wp.int8), first_pair: int, F: wp.array(dtype=float)):
    """F[k]: patch src[k] to patch dst[k] (the near field of clustered form factors), with visibility
    rays where ``rays[I, J]`` of their clusters is 1."""
    k = first_pair + wp.tid()
    if k >= src.shape[0]:
        return
    i = src[k]
    j = dst[k]
    F[k] = point_polygon_ff(g, points, normals, sizes, i, corners, normals, targets, sizes, j,
                            int(rays[cluster_of[i], cluster_of[j]]))
