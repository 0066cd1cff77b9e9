"""How much of each patch is open to the scene: sample points buried inside closed objects.

A patch cut from the floor can reach under a block that stands on it, and one cut from the
ceiling can reach over a lamp that hangs just below it. Its form factors average over its sample
points, and those under the block see only the block's inside (back faces, which reflect
nothing), so the patch's radiosity B comes out as the mean over the visible part *and* the
buried part: too dark where it shows, and too dark as a source for everything it lights.

Here a sample point is *buried* when every one of ``BURIED_RAYS`` test rays (the normal, and
rings at 45° and 80° from it) first hits a back face: it lies inside a closed volume or right
under another surface. A floor point under a table top is not buried (its 80° rays reach the
walls), nor is one beside a block. The patch's openness o is the share of its sample points not
buried, and the solve works with its visible part (area o·A, form factors F_ij / o, so
reciprocity o·A_i·F_ij/o = A_i·F_ij still holds): B is then the radiosity of what can be seen.
Fully buried patches (o = 0) keep B = E.

Measured on the classic Cornell box against a path tracer (docs/performance.md): the rendered
indirect light came out 2 % too dark at 884 patches before, 0.4 % after.
"""
from __future__ import annotations

import numpy as np

from raytrace.accel.accel import trace
from raytrace.numerics import offset_points

#: Test-ray directions per sample point: the normal, then (polar angle, count) rings about it.
RINGS = ((45.0, 6), (80.0, 6))
BURIED_RAYS = 1 + sum(n for _, n in RINGS)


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


def buried(scene, accel, points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """(P, s) bool: is sample point k of patch i (``points`` (P, s, 3), patch ``normals`` (P, 3))
    buried, i.e. does every test ray from it first meet a back face?"""
    P, s = points.shape[:2]
    nrm = np.repeat(normals, s, axis=0)
    d = _directions(nrm)                                   # (P·s, R, 3)
    o = offset_points(points.reshape(-1, 3) - accel.center, nrm, accel.extent) + accel.center
    o = np.repeat(o[:, None], d.shape[1], axis=1)
    hit = trace(scene, o.reshape(-1, 3), d.reshape(-1, 3), accel=accel)
    tri = hit["triangle"]
    verts, faces = scene.flat()[:2]
    tv = verts[faces[np.maximum(tri, 0)]]
    n_hit = np.cross(tv[:, 1] - tv[:, 0], tv[:, 2] - tv[:, 0])
    back = (tri >= 0) & (np.einsum("ij,ij->i", n_hit, d.reshape(-1, 3)) > 0)
    return back.reshape(P, s, -1).all(axis=2)


def openness(scene, accel, points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """(P,) share of each patch's sample points that are not buried."""
    return 1.0 - buried(scene, accel, points, normals).mean(axis=1)
