"""Bézier curves swept into tubes: the tube's radius about the curve, its ends, its normals."""
import numpy as np
import pytest
import trimesh

import raytrace
from raytrace import SceneError
from raytrace.scene import curves

CHAIN = [[0, 0, 0], [1, 0, 0], [2, 1, 0], [2, 2, 0], [2, 3, 0], [1, 4, 1], [0, 4, 2]]   # two segments


def bernstein(p, t):
    p = np.asarray(p, float)
    return ((1 - t) ** 3) * p[0] + 3 * t * (1 - t) ** 2 * p[1] + 3 * t * t * (1 - t) * p[2] + t ** 3 * p[3]


def curve_scene(**obj):
    return {"camera": {"position": [0, 0, 20], "look_at": [0, 0, 0]}, "materials": {"m": {}},
            "objects": [dict({"type": "bezier_curve", "material": "m"}, **obj)]}


def test_tube_surrounds_the_curve_at_its_radius():
    o = raytrace.load_scene(curve_scene(points=CHAIN, radius=0.2, resolution=32, sections=16)).objects[0]
    # the centre line passes through the chain's ends and joint, and C(½) of each segment
    c, _ = curves.sample(np.array(CHAIN, float), 32)
    np.testing.assert_allclose([c[0], c[32], c[64]], [CHAIN[0], CHAIN[3], CHAIN[6]])
    np.testing.assert_allclose(c[16], bernstein(CHAIN[:4], 0.5))
    np.testing.assert_allclose(c[48], bernstein(CHAIN[3:], 0.5))
    side = len(c) * 17
    ring = o.vertices[:side].reshape(len(c), 17, 3)
    np.testing.assert_allclose(np.linalg.norm(ring - c[:, None], axis=2), 0.2, rtol=1e-9)
    # each ring is square to the curve, and the side normals point out along the radius
    _, tang = curves.sample(np.array(CHAIN, float), 32)
    assert np.abs(np.einsum("rkc,rc->rk", ring - c[:, None], tang)).max() < 1e-9
    np.testing.assert_allclose(o.normals[:side], ((ring - c[:, None]) / 0.2).reshape(-1, 3), atol=1e-9)
    # faces point out: each face normal agrees with its corners' normals
    t = o.vertices[o.faces]
    fn = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    assert np.all(np.einsum("fc,fc->f", fn, o.normals[o.faces].sum(1)) > 0)
    # capped: a closed tube (every edge shared by two faces), caps on the end points
    m = trimesh.Trimesh(o.vertices, o.faces)
    m.merge_vertices(merge_tex=True, merge_norm=True)
    assert m.is_watertight
    section = 0.5 * 16 * np.sin(2 * np.pi / 16) * 0.2 ** 2   # the 16-gon swept along the curve
    assert np.isclose(m.volume, section * curve_length(CHAIN), rtol=0.01)


def curve_length(chain):
    c, _ = curves.sample(np.array(chain, float), 512)
    return np.linalg.norm(np.diff(c, axis=0), axis=1).sum()


@pytest.mark.parametrize("points, message", [
    ([[0, 0, 0], [1, 0, 0], [2, 0, 0]], "expected 3n \\+ 1 control points"),
    ([[0, 0, 0]] * 5, "expected 3n \\+ 1 control points"),
    ([[0, 0, 0]] * 4, "all control points coincide"),
    ([[0, 0, 0], [1, 0], [2, 0, 0], [3, 0, 0]], "expected 3 numbers"),
])
def test_bad_points(points, message):
    with pytest.raises(SceneError, match=r"objects\[0\]\.points: " + message):
        raytrace.load_scene(curve_scene(points=points))


def test_curve_budget(monkeypatch):
    monkeypatch.setenv("WARPLIGHT_MEMORY_GIB", "4")
    with pytest.raises(SceneError, match=r"objects\[0\]\.resolution: 1 segments × 60000 × 1000 sections × 2 = "):
        raytrace.load_scene(curve_scene(points=CHAIN[:4], resolution=60000, sections=1000))
