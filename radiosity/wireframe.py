"""The bake's element edges drawn over its preview (``radiosity bake --preview --wireframe``), so a
reader sees where the elements went: each patch or leaf edge projected with the scene's camera
(the conventions of :mod:`raytrace.render.camera`) and drawn one pixel wide, edges whose midpoint
a nearer surface hides left out (one ray from the camera per edge)."""
from __future__ import annotations

import numpy as np
from PIL import Image, ImageDraw

from raytrace.accel.accel import trace
from raytrace.render.film import atomic_write, written_path

#: the lines' colour (8-bit sRGB) and the share of an edge's distance a hit may fall short of it
#: and still count as the edge itself (the surface the edge lies on)
COLOUR = (255, 255, 255)
HIDDEN_REL = 2e-3


def unique_edges(corners: np.ndarray) -> np.ndarray:
    """(E, 2, 3) the distinct edges of triangles (P, 3, 3), each once whatever its direction."""
    a = corners.reshape(-1, 3)
    b = np.roll(corners, -1, axis=1).reshape(-1, 3)
    lo = a.min(axis=0)
    q = (float(np.linalg.norm(a.max(axis=0) - lo)) or 1.0) * 1e-9
    ka, kb = np.round((a - lo) / q).astype(np.int64), np.round((b - lo) / q).astype(np.int64)
    first = (ka[:, 0] < kb[:, 0]) | ((ka[:, 0] == kb[:, 0]) & ((ka[:, 1] < kb[:, 1]) | (
        (ka[:, 1] == kb[:, 1]) & (ka[:, 2] <= kb[:, 2]))))
    key = np.where(first[:, None], np.concatenate([ka, kb], 1), np.concatenate([kb, ka], 1))
    _, idx = np.unique(key, axis=0, return_index=True)
    return np.stack([a[idx], b[idx]], 1)


def project(camera, points: np.ndarray, width: int, height: int):
    """(pixel x, pixel y, depth along the view axis) of world points; depth ≤ 0 is behind."""
    f = camera.look_at - camera.position
    f = f / np.linalg.norm(f)
    r = np.cross(f, camera.up)
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    d = points - camera.position
    z = d @ f
    aspect = width / height
    if camera.kind == "perspective":
        h = np.tan(np.radians(camera.fov_deg) / 2)
        sx, sy = (d @ r) / np.maximum(z, 1e-30) / (h * aspect), (d @ u) / np.maximum(z, 1e-30) / h
    else:
        h = camera.view_height / 2
        sx, sy = (d @ r) / (h * aspect), (d @ u) / h
    return (sx + 1) * 0.5 * width, (1 - sy) * 0.5 * height, z


def draw_wireframe(image_path: str, scene, corners: np.ndarray, size: int) -> int:
    """Draw the edges of ``corners`` (P, 3, 3) over the preview image at ``image_path`` (rewritten
    atomically); returns the number of edges drawn."""
    edges = unique_edges(np.asarray(corners, np.float64))
    cam = scene.camera
    mid = edges.mean(axis=1)
    if cam.kind == "perspective":
        origin = np.broadcast_to(cam.position, mid.shape)
    else:
        f = (cam.look_at - cam.position) / np.linalg.norm(cam.look_at - cam.position)
        origin = mid - ((mid - cam.position) @ f)[:, None] * f
    to = mid - origin
    dist = np.linalg.norm(to, axis=1)
    hit = trace(scene, np.ascontiguousarray(origin), to / np.maximum(dist, 1e-30)[:, None])["t"]
    seen = hit >= dist * (1 - HIDDEN_REL)
    x, y, z = project(cam, edges.reshape(-1, 3), size, size)
    x, y, z = (v.reshape(-1, 2) for v in (x, y, z))
    seen &= (z > 0).all(axis=1)
    img = Image.open(written_path(image_path)).convert("RGB")   # within an OutputBatch: its staged file
    draw = ImageDraw.Draw(img)
    for (x0, x1), (y0, y1) in zip(x[seen], y[seen]):
        draw.line([(x0, y0), (x1, y1)], fill=COLOUR, width=1)
    atomic_write(image_path, lambda tmp: img.save(tmp, format="PNG"))
    return int(seen.sum())
