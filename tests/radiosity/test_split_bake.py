"""The split bake: radiosity carries emission + indirect light, area lights add the direct light
per pixel (k_d/π · ∫ L cos cos / d² dA), as a Lambertian reflector does."""
import numpy as np
import pytest

import radiosity
import raytrace
from radiosity import analytic
from radiosity.two_pass import baked_scene
from raytrace.scene.loading import load_scene

RHO, L = 0.6, 5.0


def lamp_over_plate(area_light=True):
    """A 2×2 plate (z = 0, facing +z) under a 0.5×0.5 lamp at height 1 facing down; the lamp's
    ρ = 0, so nothing reflects back: all light on the plate is direct."""
    d = {"camera": {"type": "orthographic", "position": [0.3, 0.2, 0.5], "look_at": [0.3, 0.2, 0],
                    "up": [0, 1, 0], "view_height": 1e-3},
         "materials": {"white": {"kd": RHO}, "lamp": {"kd": 0.0, "emission": L}},
         "objects": [{"name": "plate", "type": "quad", "material": "white", "size": [2, 2]},
                     {"name": "lamp", "type": "quad", "material": "lamp", "size": [0.5, 0.5],
                      "transforms": [{"rotate": [1, 0, 0], "degrees": 180}, {"translate": [0, 0, 1]}]}]}
    if area_light:
        d["lights"] = [{"type": "area", "object": "lamp", "samples": 64}]
    return load_scene(d)


def test_split_pixel_is_the_direct_light_a_hand_calculation_gives():
    scene = lamp_over_plate()
    sol = radiosity.solve(scene, max_patch_area=0.05)
    lamp = np.array([[-0.25, -0.25, 1], [0.25, -0.25, 1], [0.25, 0.25, 1], [-0.25, 0.25, 1]])
    # radiance of a Lambertian reflector at p: ρ·L·F(dA_p → lamp)
    want = RHO * L * analytic.point_to_polygon([0.3, 0.2, 0], [0, 0, 1], lamp)
    img = raytrace.render(baked_scene(scene, sol, split=True), width=4, height=4, spp=16).image
    np.testing.assert_allclose(img.mean(), want, rtol=0.01)
    # the full bake (direct light at patch resolution, Gouraud) lands near it, not on it
    full = raytrace.render(baked_scene(scene, sol, direct=False), width=4, height=4, spp=1).image
    assert abs(full.mean() / want - 1) < 0.1


def test_split_bake_holds_emission_and_indirect_only():
    scene = lamp_over_plate()
    sol = radiosity.solve(scene, max_patch_area=0.05)
    split = baked_scene(scene, sol, split=True)
    plate, lamp = split.objects
    assert plate.bake == "indirect"
    np.testing.assert_allclose(lamp.bake_values, L, rtol=1e-12)            # the lamp: its emission
    np.testing.assert_allclose(plate.bake_values, 0.0, atol=1e-12)         # the plate: no indirect light


def test_split_needs_every_emitter_to_be_an_area_light():
    scene = lamp_over_plate(area_light=False)
    sol = radiosity.solve(scene, max_patch_area=0.2)
    with pytest.raises(ValueError, match="area light"):
        baked_scene(scene, sol, split=True)


def test_classic_box_against_the_shipped_path_traced_reference():
    """Against Mitsuba's path tracer (8192 spp, shipped with the bench): the split render of the
    default bake is within 4 % relative RMSE (measured 3.1 %) and closer than the bake alone
    (measured 7.8 %), and its mean brightness within 3 % (measured 0.992)."""
    from radiosity.tools.reference import emitter_free_pixels, path_reference
    from raytrace.scene.model import shipped_scene
    scene = load_scene(shipped_scene("cornell_box_classic.toml"))
    ref, info = path_reference()
    assert info["spp"] == 8192 and ref.shape == (96, 96, 3)
    mask = emitter_free_pixels(scene, 96)
    sol = radiosity.solve(scene)
    err = lambda img: np.sqrt(np.mean((img[mask] - ref[mask]) ** 2) / np.mean(ref[mask] ** 2))  # noqa: E731
    split = raytrace.render(baked_scene(scene, sol, split=True), width=96, height=96, spp=16).image
    alone = raytrace.render(baked_scene(scene, sol, direct=False), width=96, height=96, spp=16).image
    assert err(split) < 0.04 and err(split) < 0.6 * err(alone), (err(split), err(alone))
    assert abs(split[mask].mean() / ref[mask].mean() - 1) < 0.03


def test_grid_bake_on_the_scenes_triangles_draws_what_the_patch_mesh_does():
    # the in-memory bake is looked up on each face's patch grid (raytrace.render.bake_lookup); drawing the
    # patch mesh itself with per-vertex radiance (a baked mesh file's way) must give the same image
    from radiosity import vertex_bake as bake
    from raytrace.scene.model import Object, shipped_scene
    scene = load_scene(shipped_scene("cornell_box_classic.toml"))
    sol = radiosity.solve(scene, max_patch_area=3000.0)
    grid = baked_scene(scene, sol, direct=False)
    assert all(o.bake_grid is not None and o.bake_grid.max() > 1 for o in grid.objects)
    w = bake.vertex_weights(sol)
    objs = []
    for oi, o in enumerate(scene.objects):
        sel = sol.patches.object == oi
        v, f, val = bake.bake_vertices(sol.patches.corners[sel], sol.radiance[sel], np.zeros(sel.sum(), int),
                                       sol.patches.normal[sel], w[sel])
        objs.append(Object(o.name, "mesh", v, f, np.repeat(sol.patches.normal[sel][:1], len(v), 0), o.material,
                           False, val))
    from dataclasses import replace
    mesh = replace(grid, objects=objs)
    a = raytrace.render(grid, width=48, height=48, spp=1).image
    b = raytrace.render(mesh, width=48, height=48, spp=1).image
    assert a.mean() > 0
    np.testing.assert_allclose(a, b, rtol=1e-4, atol=1e-5 * b.max())
