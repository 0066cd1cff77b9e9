"""Where and against what the radiosity studies measure: fixed points on the surfaces and the
patch under each, the error of objects' mean radiosity and of object-to-object form factors, and
the two configurations with closed-form answers (the white furnace, two unit squares)."""
from __future__ import annotations

import numpy as np
import trimesh

from radiosity import analytic
from radiosity.openness import buried
from raytrace.accel.accel import Accel


def fixed_points(scene, n: int = 4000, seed: int = 0, skip_emissive: bool = True, skip_buried: bool = True):
    """(triangle ids, points (k, 3)) drawn area-uniformly on the scene's triangles: n draws, less
    those buried inside closed objects (``radiosity.openness``; nobody sees them, and the solve
    gives each patch the radiosity of its visible part)."""
    verts, faces, _, mats, _ = scene.flat()
    tri = verts[faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    if skip_emissive:
        emissive = np.array([np.any(scene.materials[m].emission > 0) for m in mats])
        area = np.where(emissive, 0.0, area)
    rng = np.random.default_rng(seed)
    t = rng.choice(len(tri), size=n, p=area / area.sum())
    r = rng.random((n, 2))
    s = np.sqrt(r[:, 0])
    u, v = 1.0 - s, r[:, 1] * s
    p = u[:, None] * tri[t, 0] + v[:, None] * tri[t, 1] + (1.0 - u - v)[:, None] * tri[t, 2]
    if skip_buried:
        nrm = np.cross(tri[t, 1] - tri[t, 0], tri[t, 2] - tri[t, 0])
        keep = ~buried(scene, Accel(scene), p[:, None], nrm / np.linalg.norm(nrm, axis=1, keepdims=True))[:, 0]
        t, p = t[keep], p[keep]
    return t, p


def patch_at(pt, tri_ids, points) -> np.ndarray:
    """Index of the patch containing each point (cut from that point's triangle)."""
    out = np.full(len(points), -1, np.int64)
    order = np.argsort(pt.triangle, kind="stable")
    tsorted = pt.triangle[order]
    for t in np.unique(tri_ids):
        sel = np.flatnonzero(tri_ids == t)
        lo, hi = np.searchsorted(tsorted, [t, t + 1])
        cand = order[lo:hi]
        if len(cand) == 0:
            continue
        c = pt.corners[cand]                              # (k, 3, 3)
        e1, e2 = c[:, 1] - c[:, 0], c[:, 2] - c[:, 0]
        d = points[sel][:, None, :] - c[None, :, 0]        # (m, k, 3)
        d11, d12, d22 = (e1 * e1).sum(-1), (e1 * e2).sum(-1), (e2 * e2).sum(-1)
        d1, d2 = (d * e1).sum(-1), (d * e2).sum(-1)
        den = d11 * d22 - d12 * d12
        b1 = (d22 * d1 - d12 * d2) / den
        b2 = (d11 * d2 - d12 * d1) / den
        inside = np.minimum(np.minimum(b1, b2), 1.0 - b1 - b2)   # ≥ 0 inside; the largest wins
        out[sel] = cand[np.argmax(inside, axis=1)]
    return out


def point_values(sol, tri_ids, points) -> np.ndarray:
    return sol.B[patch_at(sol.patches, tri_ids, points)]


def object_error(sol, ref) -> float:
    """Largest relative error of an object's area-mean B (any channel), emitters excluded."""
    worst = 0.0
    for name, o in ref.stats["objects"].items():
        b_ref = np.asarray(o["mean_B"])
        b = np.asarray(sol.stats["objects"].get(name, {}).get("mean_B", np.nan))
        if np.all(b_ref > 0):
            worst = max(worst, float(np.max(np.abs(b - b_ref) / b_ref)))
    return worst


def furnace_scene(rho: float = 0.8, L: float = 1.0) -> dict:
    """A closed 1×2×3 box, faces turned inwards, every surface with reflectance ρ and radiance L."""
    box = trimesh.creation.box(extents=[1.0, 2.0, 3.0])
    return {"camera": {"position": [0, 0, 5], "look_at": [0, 0, 0]},
            "materials": {"w": {"kd": rho, "emission": L}},
            "objects": [{"name": "box", "type": "mesh", "material": "w", "vertices": box.vertices.tolist(),
                         "faces": box.faces[:, ::-1].tolist()}]}


def plates_scenes() -> dict:
    """The two closed-form configurations: name → (scene dict, exact F from object 0 to object 1)."""
    cam = {"position": [0, 0, 5], "look_at": [0, 0, 0]}
    quad = lambda name, tf: {"name": name, "type": "quad", "material": "m", "size": [1, 1], "transforms": tf}  # noqa
    mats = {"m": {"kd": 0.5}}
    facing = [{"rotate": [1, 0, 0], "degrees": 180}, {"translate": [0, 0, 1]}]
    perp = [{"rotate": [1, 0, 0], "degrees": -90}, {"translate": [0, -0.5, 0.5]}]
    return {
        "parallel": ({"camera": cam, "materials": mats, "objects": [quad("a", []), quad("b", facing)]},
                     float(analytic.parallel_rectangles(1, 1, 1))),
        "perpendicular": ({"camera": cam, "materials": mats, "objects": [quad("a", []), quad("b", perp)]},
                          float(analytic.perpendicular_rectangles(1, 1, 1))),
    }


def object_ff(pt, F, a: int = 0, b: int = 1) -> float:
    """Area-weighted form factor from object a to object b."""
    ia, ib = pt.object == a, pt.object == b
    return float((pt.area[ia, None] * F[np.ix_(ia, ib)]).sum() / pt.area[ia].sum())

