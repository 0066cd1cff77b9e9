"""The first bounce of point, spot and directional lights in the radiosity exchange: each patch's
direct irradiance H from them, with a shadow ray from each of its sample points
(B = E + ρ·H + ρ·F·B; :mod:`radiosity.pipeline`)."""
from __future__ import annotations

import numpy as np

from raytrace.accel.accel import Accel, occluded
from raytrace.numerics import SHADOW_END_REL, offset_points


def punctual_irradiance(scene, accel: Accel, points: np.ndarray, normals: np.ndarray,
                        share: np.ndarray | None = None) -> np.ndarray:
    """(P, 3) direct irradiance of each patch from the scene's point, spot and directional lights.

    ``points`` (P, s, 3) are the patches' sample points (:func:`radiosity.form_factors.sample_points`),
    ``normals`` (P, 3) their (one-sided) normals. At each point: I·cos θ/d² for a point or spot light
    (I/1 with ``falloff = "none"``; a spot weighted by the renderer's smoothstep between its cones),
    I·cos θ for a directional one, 0 where cos θ ≤ 0 or a shadow ray (``raytrace.occluded``, from the
    point lifted off the patch as the renderer lifts its shadow rays, to just short of the light)
    finds geometry. The mean is over the patch's visible sample points (``share``: its openness,
    :mod:`radiosity.openness`; buried points are in shadow anyway), as B is the visible part's.
    """
    P, s = points.shape[:2]
    H = np.zeros((P, 3))
    lights = [lt for lt in scene.lights if lt.kind != "area" and np.any(np.asarray(lt.intensity) > 0)]
    if not lights or P == 0:
        return H
    nrm = np.repeat(normals / np.linalg.norm(normals, axis=1, keepdims=True), s, axis=0)
    p = points.reshape(-1, 3)
    o = offset_points(p - accel.center, nrm, accel.extent) + accel.center
    for lt in lights:
        inten = np.asarray(lt.intensity, np.float64).reshape(-1)
        inten = np.broadcast_to(inten, (3,)) if inten.size == 1 else inten
        if lt.kind == "directional":
            d = -np.asarray(lt.direction, np.float64)
            d = np.broadcast_to(d / np.linalg.norm(d), p.shape)
            dist = np.full(len(p), np.inf)
            scale = np.ones(len(p))
        else:
            to = np.asarray(lt.position, np.float64) - p
            dist = np.linalg.norm(to, axis=1)
            d = to / np.maximum(dist, 1e-30)[:, None]
            scale = 1.0 / np.maximum(dist ** 2, 1e-30) if lt.falloff == "inverse_square" else np.ones(len(p))
            if lt.kind == "spot":
                axis = np.asarray(lt.direction, np.float64)
                c = -(d @ (axis / np.linalg.norm(axis)))
                lo, hi = np.cos(np.radians(lt.outer_deg)), np.cos(np.radians(lt.inner_deg))
                if hi - lo > 1e-6:
                    t = np.clip((c - lo) / (hi - lo), 0.0, 1.0)
                    scale = scale * t * t * (3.0 - 2.0 * t)
                else:
                    scale = np.where(c < lo, 0.0, scale)
        cos = np.einsum("ij,ij->i", nrm, d)
        lit = (cos > 0) & (scale > 0)
        idx = np.flatnonzero(lit)
        if idx.size:
            tmax = dist[idx] * (1.0 - SHADOW_END_REL)
            blocked = occluded(scene, o[idx], np.ascontiguousarray(d[idx]), tmax, accel=accel)
            lit[idx[blocked]] = False
        e = np.where(lit, cos * scale, 0.0)
        H += e.reshape(P, s).sum(axis=1)[:, None] * inten[None, :]
    seen = s * (np.ones(P) if share is None else share)
    return np.where(seen[:, None] > 0, H / np.maximum(seen, 1e-300)[:, None], 0.0)
