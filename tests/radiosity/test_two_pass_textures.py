"""Regression: the two-pass render (``--effect radiosity=on``) of a textured, bump-mapped scene.

``radiosity.two_pass.baked_scene`` rebuilt the Scene field by field and dropped its texture list,
so the materials' texture indices pointed past the one-texel placeholder table the render uploads;
the CPU kernel then read garbage widths (a modulo by zero) and the process died with signal 8 or 11
in some runs. The subprocess test runs the exact command of the report a few times."""
import os
import subprocess
import sys

import numpy as np
import pytest

import raytrace
from radiosity.pipeline import solve
from radiosity.two_pass import baked_scene, emitters_without_area_light

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

SCENE = """
[camera]
position = [0, 1, 4]
look_at = [0, 0.5, 0]
fov = 50

[materials.floor]
kd = [0.8, 0.8, 0.8]
kd_texture = "tex.png"

[materials.ball]
kd = [0.7, 0.3, 0.3]
bump_texture = "bump.png"
bump_scale = 0.05

[materials.lamp]
kd = 0.0
emission = [5, 5, 5]

[[objects]]
name = "floor"
type = "quad"
material = "floor"
size = [4, 4]
transforms = [{ rotate = [1, 0, 0], degrees = -90 }]

[[objects]]
name = "ball"
type = "uv_sphere"
material = "ball"
radius = 0.5
transforms = [{ translate = [0, 0.6, 0] }]

[[objects]]
name = "lamp"
type = "quad"
material = "lamp"
size = [1, 1]
transforms = [{ rotate = [1, 0, 0], degrees = 90 }, { translate = [0, 2, 0] }]

[[lights]]
type = "area"
object = "lamp"
"""


@pytest.fixture
def textured_scene(tmp_path):
    from PIL import Image
    rng = np.random.default_rng(0)
    Image.fromarray((rng.random((8, 8, 3)) * 255).astype(np.uint8)).save(tmp_path / "tex.png")
    Image.fromarray((rng.random((8, 8)) * 255).astype(np.uint8)).save(tmp_path / "bump.png")
    (tmp_path / "scene.toml").write_text(SCENE)
    return tmp_path / "scene.toml"


def test_baked_scene_keeps_the_textures_its_materials_index(textured_scene):
    scene = raytrace.load_scene(str(textured_scene))
    assert len(scene.textures) == 2 and not emitters_without_area_light(scene)
    sol = solve(scene, max_patch_area=1.0, objects=[0, 1, 2], samples=1)
    baked = baked_scene(scene, sol, split=True, gather=True)
    assert baked.textures is scene.textures
    assert (baked.unit, baked.warnings, baked.cameras) == (scene.unit, scene.warnings, scene.cameras)
    assert "radiosity" not in baked.effects and baked.objects[0].bake == "reflected"
    used = [getattr(m, k) for m in baked.materials for k in ("kd_tex", "ks_tex", "bump_tex", "normal_tex")]
    assert max(used) < len(baked.textures)


def test_materials_table_refuses_a_texture_index_past_the_table(textured_scene):
    from dataclasses import replace
    from raytrace.render.device_scene import materials_table
    scene = raytrace.load_scene(str(textured_scene))
    with pytest.raises(ValueError, match="kd_tex = 0 is not an index into the scene's 0 textures"):
        materials_table(replace(scene, textures=[]), "cpu")


def test_two_pass_render_of_textured_bumped_scene_never_crashes(textured_scene):
    env = dict(os.environ, PYTHONPATH=ROOT)
    cmd = [sys.executable, "-m", "raytrace.tools.cli", "render", str(textured_scene), "-o",
           str(textured_scene.parent / "o.npy"), "--width", "16", "--height", "12", "--spp", "1",
           "--effect", "radiosity=on", "--gather", "0"]
    for _ in range(2):   # the crash came in 3-10 of 12 runs; the index check now makes it deterministic
        r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, (r.returncode, r.stderr[-2000:])
    assert np.all(np.isfinite(np.load(textured_scene.parent / "o.npy")))
