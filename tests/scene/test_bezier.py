"""Bicubic Bézier patches: corners, exact normals, the teapot."""
import numpy as np
import pytest

import raytrace
from raytrace.scene import bezier
from raytrace.scene.model import shipped_scene


@pytest.fixture(scope="module")
def teapot():
    return bezier.read_bpt(shipped_scene("teapot.bpt"))


def test_teapot_data(teapot):
    assert teapot.shape == (32, 4, 4, 3)


def test_patch_corners_equal_their_corner_control_points(teapot):
    for ctrl in teapot:
        for (u, v), (i, j) in {(0, 0): (0, 0), (1, 0): (3, 0), (0, 1): (0, 3), (1, 1): (3, 3)}.items():
            q, _, _ = bezier.evaluate(ctrl, np.array(float(u)), np.array(float(v)))
            np.testing.assert_allclose(q, ctrl[i, j], atol=1e-12)


def test_normals_are_the_exact_derivatives(teapot):
    rng = np.random.default_rng(0)
    h = 1e-6
    for ctrl in teapot[:12]:
        u, v = rng.uniform(0.05, 0.95, (2, 20))
        n = bezier.normals_at(ctrl, u, v)
        qu = (bezier.evaluate(ctrl, u + h, v)[0] - bezier.evaluate(ctrl, u - h, v)[0]) / (2 * h)
        qv = (bezier.evaluate(ctrl, u, v + h)[0] - bezier.evaluate(ctrl, u, v - h)[0]) / (2 * h)
        fd = np.cross(qu, qv)
        fd /= np.linalg.norm(fd, axis=1, keepdims=True)
        np.testing.assert_allclose(n, fd, atol=1e-6)


def test_tessellation_normals_and_winding(teapot):
    v, f, n = bezier.tessellate(teapot[:4], 6)   # the rim of the body
    assert len(v) == 4 * 49 and len(f) == 4 * 72
    tri = v[f]
    fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    ok = np.linalg.norm(fn, axis=1) > 1e-12
    # faces are wound like the patch normals
    assert np.all((fn[ok] * n[f[ok, 0]]).sum(1) > 0)


def test_teapot_scene_loads_and_renders():
    res = raytrace.render(shipped_scene("teapot.toml"), width=48, height=36, spp=1)
    assert res.image.max() > 0.2 and res.stats["effects"]["smooth"]["on"]
