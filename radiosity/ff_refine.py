"""Pairs of patches to look at again after the analytic kernel (host side).

The analytic kernel (:mod:`radiosity.ff_kernels`) casts s visibility rays per pair; where they all
agree it takes the pair as all seen or all hidden. A partly hidden pair whose visible share is v
does that with probability v^s + (1 − v)^s, and such pairs lie along the edges of shadows, beside
pairs whose rays did disagree. :func:`suspect_pairs` finds the agreed pairs that have a
neighbour (a patch sharing a corner with one of the two) whose pair found otherwise, and
:func:`refine` checks them with more rays from each sample point (in proportion to the pair's
form factor) and gives per-point rays to those whose rays then disagree
(:mod:`radiosity.ff_refine_kernels`).
"""
from __future__ import annotations

import numpy as np
import warp as wp

from raytrace import numerics
from raytrace.parallel import launch_chunked

from radiosity.ff_kernels import PAIR_HIDDEN
from radiosity.ff_refine_kernels import per_point_kernel, suspect_kernel


def patch_neighbours(pt) -> np.ndarray:
    """(P, K) the patches sharing a corner with each patch (−1 pads the rows), corners matched
    after rounding to ``numerics.PATCH_CORNER_REL`` of the scene's extent."""
    c = pt.corners.reshape(-1, 3)
    ext = float(np.ptp(c, axis=0).max()) if len(c) else 1.0
    key = np.round(c / (numerics.PATCH_CORNER_REL * max(ext, 1e-300))).astype(np.int64)
    vid = np.unique(key, axis=0, return_inverse=True)[1].reshape(-1)
    patch = np.repeat(np.arange(pt.count), 3)
    order = np.argsort(vid, kind="stable")
    v, p = vid[order], patch[order]
    pairs = []
    for d in range(1, len(v)):
        same = v[d:] == v[:-d]
        if not same.any():
            break
        pairs.append(np.c_[p[:-d][same], p[d:][same]])
    if not pairs:
        return np.full((pt.count, 1), -1, np.int64)
    e = np.concatenate(pairs)
    e = np.unique(np.concatenate([e, e[:, ::-1]]), axis=0)
    e = e[e[:, 0] != e[:, 1]]
    start = np.searchsorted(e[:, 0], np.arange(pt.count))
    slot = np.arange(len(e)) - start[e[:, 0]]
    out = np.full((pt.count, int(slot.max()) + 1), -1, np.int64)
    out[e[:, 0], slot] = e[:, 1]
    return out


def suspect_pairs(pt, cls: np.ndarray, device: str = "cpu") -> np.ndarray:
    """(k, 2) pairs i < j whose s rays all agreed (``PAIR_SEEN`` or ``PAIR_HIDDEN``) while those of
    the pair with a neighbour of j (or of i) found otherwise (``ff_refine_kernels.suspect_kernel``):
    a shadow's edge passes near, so the pair may be partly hidden all the same.

    Why: a partly hidden pair whose visible share is v has all of its s rays agree with
    probability v^s + (1 − v)^s, and then counts as all seen or all hidden. On the unit cube
    floating in a closed room, at 4 samples, about 27 pairs of a floor or wall patch's row counted
    as seen and 19 as hidden that way, each sum 2.5e-3 off (opposite signs, not cancelling row by
    row): rows 0.9958 … 1.0035."""
    n = pt.count
    nb = patch_neighbours(pt).astype(np.int32)
    out = wp.zeros(n * n, dtype=wp.int8, device=device)
    c = wp.array(np.ascontiguousarray(cls, np.int8).reshape(-1), dtype=wp.int8, device=device)
    nbw = wp.array(nb, dtype=wp.int32, device=device)
    launch_chunked(suspect_kernel, n * n, lambda off, cnt: [c, nbw, n, off, out], device)
    i, j = np.divmod(np.flatnonzero(out.numpy()), n)
    return np.c_[i, j]


def refine(pt, pts, targets, sizes, accel, pairs: np.ndarray, F: np.ndarray, cls: np.ndarray) -> np.ndarray:
    """F (P·P,) with the pairs all hidden set to 0 (the kernel left their unoccluded form factors),
    and ``pairs`` (k, 2) looked at again (``ff_refine_kernels.per_point_kernel``: CHECK_K·F more
    rays from each sample point, and per-point visibility where those disagree). ``sizes`` (P,): the patches' longest
    edges (``form_factors.patch_sizes``)."""
    hidden = cls == PAIR_HIDDEN
    if len(pairs) == 0:
        return np.where(hidden, 0.0, F)
    dev = accel.device
    local = lambda x: wp.array(accel.to_local(x), dtype=wp.vec3, device=dev)  # noqa: E731
    src = wp.array(pairs[:, 0].astype(np.int32), dtype=wp.int32, device=dev)
    dst = wp.array(pairs[:, 1].astype(np.int32), dtype=wp.int32, device=dev)
    normals = wp.array(pt.normal.astype(np.float32), dtype=wp.vec3, device=dev)
    sizes = wp.array(np.asarray(sizes, np.float32), dtype=float, device=dev)
    Fw = wp.array(F.astype(np.float32), dtype=float, device=dev)
    args = [accel.bvh, local(pt.corners), normals, local(pts), local(targets), sizes, src, dst,
            wp.array(cls, dtype=wp.int8, device=dev), pt.count]
    launch_chunked(per_point_kernel, len(pairs), lambda off, cnt: args + [off, Fw], dev)
    n = pt.count
    hidden = hidden.copy()
    hidden[pairs[:, 0] * n + pairs[:, 1]] = False   # the kernel set these: 0, or rewritten
    hidden[pairs[:, 1] * n + pairs[:, 0]] = False
    return np.where(hidden, 0.0, Fw.numpy().astype(np.float64))
