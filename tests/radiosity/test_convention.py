"""One radiometric convention (docs/scene-format.md "Units of light"): a diffuse surface sends
k_d/π × its irradiance, for every light type and in every pass, so

* the two-pass render (``--effect radiosity=on``) is the plain render less its ambient term plus
  indirect light ≥ 0, pixel block by pixel block, on every shipped scene;
* ``radiosity bake --preview`` shows what ``raytrace render --effect radiosity=on --gather 0`` does,
  at the same exposure;
* point, spot and directional lights feed radiosity: B = E + ρ·H + ρ·F·B."""
from dataclasses import replace

import numpy as np
import pytest
from PIL import Image

import radiosity
import raytrace
from radiosity import two_pass
from radiosity.pipeline import diffuse_objects
from raytrace.scene.loading import load_scene
from raytrace.scene.model import shipped_scene

SCENES = ["cornell_box.toml", "cornell_box_classic.toml", "edge_rich.toml", "mirror_corridor.toml",
          "shading_modes.toml", "spheres.toml", "teapot.toml"]
SIZE, SPP, BLOCK = 32, 16, 4


def blocks(img, b=BLOCK):
    h, w = img.shape[:2]
    return img[:h - h % b, :w - w % b].reshape(h // b, b, w // b, b, -1).mean(axis=(1, 3))


def test_every_shipped_scene_is_listed():
    from raytrace import scenes
    assert sorted(n + ".toml" for n in scenes.names()) == sorted(SCENES)


@pytest.mark.parametrize("name", SCENES)
def test_radiosity_adds_indirect_light_and_takes_none_away(name):
    """radiosity=on − (plain render without ambient) ≥ 0 over every 4×4-pixel block, within
    0.5 % of the image's brightest block (the final gather's noise; measured: no block below 0 on
    any shipped scene at 32×32, 16 spp), and it adds light."""
    scene = load_scene(shipped_scene(name))
    kw = dict(width=SIZE, height=SIZE, spp=SPP)
    plain = raytrace.render(replace(scene, ambient=np.zeros(3)), **kw).image
    on = two_pass.render(scene, **kw)
    indirect = blocks(on.image) - blocks(plain)
    tol = 0.005 * blocks(on.image).max()
    assert indirect.min() >= -tol, (name, indirect.min(), tol, np.unravel_index(indirect.argmin(), indirect.shape))
    assert indirect.mean() > 0, name


@pytest.mark.parametrize("name", ["cornell_box.toml", "cornell_box_classic.toml"])
def test_bake_preview_matches_the_two_pass_render_without_gather(name, tmp_path):
    """The bake's preview (B/π at the patch corners, Gouraud; mirrors and glass traced) against
    the two-pass render with --gather 0 (direct light per pixel), both as the PNGs the commands
    write at the scene's exposure: image means within 3 % (measured 1.1 % and 0.4 %), 8×8-pixel
    block means within 0.02 of the display range on average (measured 0.009 and 0.006; single
    blocks at shadow edges, patch-sized in the bake, up to 0.08)."""
    scene = load_scene(shipped_scene(name))
    st = radiosity.bake(scene, tmp_path / "b.glb", preview=str(tmp_path / "p.png"), preview_size=64)
    assert st["exposure"] == scene.render["exposure"]
    two_pass.render(scene, width=64, height=64, spp=4, gather=0, out=str(tmp_path / "r.png"))
    p = np.asarray(Image.open(tmp_path / "p.png").convert("RGB"), np.float64) / 255
    r = np.asarray(Image.open(tmp_path / "r.png").convert("RGB"), np.float64) / 255
    assert abs(p.mean() / r.mean() - 1) < 0.03, (p.mean(), r.mean())
    d = np.abs(blocks(p, 8) - blocks(r, 8))
    assert d.mean() < 0.02, d.mean()


def test_default_scene_bakes_quickly_and_bleeds_colour():
    """The default scene's mirror and glass spheres (35k triangles) take no part in the exchange,
    so it bakes at about a thousand patches; its point light feeds the bake, and the back wall's
    indirect light is redder beside the red wall than beside the green one."""
    scene = load_scene(shipped_scene("cornell_box.toml"))
    sol = radiosity.solve(scene, objects=diffuse_objects(scene))
    assert sol.stats["patches"] < 2000 and sol.stats["converged"]
    back = [o.name for o in scene.objects].index("back_wall")
    m = sol.patches.object == back
    x = sol.patches.centroid[m, 0]
    ind = (sol.B - sol.E - sol.direct_punctual)[m]
    near_red, near_green = ind[x > 450].mean(0), ind[x < 100].mean(0)
    assert near_red[0] / near_red[1] > 1.2 * near_green[0] / near_green[1]
    assert near_green[1] / near_green[0] > 1.2 * near_red[1] / near_red[0]


RHO = 0.5


def plate(light, blocker=False):
    d = {"camera": {"type": "orthographic", "position": [0, 0, 3], "look_at": [0, 0, 0], "up": [0, 1, 0],
                    "view_height": 2.0},
         "materials": {"white": {"kd": RHO}, "black": {"kd": 0.0}},
         "lights": [light],
         "objects": [{"name": "plate", "type": "quad", "material": "white", "size": [2, 2]}]}
    if blocker:   # a black square at height 1 over x < 0 (facing down, so it reflects nothing back)
        d["objects"].append({"name": "blocker", "type": "quad", "material": "black", "size": [2, 2],
                             "transforms": [{"rotate": [1, 0, 0], "degrees": 180}, {"translate": [-1, 0, 1]}]})
    return load_scene(d)


def test_directional_light_gives_each_patch_rho_times_its_irradiance():
    # irradiance I·cos 60° on every patch, nothing to interreflect: B = ρ·I/2 exactly
    d = [np.sin(np.radians(60)), 0, -np.cos(np.radians(60))]
    scene = plate({"type": "directional", "direction": d, "intensity": [2.0, 1.0, 4.0]})
    sol = radiosity.solve(scene, max_patch_area=0.1)
    np.testing.assert_allclose(sol.H, np.broadcast_to([1.0, 0.5, 2.0], sol.H.shape), rtol=1e-6)
    np.testing.assert_allclose(sol.B, RHO * sol.H, rtol=1e-6)
    # the bake alone shows ρ/π·H, as the plain render's diffuse term does
    alone = raytrace.render(two_pass.baked_scene(scene, sol, direct=False), width=4, height=4, spp=1).image
    plain = raytrace.render(replace(scene, ambient=np.zeros(3)), width=4, height=4, spp=1).image
    np.testing.assert_allclose(alone, plain, rtol=1e-5)
    np.testing.assert_allclose(plain[0, 0], RHO / np.pi * np.array([1.0, 0.5, 2.0]), rtol=1e-5)


def test_point_and_spot_light_irradiance_with_shadow_rays():
    # a point light of I W/sr at height h: the patches near the foot get ≈ I/h² (cos θ ≈ 1)
    I, h = 8.0, 2.0
    sol = radiosity.solve(plate({"type": "point", "position": [0.5, 0, h], "intensity": I}), max_patch_area=0.002)
    c = sol.patches.centroid
    r2 = (c[:, 0] - 0.5) ** 2 + c[:, 1] ** 2
    want = I * h / (r2 + h * h) ** 1.5                     # I·cos θ/d² at the centroid
    np.testing.assert_allclose(sol.H[:, 0], want, rtol=0.02)
    # a blocker over x < 0 shadows the patches under it from a light straight above x = 0.5
    sol = radiosity.solve(plate({"type": "point", "position": [0.5, 0, h], "intensity": I}, blocker=True),
                          max_patch_area=0.01, objects=[0])
    c = sol.patches.centroid
    # shadow boundary: the line from (0.5, 0, 2) over the blocker's edge (0, 0, 1) meets z = 0 at x = −0.5
    assert np.all(sol.H[c[:, 0] < -0.6, 0] == 0) and np.all(sol.H[c[:, 0] > -0.4, 0] > 0)
    # a spot's cone: lit inside, dark outside, the renderer's smoothstep between
    spot = {"type": "spot", "position": [0, 0, h], "direction": [0, 0, -1], "intensity": I,
            "inner_angle": 10, "outer_angle": 20}
    sol = radiosity.solve(plate(spot), max_patch_area=0.002)
    ang = np.degrees(np.arctan2(np.hypot(*sol.patches.centroid[:, :2].T), h))
    assert np.all(sol.H[ang > 21, 0] == 0) and np.all(sol.H[ang < 9, 0] > 0.95 * I / h ** 2)


def test_a_scene_without_any_light_is_refused():
    d = {"camera": {"position": [0, 0, 3], "look_at": [0, 0, 0]}, "materials": {"white": {"kd": 0.5}},
         "objects": [{"type": "quad", "material": "white", "size": [2, 2]}]}
    with pytest.raises(ValueError, match="emits light and it has no point, spot or directional light"):
        radiosity.solve(load_scene(d))
