"""Finely tessellated objects merged into patches of bounded size (radiosity.grouping): patch
counts follow the area, not the triangle count; the furnace and row sums still hold; flat scenes
keep exactly their patches; the bake draws the triangles with their patch's value."""
import pathlib

import numpy as np
import pytest
import trimesh

import radiosity
from radiosity import grouping
from radiosity.baking import bake_mesh
from radiosity.form_factors import sample_points, scene_patches
from radiosity.punctual import punctual_irradiance
from raytrace import load_scene
from raytrace.accel.accel import Accel

SCENES = pathlib.Path(__file__).resolve().parents[2] / "scenes"
CAM = {"position": [0, 0, 2], "look_at": [1, 0, 1]}


def mesh(name, m, material, inward=False):
    return {"name": name, "type": "mesh", "material": material, "vertices": m.vertices.tolist(),
            "faces": (m.faces[:, ::-1] if inward else m.faces).tolist()}


def room_with_ball(subdivisions=4, rho=0.9, L=0.3):
    room = trimesh.creation.box(extents=(4, 4, 3))
    room.apply_translation((0, 0, 1.5))
    ball = trimesh.creation.icosphere(subdivisions=subdivisions, radius=0.8)
    ball.apply_translation((0.3, -0.2, 1.2))
    return {"camera": CAM, "materials": {"w": {"kd": rho, "emission": L}},
            "objects": [mesh("room", room, "w", True), mesh("ball", ball, "w")]}, ball


def test_icosphere_becomes_patches_of_bounded_area():
    scene, ball = room_with_ball(subdivisions=5)          # 20,480 triangles
    pt = scene_patches(load_scene(scene), 0.1, merge=True)
    on_ball = pt.object == 1
    assert len(ball.faces) == 20480
    # about the ball's area over the patch area (8.04 / 0.1 = 80), not one patch per triangle
    assert ball.area / 0.1 <= on_ball.sum() <= 1.6 * ball.area / 0.1
    assert pt.area.max() <= 0.1 * (1 + 1e-9)
    el, ep = pt.elements, pt.element_patch
    assert el.count == 20480 + (~on_ball).sum()            # the room's big triangles are a patch each
    np.testing.assert_allclose(np.bincount(ep, weights=el.area), pt.area, rtol=1e-12)
    assert (el.object == pt.object[ep]).all()
    # every triangle within 30° of its patch's first one (its seed): 60° across a patch at most
    first = np.full(pt.count, -1)
    first[ep[::-1]] = np.arange(el.count)[::-1]
    cos = (el.normal * el.normal[first[ep]]).sum(1)
    assert cos.min() >= np.cos(np.radians(grouping.MAX_GROUP_ANGLE_DEG)) - 1e-9


def test_flat_scene_keeps_exactly_its_patches():
    sc = load_scene(str(SCENES / "cornell_box_classic.toml"))
    a, b = scene_patches(sc), scene_patches(sc, merge=True)
    assert b.elements is None
    np.testing.assert_array_equal(a.corners, b.corners)


def test_merged_sample_points_lie_on_their_elements_by_area():
    scene, _ = room_with_ball(subdivisions=3)
    pt = scene_patches(load_scene(scene), 0.1, merge=True)
    pts = sample_points(pt, 1024, seed=3)
    eid = grouping.point_elements(pt, pts)
    el = pt.elements
    assert (pt.element_patch[eid] == np.arange(pt.count)[:, None]).all()
    # on the element's plane and inside it
    d = ((pts - el.corners[eid][..., 0, :]) * el.normal[eid]).sum(-1)
    assert np.abs(d).max() < 1e-9
    # each element gets its share of the points by area: over all merged patches, 1024 points each
    many = np.bincount(pt.element_patch) > 1
    hits = np.bincount(eid[many].ravel(), minlength=el.count)
    expect = 1024 * el.area / pt.area[pt.element_patch] * many[pt.element_patch]
    sel = expect > 0
    assert abs(hits[sel].sum() - expect[sel].sum()) < 1e-6
    # stratified: 2 % of the points misplaced at most (independent uniform points: about 9 %)
    assert np.abs(hits[sel] - expect[sel]).sum() < 0.02 * expect[sel].sum()


def test_furnace_with_a_tessellated_ball_is_exact_by_ray_shooting():
    scene, _ = room_with_ball(subdivisions=4)
    sol = radiosity.solve(scene, form_factors="montecarlo", max_patch_area=0.1, samples=4, solver="gauss-seidel",
                          tol=1e-8)
    s = sol.stats
    assert s["merged_patches"] > 50 and s["patches"] < 1000
    assert s["closed"] and s["row_sum_error"] < 1e-9
    np.testing.assert_allclose(sol.B, np.pi * 0.3 / (1 - 0.9), rtol=1e-3)


@pytest.mark.parametrize("method", ["montecarlo", "analytic"])
def test_inside_a_tessellated_sphere_patches_see_themselves(method):
    """Inside a closed sphere every patch is concave: its own triangles take part of what it sends
    (F_ii > 0); dropping that would leave the rows short and B low."""
    ball = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
    scene = {"camera": {"position": [0, 0, 0], "look_at": [1, 0, 0]},
             "materials": {"w": {"kd": 0.5, "emission": 1.0}}, "objects": [mesh("ball", ball, "w", True)]}
    sol = radiosity.solve(scene, form_factors=method, max_patch_area=0.3, samples=4, solver="direct")
    merged = np.bincount(sol.patches.element_patch) > 1
    assert merged.mean() > 0.8 and sol.patches.count < 80
    assert np.diagonal(sol.F)[merged].min() > 0
    assert sol.stats["closed"] and sol.stats["row_sum_error"] < 1e-9
    np.testing.assert_allclose(sol.B, np.pi / (1 - 0.5), rtol=1e-3)


def test_bake_draws_the_triangles_with_their_patch_values():
    scene, ball = room_with_ball(subdivisions=3)
    sol = radiosity.solve(scene, form_factors="montecarlo", max_patch_area=0.1, samples=4, tol=1e-8)
    verts, faces, values = bake_mesh(load_scene(scene), sol)
    assert len(faces) == sol.patches.elements.count > sol.patches.count
    np.testing.assert_allclose(values, 0.3 / (1 - 0.9), rtol=1e-3)   # the furnace: B/π everywhere


def test_shipped_spheres_scene_bakes_with_merged_patches():
    """``scenes/spheres.toml``: the clay ball's 1,280 triangles were 1,280 patches."""
    st = radiosity.solve(str(SCENES / "spheres.toml"), objects=[0, 2]).stats
    assert st["merged_patches"] > 0
    assert st["objects"]["clay_ball"]["area"] == pytest.approx(12.0, rel=0.05)
    sc = load_scene(str(SCENES / "spheres.toml"))
    assert scene_patches(sc, merge=True).count < scene_patches(sc).count - 1000


def test_two_pass_render_draws_merged_patches_on_their_triangles():
    """The furnace seen by the two-pass render: every pixel, ball or room, shows B/π = L/(1 − ρ)."""
    scene, _ = room_with_ball(subdivisions=3)
    scene["render"] = {"max_depth": 1}
    res = radiosity.render(scene, width=16, height=12, spp=1, gather=0, max_patch_area=0.1,
                           form_factors="montecarlo")
    np.testing.assert_allclose(res.image, 0.3 / (1 - 0.9), rtol=2e-3)


def test_punctual_light_of_a_merged_patch_is_its_triangles_mean():
    """H of a merged patch is the area-weighted mean of its triangles' H (each from its own points)."""
    scene, _ = room_with_ball(subdivisions=3, L=0.0)
    scene["lights"] = [{"type": "point", "position": [0.3, -0.2, 2.5], "intensity": 5.0}]
    sol = radiosity.solve(scene, max_patch_area=0.1, form_factors="montecarlo", tol=1e-6)
    pt = sol.patches
    sc = load_scene(scene)
    el = pt.elements
    h = punctual_irradiance(sc, Accel(sc, "cpu"), sample_points(el, 4, 0), el.normal)
    mean = np.stack([np.bincount(pt.element_patch, weights=el.area * h[:, c]) for c in range(3)], 1) / pt.area[:, None]
    live = sol.openness == 1
    np.testing.assert_allclose(sol.H[live], mean[live], rtol=1e-12)
    assert sol.H[pt.object == 1].max() > 0


def test_bake_keeps_each_triangles_own_punctual_light():
    """The bake of a merged patch gives each triangle its own first bounce ρ·H_e/π (the point light's
    shading across the patch) on top of the patch's indirect light: over an open patch the
    triangles' area-weighted mean is the patch's radiance, and it varies across the patch."""
    scene, _ = room_with_ball(subdivisions=4, L=0.0)
    scene["lights"] = [{"type": "point", "position": [0.3, -0.2, 2.5], "intensity": 5.0}]
    sol = radiosity.solve(scene, max_patch_area=0.1, form_factors="montecarlo", tol=1e-6)
    pt, ep = sol.patches, sol.patches.element_patch
    el_rad = sol.element_radiance
    assert el_rad.shape == (pt.elements.count, 3)
    mean = np.stack([np.bincount(ep, weights=pt.elements.area * el_rad[:, c]) for c in range(3)], 1) / pt.area[:, None]
    live = sol.openness == 1
    np.testing.assert_allclose(mean[live], sol.radiance[live], rtol=1e-9, atol=1e-12)
    lit = (pt.object == 1) & (np.bincount(ep) > 1) & (sol.H[:, 0] > 0)
    spread = np.array([np.ptp(el_rad[ep == p, 0]) for p in np.flatnonzero(lit)])
    assert spread.min() > 0 and np.median(spread / sol.radiance[lit, 0]) > 0.05
