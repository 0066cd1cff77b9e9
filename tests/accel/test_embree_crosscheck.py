"""Our BVH against Embree on the same rays and triangles: camera, random and grazing rays."""
import numpy as np
import pytest
import trimesh

import raytrace
from raytrace.accel.accel import Accel
from raytrace.scene.model import shipped_scene
from raytrace.tools.verify import camera_and_random_rays, verify
from conftest import mesh_scene


def soup(n=400, seed=1):
    rng = np.random.default_rng(seed)
    v = rng.random((n * 3, 3)) * 2 - 1
    return v, np.arange(n * 3).reshape(n, 3)


def slivers(n=4000):
    """Two fans of thin slivers (aspect ~650) that meet at their hubs, in the planes z = 0 and
    x = 0. (Free-floating 1e6-aspect slivers are a hard case of their own: in float32 the plane of
    a 2e-6-wide triangle is only known to a few per cent, so distances there cannot agree.)"""
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    rim = np.stack([np.cos(a), np.sin(a), np.zeros(n)], 1)
    hub = np.zeros((1, 3))
    v1 = np.concatenate([hub, rim])
    f1 = np.stack([np.zeros(n, int), 1 + np.arange(n), 1 + (np.arange(n) + 1) % n], 1)
    v2 = v1[:, [2, 0, 1]]  # the same fan in the x = 0 plane
    return np.concatenate([v1, v2]), np.concatenate([f1, f1 + len(v1)])


def cases():
    box = trimesh.creation.box()
    ico = trimesh.creation.icosphere(3)
    yield "cube", mesh_scene(box.vertices, box.faces)
    yield "icosphere", mesh_scene(ico.vertices, ico.faces)
    yield "soup", mesh_scene(*soup())
    yield "slivers", mesh_scene(*slivers())
    yield "cornell", shipped_scene("cornell_box_classic.toml")
    yield "cornell_spheres", shipped_scene("cornell_box.toml")


def aimed_rays(scene, n, seed=4):
    """Rays from random points of the bounds toward random points on random triangles."""
    rng = np.random.default_rng(seed)
    tri = scene.triangles[rng.integers(0, scene.triangle_count, n)]
    r1, r2 = rng.random((2, n, 1))
    s = np.sqrt(r1)
    target = (1 - s) * tri[:, 0] + s * (1 - r2) * tri[:, 1] + s * r2 * tri[:, 2]
    lo, hi = scene.bounds
    o = lo + rng.random((n, 3)) * (hi - lo) * 1.5 - 0.25 * (hi - lo)
    return o, target - o


def grazing_rays(scene, n, seed=3):
    """Rays skimming triangles: origin near a triangle's plane, direction almost in it."""
    rng = np.random.default_rng(seed)
    tri = scene.triangles
    pick = rng.integers(0, len(tri), n)
    t = tri[pick]
    nrm = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    ok = np.linalg.norm(nrm, axis=1) > 0
    t, nrm = t[ok], nrm[ok] / np.linalg.norm(nrm[ok], axis=1, keepdims=True)
    centroid = t.mean(axis=1)
    along = t[:, 0] - centroid
    along /= np.linalg.norm(along, axis=1, keepdims=True)
    scale = np.linalg.norm(scene.bounds[1] - scene.bounds[0])
    o = centroid - along * 0.5 * scale + nrm * scale * 1e-3 * rng.normal(size=(len(t), 1))
    d = along + nrm * 1e-4 * rng.normal(size=(len(t), 1))
    return o, d


@pytest.mark.parametrize("name,scene", list(cases()), ids=[c[0] for c in cases()])
def test_agrees_with_embree(name, scene, report):
    sc = raytrace.load_scene(scene)
    accel = Accel(sc, "cpu")
    o, d = camera_and_random_rays(sc, accel, 20000, seed=7)
    a = verify(sc, o, d, accel)
    report(f"{name:16s} camera+random: {a.summary()}")
    assert a.ok, a.summary()
    oa, da = aimed_rays(sc, 5000)
    b = verify(sc, oa, da, accel)
    report(f"{name:16s} aimed:         {b.summary()}")
    assert b.ok, b.summary()
    assert b.hits_ours > 4000
    og, dg = grazing_rays(sc, 5000)
    g = verify(sc, og, dg, accel)
    report(f"{name:16s} grazing:       {g.summary()}")
    assert g.ok, g.summary()


def test_barycentrics_match_embree():
    ico = trimesh.creation.icosphere(2)
    sc = raytrace.load_scene(mesh_scene(ico.vertices, ico.faces))
    rng = np.random.default_rng(0)
    d = rng.normal(size=(2000, 3))
    res = raytrace.trace(sc, np.zeros_like(d), d)
    tri = sc.triangles[res["triangle"]]
    u, v = res["barycentric"].T
    p = (1 - u - v)[:, None] * tri[:, 0] + u[:, None] * tri[:, 1] + v[:, None] * tri[:, 2]
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    np.testing.assert_allclose(p, res["t"][:, None] * d, atol=1e-5)


def test_rays_aimed_at_every_vertex_from_inside_hit():
    ico = trimesh.creation.icosphere(4)
    sc = raytrace.load_scene(mesh_scene(ico.vertices, ico.faces))
    res = raytrace.trace(sc, np.zeros_like(ico.vertices), ico.vertices)
    assert (res["triangle"] < 0).sum() == 0
    np.testing.assert_allclose(res["t"], 1.0, rtol=1e-5)
