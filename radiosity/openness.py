"""How much of each patch is open to the scene: sample points buried inside closed objects.

A patch cut from the floor can reach under a block that stands on it, and one cut from the
ceiling can reach over a lamp that hangs just below it. Its form factors average over its sample
points, and those under the block see only the block's inside (back faces, which reflect
nothing), so the patch's radiosity B comes out as the mean over the visible part *and* the
buried part: too dark where it shows, and too dark as a source for everything it lights.

Here a sample point is *buried* when its ``BURIED_RAYS`` test rays (the normal, and rings at 45°
and 80° from it) first hit back faces, all but a share below ``OPEN_COSINE_SHARE`` of their
weight cos θ: it lies inside a closed volume or right under another surface. A floor point under
a one-sided table top is not buried (its 80° rays reach the walls past the table's edge: 0.17 of
the weight), nor is one beside a block. Not all of the rays: a point of a lamp housing's face
0.1 mm behind the lamp's one-sided panel, near the panel's edge, sends a few of its 80° rays out
through the slit; it counted as open, with a row sum of 0.01 (its view is the panel's back), in a
closed room whose other rows were within 1e-3 of 1. The patch's openness o is the share of its sample points not
buried (measured on (OPEN_ROUNDS + 1)·s points where any is buried, :func:`open_points`), and the
solve works with its visible part: area o·A, and form factors whose rays start from sample points
on that part only, so B is the radiosity of what can be seen and a closed scene's rows still sum
to 1. Fully buried patches (o = 0) keep B = E and take no part in the balance.

A point is also buried where another surface lies *on* it facing it (:func:`in_contact`): the
bottom of a cube standing on a floor. Its test rays start just past the floor and leave the scene
(no back face to meet), so it used to count as open: openness 1, row sum 0, and its share of a
closed room's power "escaped".

Measured on the classic Cornell box against a path tracer (docs/performance.md): the rendered
indirect light came out 2 % too dark at 884 patches before, 0.4 % after.
"""
from __future__ import annotations

import numpy as np

import warp as wp

from raytrace import numerics
from raytrace.accel.accel import trace
from raytrace.accel.intersect import Bvh, any_hit_where
from raytrace.numerics import radiosity_offset_points
from raytrace.parallel import load_kernel

from radiosity import grouping
from radiosity import patches as patches_mod

# No kernel here is differentiated: without the adjoint code the module compiles several times
# faster on a user's first run (docs/performance.md, Start-up).
wp.set_module_options({"enable_backward": False})

#: Test-ray directions per sample point: the normal, then (polar angle, count) rings about it.
RINGS = ((45.0, 6), (80.0, 6))
BURIED_RAYS = 1 + sum(n for _, n in RINGS)
#: A point whose test rays meet back faces but for less than this share of their weight cos θ is
#: buried (a slit's view out; a floor point under a one-sided 4 × 4 table top at height 1 has 0.17).
OPEN_COSINE_SHARE = 0.1


def _directions(normals: np.ndarray) -> np.ndarray:
    """(n, BURIED_RAYS, 3) unit directions about each unit normal."""
    local = [np.array([0.0, 0.0, 1.0])]
    for k, (polar, count) in enumerate(RINGS):
        t = np.radians(polar)
        for m in range(count):
            phi = 2 * np.pi * (m + 0.5 * k) / count
            local.append(np.array([np.sin(t) * np.cos(phi), np.sin(t) * np.sin(phi), np.cos(t)]))
    local = np.array(local)
    n = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    helper = np.where(np.abs(n[:, :1]) > 0.9, np.array([[0.0, 1.0, 0.0]]), np.array([[1.0, 0.0, 0.0]]))
    t1 = np.cross(n, helper)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = np.cross(n, t1)
    return (local[None, :, :1] * t1[:, None] + local[None, :, 1:2] * t2[:, None] + local[None, :, 2:] * n[:, None])


@wp.struct
class ContactQuery:
    n: wp.vec3          # the point's unit normal


@wp.func
def _faces_back(q: ContactQuery, tri: int, p0: wp.vec3, p1: wp.vec3, p2: wp.vec3) -> bool:
    """A triangle whose front faces the point (normal against the point's, within 60°)."""
    g = wp.cross(p1 - p0, p2 - p0)
    gl = wp.length(g)
    if gl <= 0.0:
        return False
    return wp.dot(g, q.n) < -0.5 * gl


_facing_hit = any_hit_where(_faces_back)


@wp.kernel
def contact_kernel(g: Bvh, points: wp.array(dtype=wp.vec3), normals: wp.array(dtype=wp.vec3),
                   sizes: wp.array(dtype=float), out: wp.array(dtype=wp.int32)):
    """out[k] = 1 when a surface facing point k crosses the segment p ± δ·n (δ: the radiosity
    offset at p): something lies on p, within the distance its rays start off it."""
    k = wp.tid()
    p = points[k]
    n = normals[k]
    m = wp.max(wp.max(wp.abs(p[0]), wp.abs(p[1])), wp.max(wp.abs(p[2]), sizes[k]))
    dl = wp.static(2.0 * numerics.RADIOSITY_OFFSET_REL) * m
    q = ContactQuery()
    q.n = n
    out[k] = int(_facing_hit(g, p + dl * n, -n, 2.0 * dl, q) >= 0)


def in_contact(accel, points: np.ndarray, normals: np.ndarray, sizes) -> np.ndarray:
    """(k,) bool: is there a surface facing each point (k, 3) (unit normals (k, 3)) within twice
    its radiosity ray offset (``numerics.RADIOSITY_OFFSET_REL`` × max(|p|, size)) of it? Such a
    point is covered (a cube's bottom on the floor): its rays start beyond the cover."""
    k = len(points)
    if k == 0:
        return np.zeros(0, bool)
    dev = accel.device
    out = wp.zeros(k, dtype=wp.int32, device=dev)
    size = np.broadcast_to(np.asarray(sizes, np.float32), (k,))
    load_kernel(contact_kernel, dev)   # the CPU's block size, counted in the module loads
    wp.launch(contact_kernel, dim=k, device=dev, inputs=[
        accel.bvh, wp.array(accel.to_local(points), dtype=wp.vec3, device=dev),
        wp.array(np.asarray(normals, np.float32), dtype=wp.vec3, device=dev),
        wp.array(np.ascontiguousarray(size), dtype=float, device=dev), out])
    return out.numpy().astype(bool)


def buried(scene, accel, points: np.ndarray, normals: np.ndarray, sizes=None) -> np.ndarray:
    """(P, s) bool: is sample point k of patch i (``points`` (P, s, 3), patch ``normals`` (P, 3))
    buried, i.e. do its test rays first meet back faces, all but a share below
    :data:`OPEN_COSINE_SHARE` of their cosine weight (the normal's ray among them), or does a
    surface facing it lie on it (:func:`in_contact`)? ``normals`` may also be (P, s, 3), one per
    point. ``sizes`` (P,): the patches' longest edges, which the ray offset scales with
    (``numerics.RADIOSITY_OFFSET_REL``; default 0)."""
    P, s = points.shape[:2]
    nrm = normals.reshape(-1, 3) if np.ndim(normals) == 3 else np.repeat(normals, s, axis=0)
    size = np.repeat(np.zeros(P) if sizes is None else np.asarray(sizes, np.float64), s)
    o = radiosity_offset_points(points.reshape(-1, 3) - accel.center, nrm, size) + accel.center
    # the normal's ray first, the rings only where it meets a back face
    out = _back_hits(scene, accel, o, nrm[:, None]).reshape(-1)
    if out.any():
        d = _directions(nrm[out])                          # (k, R, 3)
        w = np.einsum("krd,kd->kr", d, nrm[out])           # cos θ of each ray
        open_w = (w * ~_back_hits(scene, accel, o[out], d)).sum(axis=1)
        out[out] = open_w < OPEN_COSINE_SHARE * w.sum(axis=1)
    out[~out] = in_contact(accel, points.reshape(-1, 3)[~out], nrm[~out], size[~out])
    return out.reshape(P, s)


def _back_hits(scene, accel, origins: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    """(k, R) bool: does the ray from each origin (k, 3) along each of its directions (k, R, 3)
    first meet a back face?"""
    k, R = dirs.shape[:2]
    d = dirs.reshape(-1, 3)
    hit = trace(scene, np.repeat(origins, R, axis=0), d, accel=accel)
    tri = hit["triangle"]
    verts, faces = scene.flat()[:2]
    tv = verts[faces[np.maximum(tri, 0)]]
    n_hit = np.cross(tv[:, 1] - tv[:, 0], tv[:, 2] - tv[:, 0])
    return ((tri >= 0) & (np.einsum("ij,ij->i", n_hit, d) > 0)).reshape(k, R)


def openness(scene, accel, points: np.ndarray, normals: np.ndarray, sizes=None) -> np.ndarray:
    """(P,) share of each patch's sample points that are not buried."""
    return 1.0 - buried(scene, accel, points, normals, sizes).mean(axis=1)


#: :func:`open_points`: a patch with buried sample points draws this many more rounds of as many
#: points, to measure its openness more finely and to find open points to replace the buried ones.
OPEN_ROUNDS = 8


def open_points(scene, accel, pt, points: np.ndarray, sizes, seed: int = 0, rounds: int = OPEN_ROUNDS):
    """``(share, points)``: each patch's openness, and sample points (P, s, 3) on its open part.

    Patches whose ``points`` are all open keep them. A patch with a buried point draws ``rounds``
    more sets of s points; its share is the open fraction of all its (rounds + 1)·s points, and
    its sample points are s of the open ones (repeated if fewer). Form factors from these points
    are those of the visible part, so they need no 1/o scaling (a closed scene's rows still sum to
    1), and a patch that is mostly buried but shows a corner is not taken for fully buried (with 4
    points, a floor patch at the foot of a cube was, and kept B = E). A patch with no open point
    among them all is buried (share 0) and keeps its points.

    A patch whose s points are all open is also tested on ``rounds`` more rounds (the
    continuation of :func:`radiosity.form_factors.sample_points`' sequence for ``seed``): where
    one of those is buried its share is the open fraction of them all, below 1, and it keeps its
    points. Without this a floor patch the cube covers a third of had all of 4 points open about
    a third of the time and counted as open, so every wall saw it whole: rows of the walls facing
    a cube standing in a closed room came out up to 2.5e-3 high from those patches alone.
    """
    P, s = points.shape[:2]
    sizes = np.asarray(sizes, np.float64)
    merged = getattr(pt, "elements", None) is not None
    b = buried(scene, accel, points, grouping.point_normals(pt, points) if merged else pt.normal, sizes)
    share = 1.0 - b.mean(axis=1)
    out = np.array(points, np.float64, copy=True)
    if rounds < 1:
        return share, out

    def more_points(idx, n, rng):
        """``n`` points on each patch ``idx`` and their normals: a merged patch's spread over its
        triangles by area, each with its triangle's normal."""
        if merged:
            pts, ids = grouping.sample_points(pt, n, rng, elements=True)
            return pts[idx], pt.elements.normal[ids[idx]]
        sub = patches_mod.Patches(corners=pt.corners[idx], parent_face=pt.triangle[idx], area=pt.area[idx],
                                  normal=pt.normal[idx], centroid=pt.centroid[idx])
        return sub.sample_points(n, rng), pt.normal[idx]

    clear = np.flatnonzero(~b.any(axis=1))
    if len(clear):
        more, more_n = more_points(clear, s * (rounds + 1), np.random.default_rng(seed))
        more_n = more_n[:, s:] if np.ndim(more_n) == 3 else more_n
        share[clear] = 1.0 - np.concatenate([b[clear], buried(scene, accel, more[:, s:], more_n, sizes[clear])],
                                            axis=1).mean(axis=1)
    part = np.flatnonzero(b.any(axis=1))
    if len(part) == 0:
        return share, out
    extra, extra_n = more_points(part, s * rounds, np.random.default_rng(seed + 104729))
    eb = buried(scene, accel, extra, extra_n, sizes[part])
    cand = np.concatenate([points[part], extra], axis=1)             # (m, (rounds + 1)·s, 3)
    ok = ~np.concatenate([b[part], eb], axis=1)
    share[part] = ok.mean(axis=1)
    for r, i in enumerate(part):
        good = np.flatnonzero(ok[r])
        if len(good):
            out[i] = cand[r, good[np.arange(s) % len(good)]]
    return share, out
