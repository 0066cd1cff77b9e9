"""Cubic Bézier curves swept into tubes (``type = "bezier_curve"``).

``points`` holds 3n + 1 control points: n cubic segments, each starting where the last ended
(4 points for one segment). The curve C(t) is sampled ``resolution`` times per segment; a circle of
``radius`` with ``sections`` points is swept along it in rotation-minimizing frames (the double
reflection method of Wang, Jüttler, Zheng and Liu, "Computation of rotation minimizing frames",
ACM TOG 2008), so the tube does not twist; both ends are closed by flat caps (a crease: the caps
share no vertex with the side). UVs: u along the curve (0 at the first point, 1 at the last, by
sample index), v around the tube; the caps are disks mapped to [0, 1]². Side normals are the
exact radial directions.
"""
from __future__ import annotations

import numpy as np

from raytrace.scene.bezier import BASIS


def segments(points: np.ndarray) -> np.ndarray:
    """(n, 4, 3) control points of the n cubic segments of a 3n + 1 point chain."""
    n = (len(points) - 1) // 3
    return np.stack([points[3 * k:3 * k + 4] for k in range(n)])


def sample(points: np.ndarray, resolution: int):
    """Centre points (M, 3) and unit tangents (M, 3) along the chain, M = n·resolution + 1."""
    segs = segments(points)
    t = np.linspace(0.0, 1.0, resolution + 1)
    pw = np.stack([t ** 3, t ** 2, t, np.ones_like(t)], -1) @ BASIS
    dpw = np.stack([3 * t ** 2, 2 * t, np.ones_like(t), np.zeros_like(t)], -1) @ BASIS
    c = np.concatenate([pw @ s if k == 0 else (pw @ s)[1:] for k, s in enumerate(segs)])
    d = np.concatenate([dpw @ s if k == 0 else (dpw @ s)[1:] for k, s in enumerate(segs)])
    # where the derivative vanishes (coincident control points) use the chord to a neighbour
    chord = np.gradient(c, axis=0)
    length = np.linalg.norm(d, axis=1)
    scale = max(float(np.ptp(points, axis=0).max()), 1e-300)
    d = np.where((length <= 1e-9 * scale)[:, None], chord, d)
    length = np.linalg.norm(d, axis=1)
    return c, d / np.where(length > 0, length, 1.0)[:, None]


def frames(c: np.ndarray, tangents: np.ndarray) -> np.ndarray:
    """Rotation-minimizing normals (M, 3) along the samples (double reflection)."""
    t0 = tangents[0]
    helper = np.eye(3)[int(np.argmin(np.abs(t0)))]
    r = np.cross(t0, helper)
    r /= np.linalg.norm(r)
    out = [r]
    for i in range(len(c) - 1):
        v1 = c[i + 1] - c[i]
        c1 = v1 @ v1
        if c1 == 0.0:
            out.append(r)
            continue
        rl = r - (2.0 / c1) * (v1 @ r) * v1
        tl = tangents[i] - (2.0 / c1) * (v1 @ tangents[i]) * v1
        v2 = tangents[i + 1] - tl
        c2 = v2 @ v2
        r = rl - (2.0 / c2) * (v2 @ rl) * v2 if c2 > 0 else rl
        r = r - (r @ tangents[i + 1]) * tangents[i + 1]
        r /= np.linalg.norm(r)
        out.append(r)
    return np.array(out)


def tube(points, radius: float, resolution: int, sections: int):
    """Vertices, faces, unit normals and UVs of the swept tube with its two end caps."""
    points = np.asarray(points, np.float64)
    c, t = sample(points, resolution)
    nrm = frames(c, t)
    bin_ = np.cross(t, nrm)
    m, s = len(c), sections
    theta = np.linspace(0.0, 2 * np.pi, s + 1)                 # the last column repeats the first: the seam
    radial = np.cos(theta)[None, :, None] * nrm[:, None] + np.sin(theta)[None, :, None] * bin_[:, None]
    radial[:, s] = radial[:, 0]                                # the seam's two columns at the same points
    side_v = (c[:, None] + radius * radial).reshape(-1, 3)
    side_n = radial.reshape(-1, 3)
    uu, vv = np.meshgrid(np.linspace(0.0, 1.0, m), np.linspace(0.0, 1.0, s + 1), indexing="ij")
    side_uv = np.stack([uu, vv], -1).reshape(-1, 2)
    i, j = np.meshgrid(np.arange(m - 1), np.arange(s), indexing="ij")
    a = (i * (s + 1) + j).ravel()
    b, cc, d = a + (s + 1), a + (s + 2), a + 1
    faces = [np.stack([a, cc, b], 1), np.stack([a, d, cc], 1)]   # outward: ∂p/∂θ × ∂p/∂u
    verts, norms, uvs = [side_v], [side_n], [side_uv]
    base = len(side_v)
    for end, sign in ((0, -1.0), (m - 1, 1.0)):
        ring = c[end] + radius * radial[end, :s]
        verts += [c[end][None], ring]
        norms.append(np.repeat(sign * t[end][None], s + 1, 0))
        uvs.append(np.concatenate([[[0.5, 0.5]], np.stack([0.5 + 0.5 * np.cos(theta[:s]),
                                                           0.5 + 0.5 * np.sin(theta[:s])], 1)]))
        k = np.arange(s)
        rim = base + 1 + k, base + 1 + (k + 1) % s
        centre = np.full(s, base)
        faces.append(np.stack([centre, rim[0], rim[1]] if sign > 0 else [centre, rim[1], rim[0]], 1))
        base += s + 1
    return (np.concatenate(verts), np.concatenate(faces).astype(np.int64), np.concatenate(norms),
            np.concatenate(uvs))


def triangle_count(n_points: int, resolution: int, sections: int) -> int:
    return 2 * sections * ((n_points - 1) // 3) * resolution + 2 * sections
