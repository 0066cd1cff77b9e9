"""Which pieces of a distributed render start first: the costliest, by an estimate, so that the
pieces still running at the end are cheap ones and the workers finish together (the
longest-first rule of list scheduling). Only the order changes, never a pixel.

A piece's estimate is its pixel count, plus, for each mirror or glass object, the pixels of the
piece inside the object's bounding box as the camera sees it, times the extra rays such a pixel
starts. On the default scene at 512², 16 spp in 16 tiles, the two tiles over the glass sphere
take half of the time (a third of the rays); in row order they came last and one worker ran alone
for the last one.
"""
from __future__ import annotations

import numpy as np

#: extra cost, in camera rays, of a pixel that sees a mirror (one reflected path) or glass (a
#: reflected and a refracted ray at every interface); measured on the default scene, the tiles
#: over its glass sphere took 7-10 times as long as the walls', those over the mirror 2-3 times
MIRROR_COST, GLASS_COST = 1.0, 8.0


def screen_box(camera, width: int, height: int, lo: np.ndarray, hi: np.ndarray):
    """The pixel rectangle (x0, y0, x1, y1) covering the box [lo, hi] as ``camera`` sees it: None
    when it is behind the camera, the whole image when it reaches behind it."""
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])], float)
    f = camera.look_at - camera.position
    f = f / np.linalg.norm(f)
    r = np.cross(f, camera.up)
    r = r / np.linalg.norm(r)
    u = np.cross(r, f)
    d = corners - camera.position
    z = d @ f
    aspect = width / height
    if camera.kind == "perspective":
        if np.all(z <= 0):
            return None
        if np.any(z <= 0):
            return 0.0, 0.0, float(width), float(height)
        half = np.tan(np.radians(camera.fov_deg) / 2)
        sx, sy = (d @ r) / z, (d @ u) / z
    else:
        half = camera.view_height / 2
        sx, sy = d @ r, d @ u
    px = (sx / (half * aspect) + 1.0) * 0.5 * width    # camera_ray's film mapping, inverted
    py = (1.0 - sy / half) * 0.5 * height
    return float(px.min()), float(py.min()), float(px.max()), float(py.max())


def piece_costs(scene, camera, width: int, height: int, crops) -> np.ndarray:
    """The estimated cost of each crop (x0, y0, x1, y1) of a render of ``scene`` from ``camera``."""
    crops = np.asarray(crops, float).reshape(-1, 4)
    cost = (crops[:, 2] - crops[:, 0]) * (crops[:, 3] - crops[:, 1])
    for o in scene.objects:
        m = scene.materials[o.material]
        extra = GLASS_COST if np.max(m.kt) > 0 else MIRROR_COST if np.max(m.kr) > 0 else 0.0
        if not extra or not len(o.vertices):
            continue
        box = screen_box(camera, width, height, o.vertices.min(axis=0), o.vertices.max(axis=0))
        if box is None:
            continue
        w = np.clip(np.minimum(crops[:, 2], box[2]) - np.maximum(crops[:, 0], box[0]), 0, None)
        h = np.clip(np.minimum(crops[:, 3], box[3]) - np.maximum(crops[:, 1], box[1]), 0, None)
        cost += extra * w * h
    return cost


def costliest_first(items: list, scene, width: int, height: int) -> list:
    """``items`` (frame, crop, camera, ...) ordered by :func:`piece_costs`, the costliest first
    (ties in their given order)."""
    cost = np.zeros(len(items))
    for frame in {it[0] for it in items}:
        mine = [i for i, it in enumerate(items) if it[0] == frame]
        cost[mine] = piece_costs(scene, items[mine[0]][2], width, height, [items[i][1] for i in mine])
    return [items[i] for i in np.argsort(-cost, kind="stable")]
