"""Shading modes per object: flat (geometric normal), Phong (interpolated normal, lit per sample)
and Gouraud (lit at the vertices, colours interpolated), checked against a hand computation."""
import numpy as np
import pytest

import raytrace

KA, KD, KS, N, IA, I = 0.1, 0.6, 0.3, 12.0, 0.2, 1.5
LIGHT = np.array([2.0, 3.0, 6.0])


def scene(mode, at):
    return {"camera": {"type": "orthographic", "position": [at[0], at[1], 10], "look_at": [at[0], at[1], 0],
                       "view_height": 1e-4},
            "ambient": IA, "materials": {"m": {"ka": KA, "kd": KD, "ks": KS, "shininess": N}},
            "lights": [{"type": "point", "position": LIGHT.tolist(), "intensity": I, "falloff": "none"}],
            "objects": [{"type": "uv_sphere", "rings": 8, "segments": 12, "material": "m", "shading": mode}]}


def phong(p, n, v):
    l = LIGHT - p
    l /= np.linalg.norm(l)
    ndl = n @ l
    if ndl <= 0:
        return IA * KA
    r = 2 * ndl * n - l
    return IA * KA + I * (KD * ndl + KS * max(r @ v, 0.0) ** N) / np.pi   # I an irradiance (no falloff)


@pytest.mark.parametrize("at", [(0.2, 0.15), (0.35, -0.3)])
def test_modes_match_hand_computation(at):
    sc = raytrace.load_scene(scene("flat", at))
    hit = raytrace.trace(sc, [[at[0], at[1], 10.0]], [[0, 0, -1.0]])
    tri = sc.objects[0].faces[hit["triangle"][0]]
    u, v = hit["barycentric"][0]
    w = np.array([1 - u - v, u, v])
    P = sc.objects[0].vertices[tri]
    Nv = sc.objects[0].normals[tri]
    p = np.array([at[0], at[1], 10.0 - hit["t"][0]])
    view = np.array([0, 0, 1.0])
    ng = np.cross(P[1] - P[0], P[2] - P[0])
    ng /= np.linalg.norm(ng)
    ns = w @ Nv
    ns /= np.linalg.norm(ns)
    expect = {"flat": phong(p, ng, view), "phong": phong(p, ns, view),
              "gouraud": sum(w[k] * phong(P[k], Nv[k], view) for k in range(3))}
    got = {m: raytrace.render(scene(m, at), width=1, height=1, spp=1).image[0, 0, 0] for m in expect}
    for m in expect:
        assert got[m] == pytest.approx(expect[m], rel=2e-4), (m, got, expect)
    assert len({round(float(x), 4) for x in got.values()}) == 3  # the three modes really differ here


def test_smooth_and_shading_keys():
    d = scene("gouraud", (0, 0))
    o = raytrace.load_scene(d).objects[0]
    assert o.shading == "gouraud" and o.smooth
    d["objects"][0]["smooth"] = False
    with pytest.raises(raytrace.SceneError, match="contradicts"):
        raytrace.load_scene(d)
