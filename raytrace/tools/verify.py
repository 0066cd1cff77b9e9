"""Cross-checking our BVH queries against Embree on the same rays and triangles.

Agreement rules, per ray:

* hit/miss must agree;
* distances agree within ``numerics.VERIFY_T_REL`` of the scene extent, plus
  ``numerics.VERIFY_T_GRAZING`` of it over |cos θ| for grazing rays (ill-conditioned distances);
* the triangle must be the same, or the two triangles must share a vertex position (a ray
  through a shared edge or vertex may be claimed by either neighbour), or the two hits must be at
  the same distance (coplanar or duplicate triangles).

A ray that disagrees (other than by distance on the same triangle) but passes within
``numerics.VERIFY_EDGE_REL`` of the scene extent of an edge of a triangle either engine reported
is counted as *ambiguous*: float32 cannot tell which side
of that edge it passes (both engines are right to their precision). It is reported, not failed.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from raytrace import numerics
from raytrace.accel.accel import Accel, trace
from raytrace.render.camera import camera_params
from raytrace.tools.embree_ref import EmbreeReference


@dataclass
class Agreement:
    rays: int
    hits_ours: int
    hits_embree: int
    hit_mismatch: int      # one hit, the other missed
    t_mismatch: int        # both hit, distance differs beyond tolerance
    triangle_mismatch: int  # both hit at the same distance but on unrelated triangles
    same_triangle: int
    neighbour_triangle: int
    ambiguous: int = 0      # disagreements within float32 reach of a reported triangle's edge

    @property
    def ok(self) -> bool:
        return self.hit_mismatch == 0 and self.t_mismatch == 0 and self.triangle_mismatch == 0

    def summary(self) -> str:
        return (f"{self.rays} rays: ours hit {self.hits_ours}, Embree hit {self.hits_embree}; "
                f"same triangle {self.same_triangle}, neighbour/coplanar {self.neighbour_triangle}, "
                f"edge-ambiguous {self.ambiguous}; "
                f"disagree: hit/miss {self.hit_mismatch}, distance {self.t_mismatch}, "
                f"triangle {self.triangle_mismatch}")


def compare(accel: Accel, triangles_local: np.ndarray, origins, directions, ours: dict, ref: dict) -> Agreement:
    """Compare two closest-hit results (world-space rays; ``triangles_local`` re-centred)."""
    h1, h2 = ours["triangle"] >= 0, ref["triangle"] >= 0
    both = h1 & h2
    tol = numerics.VERIFY_T_REL * accel.extent
    dt = np.abs(np.where(both, ours["t"], 0) - np.where(both, ref["t"], 0))
    tri = triangles_local[np.maximum(ours["triangle"], 0)]
    nrm = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-300)
    dirs = np.asarray(directions, np.float64)
    dirs = dirs / np.linalg.norm(dirs, axis=1, keepdims=True)
    cos = np.maximum(np.abs((nrm * dirs).sum(1)), 1e-12)
    t_bad = both & (dt > tol + numerics.VERIFY_T_GRAZING * accel.extent / cos)
    same = both & (ours["triangle"] == ref["triangle"])
    a = triangles_local[np.maximum(ours["triangle"], 0)]
    b = triangles_local[np.maximum(ref["triangle"], 0)]
    # triangles sharing a vertex position (within tolerance): neighbours at an edge or a vertex
    close = np.linalg.norm(a[:, :, None, :] - b[:, None, :, :], axis=-1) <= tol
    neighbour = both & ~same & ~t_bad & (close.any(axis=(1, 2)) | (dt <= tol))
    tri_bad = both & ~same & ~t_bad & ~neighbour
    hm = h1 != h2
    bad = hm | t_bad | tri_bad
    o = accel.to_local(origins).astype(np.float64)
    d = np.asarray(directions, np.float64)
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    eps = numerics.VERIFY_EDGE_REL * accel.extent
    amb = np.zeros_like(bad)
    for res in (ours, ref):
        idx = np.where(bad & (res["triangle"] >= 0))[0]
        if len(idx):
            m = edge_margin(o[idx], d[idx], triangles_local[res["triangle"][idx]])
            amb[idx] |= np.abs(m) <= eps
    # a distance mismatch on the same triangle is never excused: there the two engines disagree
    # about one plane, not about which side of an edge the ray passes
    amb &= ~(t_bad & (ours["triangle"] == ref["triangle"]))
    bad = hm | t_bad | tri_bad
    return Agreement(len(h1), int(h1.sum()), int(h2.sum()), int((hm & ~amb).sum()), int((t_bad & ~amb).sum()),
                     int((tri_bad & ~amb).sum()), int(same.sum()), int(neighbour.sum()), int((bad & amb).sum()))


def edge_margin(o, d, tri) -> np.ndarray:
    """Signed distance (float64) from where each ray meets its triangle's plane to the nearest edge.

    Positive inside the triangle. o, d (n, 3); tri (n, 3, 3).
    """
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    n = np.cross(b - a, c - a)
    denom = (n * d).sum(1)
    t = np.where(denom != 0, ((a - o) * n).sum(1) / np.where(denom != 0, denom, 1), 0.0)
    p = o + t[:, None] * d
    nn = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    margins = []
    for e0, e1 in ((a, b), (b, c), (c, a)):
        e = e1 - e0
        inward = np.cross(nn, e)
        inward /= np.maximum(np.linalg.norm(inward, axis=1, keepdims=True), 1e-300)
        margins.append(((p - e0) * inward).sum(1))
    return np.min(margins, axis=0)


def camera_and_random_rays(scene, accel: Accel, n: int, seed: int = 0):
    """World-space rays: half through the camera's pixels, half random (origins in the bounds)."""
    rng = np.random.default_rng(seed)
    n_cam = n // 2
    side = max(1, int(np.sqrt(n_cam)))
    cam = camera_params(scene.camera, side, side, np.zeros(3))
    f, r, u = (np.array(list(v), np.float64) for v in (cam.forward, cam.right, cam.up))
    xs = (np.arange(side) + rng.random(side)) / side * 2 - 1
    sx, sy = np.meshgrid(xs * cam.half_height, -xs * cam.half_height)
    sx, sy = sx.ravel(), sy.ravel()
    if scene.camera.kind == "perspective":
        d_cam = f + sx[:, None] * r + sy[:, None] * u
        o_cam = np.broadcast_to(scene.camera.position, d_cam.shape)
    else:
        o_cam = scene.camera.position + sx[:, None] * r + sy[:, None] * u
        d_cam = np.broadcast_to(f, o_cam.shape)
    lo, hi = scene.bounds
    n_rand = n - len(d_cam)
    o_rand = lo + rng.random((n_rand, 3)) * (hi - lo)
    d_rand = rng.normal(size=(n_rand, 3))
    o = np.concatenate([o_cam, o_rand])
    d = np.concatenate([d_cam, d_rand])
    return o, d / np.linalg.norm(d, axis=1, keepdims=True)


def verify(scene, origins, directions, accel: Accel | None = None) -> Agreement:
    """Trace the same world-space rays through our BVH and Embree and compare."""
    accel = accel or Accel(scene)
    ours = trace(scene, origins, directions, accel=accel)
    tri_local = (scene.triangles - accel.center).astype(np.float32)
    embree = EmbreeReference(tri_local)
    d = np.asarray(directions, np.float64)
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    ref = embree.closest(accel.to_local(origins), d.astype(np.float32))
    return compare(accel, tri_local.astype(np.float64), origins, directions, ours, ref)
