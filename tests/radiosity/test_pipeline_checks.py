"""radiosity.pipeline: refuse before computing (nothing emits, a matrix too big), the escape
fraction against a closed form, and a warning when the energy balance is off."""
import pathlib
import re

import numpy as np
import pytest
import trimesh

import radiosity
from radiosity import analytic, balance, pipeline
from radiosity.form_factors import scene_patches
from radiosity.tools.cli import main
from raytrace.accel.accel import Accel
from raytrace.scene.loading import load_scene

from radiosity_scenes import gap_room

#: this checkout's scenes (``shipped_scene`` may find an installed copy of another version)
SCENES = pathlib.Path(__file__).resolve().parents[2] / "scenes"


def shipped_scene(name):
    return str(SCENES / name)

CAM = {"position": [0, 0, 5], "look_at": [0, 0, 0]}
FACING = [{"rotate": [1, 0, 0], "degrees": 180}, {"translate": [0, 0, 1]}]   # faces −z, 1 above


def quad(name, transforms=(), material="m"):
    return {"name": name, "type": "quad", "material": material, "size": [1, 1], "transforms": list(transforms)}


def facing_squares(emit=0.0):
    return {"camera": CAM, "materials": {"m": {"kd": 0.5, "emission": emit}}, "objects": [quad("a"), quad("b", FACING)]}


def inward_box(**mat):
    box = trimesh.creation.box()
    return {"camera": CAM, "materials": {"w": mat},
            "objects": [{"name": "box", "type": "mesh", "material": "w", "vertices": box.vertices.tolist(),
                         "faces": box.faces[:, ::-1].tolist()}]}


@pytest.fixture
def no_work(monkeypatch):
    """Fail the test if any form factor is computed or any acceleration structure is built."""
    def refuse(*a, **k):
        raise AssertionError("work done before the check")
    for name in ("compute_form_factors", "Accel"):
        monkeypatch.setattr(pipeline, name, refuse)
    monkeypatch.setattr(pipeline.clustered, "compute", refuse)


# -- nothing emits ---------------------------------------------------------------------------------

DARK_TOML = """
[camera]
position = [0, 0, 3]
look_at = [0, 0, 0]
[materials.m]
kd = 0.5
[[objects]]
type = "quad"
material = "m"
"""


def test_nothing_emits_is_refused_before_any_work(no_work, tmp_path):
    # no emission and no light: refused (point, spot and directional lights feed radiosity, so a
    # scene lit by them only is baked: tests/radiosity/test_convention.py)
    (tmp_path / "dark.toml").write_text(DARK_TOML)
    with pytest.raises(ValueError, match=r"dark\.toml: nothing in the scene emits light and it has no point, "
                                         r"spot or directional light"):
        radiosity.solve(str(tmp_path / "dark.toml"))


def test_emitter_outside_the_chosen_objects_is_refused(no_work):
    scene = {"camera": CAM, "materials": {"m": {"kd": 0.5}, "lamp": {"kd": 0.5, "emission": 1.0}},
             "objects": [quad("a"), quad("b", FACING, material="lamp")]}
    with pytest.raises(ValueError, match="nothing of the objects chosen emits light"):
        radiosity.solve(scene, objects=[0])


def test_bake_cli_nothing_emits_is_one_line(no_work, tmp_path, capsys):
    (tmp_path / "dark.toml").write_text(DARK_TOML)
    rc = main(["bake", str(tmp_path / "dark.toml"), "-o", str(tmp_path / "s.glb")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and err[0].startswith("radiosity: error: ") and "emits" in err[0]
    assert not (tmp_path / "s.glb").exists()


# -- a dense matrix that does not fit --------------------------------------------------------------

def memory_for(monkeypatch, patches):
    """Pretend the machine holds a dense matrix of ``patches`` patches and no more."""
    mem = pipeline.DENSE_BYTES_PER_ENTRY * (patches + 0.5) ** 2 / pipeline.DENSE_MEMORY_SHARE
    monkeypatch.setattr(pipeline, "physical_memory", lambda: int(mem))


@pytest.mark.parametrize("matrix", ["auto", "dense"])
def test_too_big_is_refused_before_work_and_names_a_patch_area_that_fits(monkeypatch, no_work, matrix):
    memory_for(monkeypatch, 100)
    scene = facing_squares(emit=1.0)
    assert scene_patches(load_scene(scene), 0.005, None).count > 100
    with pytest.raises(ValueError, match=r"100 patches fit\): use --max-patch-area ([0-9.e+-]+) or larger") as e:
        radiosity.solve(scene, max_patch_area=0.005, matrix=matrix)
    area = float(str(e.value).split("--max-patch-area ")[1].split()[0])
    assert scene_patches(load_scene(scene), area, None).count <= 100
    assert "or --matrix clustered" in str(e.value)


def soup_scene(n=320):
    """``n`` small triangles that share no edge (none can merge), under a big lamp."""
    rng = np.random.default_rng(1)
    base = rng.random((n, 1, 3)) * 4.0
    tris = base + np.array([[0, 0, 0], [0.05, 0, 0], [0, 0.05, 0]])
    return {"camera": CAM, "materials": {"m": {"kd": 0.5, "emission": 1.0}},
            "objects": [{"name": "soup", "type": "mesh", "material": "m", "vertices": tris.reshape(-1, 3).tolist(),
                         "faces": np.arange(3 * n).reshape(-1, 3).tolist()}]}


@pytest.mark.parametrize("matrix,tail", [
    ("dense", "or --matrix clustered"),
    # over DENSE_MAX_PATCHES "auto" tries clusters, and these triangles are too small for them
    ("auto", "(the triangles are too small to cluster, so --matrix clustered would not help)")])
def test_too_many_triangles_asks_for_a_coarser_mesh(monkeypatch, no_work, matrix, tail):
    memory_for(monkeypatch, 100)
    monkeypatch.setattr(pipeline, "DENSE_MAX_PATCHES", 200)
    with pytest.raises(ValueError) as e:
        radiosity.solve(soup_scene(), matrix=matrix)
    assert ("its 320 triangles are a patch each at least, so no --max-patch-area helps: "
            f"use a coarser mesh {tail}".replace("mesh or", "mesh, or") in str(e.value))


def test_a_fine_mesh_merged_into_too_many_patches_asks_for_a_larger_area(monkeypatch, no_work):
    """20,480 triangles merge into 639 patches (radiosity.grouping): a larger patch area merges
    them into fewer, so that is what the message asks for, and clustering would not help."""
    memory_for(monkeypatch, 100)
    ball = trimesh.creation.icosphere(subdivisions=5)
    scene = {"camera": CAM, "materials": {"m": {"kd": 0.5, "emission": 1.0}},
             "objects": [{"name": "ball", "type": "mesh", "material": "m", "vertices": ball.vertices.tolist(),
                          "faces": ball.faces.tolist()}]}
    with pytest.raises(ValueError) as e:
        radiosity.solve(scene)
    m = re.search(r"use --max-patch-area (\S+) or larger \((\d+) patches", str(e.value))
    assert m and int(m.group(2)) <= 100 and "would not help" in str(e.value)
    assert scene_patches(load_scene(scene), float(m.group(1)), None, merge=True).count == int(m.group(2))


# -- escape fraction -------------------------------------------------------------------------------

def escape(scene, area, rays, seed=1):
    scene = load_scene(scene)
    return balance.escape_fraction(scene, Accel(scene, "cpu"), scene_patches(scene, area, None), rays=rays, seed=seed)


def test_escape_fraction_of_facing_squares_is_one_minus_the_form_factor():
    """Cosine-distributed rays from points uniform over two facing unit squares 1 apart: the share
    that escapes is 1 − F = 0.800 (uniform directions gave 0.891)."""
    rays = 100000
    exact = 1.0 - analytic.parallel_rectangles(1, 1, 1)
    sigma = np.sqrt(exact * (1 - exact) / rays)
    for area in (0.5, 0.05):   # points uniform over the patches: the patch size does not matter
        assert abs(escape(facing_squares(), area, rays) - exact) < 4 * sigma


def test_escape_fraction_closed_and_open():
    assert escape(inward_box(kd=0.5, emission=1.0), 0.05, 50000) == 0.0
    one = {"camera": CAM, "materials": {"m": {"kd": 0.5}}, "objects": [quad("a")]}
    assert escape(one, 0.05, 5000) == 1.0


# -- the energy balance ------------------------------------------------------------------------------

def test_energy_balance_off_is_one_warning_line(monkeypatch, capsys):
    """Form factors 10 % too large in a closed box: the bake says so once, in the stats and on stderr."""
    real = pipeline.compute_form_factors
    monkeypatch.setattr(pipeline, "compute_form_factors", lambda *a, **k: 1.1 * real(*a, **k))
    sol = radiosity.solve(inward_box(kd=0.5, emission=1.0), max_patch_area=0.1)
    w = sol.stats["warnings"]
    assert sol.stats["energy_relative_error"] > balance.BALANCE_TOLERANCE
    assert len(w) == 1 and "energy balance off beyond 5%" in w[0] and "rows sum to 1.100 … 1.100" in w[0]
    err = [line for line in capsys.readouterr().err.splitlines() if "warning" in line]
    assert err == [f"radiosity: warning: {w[0]}"]


@pytest.mark.parametrize("scene,kw", [(inward_box(kd=0.9, emission=1.0), {"max_patch_area": 0.05}),
                                      (shipped_scene("cornell_box_classic.toml"), {"max_patch_area": 20000})])
def test_sound_bakes_have_no_warning(scene, kw, capsys):
    sol = radiosity.solve(scene, **kw)
    assert sol.stats["warnings"] == [] and sol.stats["energy_relative_error"] < balance.BALANCE_TOLERANCE
    assert "warning" not in capsys.readouterr().err


def test_a_patch_open_only_through_a_slit_is_not_judged_by_its_row(capsys):
    """A lamp housing 5 mm above a one-sided panel in a closed room: the housing's underside is
    open only through the slit, and its open part sees mostly the panel's back, so its row sums far
    below 1 (0.30) while the room's energy balance is within 3e-3. Such a row is not a wrong form
    factor: no warning (one said "rows sum to 0.296 … 1.000")."""
    s = radiosity.solve(gap_room(5e-3), solver="gauss-seidel", tol=1e-8).stats
    assert s["closed"] and s["partly_buried_patches"] > 0 and s["energy_relative_error"] < 5e-3
    assert s["warnings"] == [] and "warning" not in capsys.readouterr().err


def test_open_scene_energy_off_is_one_warning_line(monkeypatch):
    """An open scene is judged by its balance alone: the Cornell box with form factors 30 % too large."""
    real = pipeline.compute_form_factors
    monkeypatch.setattr(pipeline, "compute_form_factors", lambda *a, **k: 1.3 * real(*a, **k))
    sol = radiosity.solve(shipped_scene("cornell_box_classic.toml"), max_patch_area=20000)
    s = sol.stats
    assert not s["closed"] and s["energy_relative_error"] > balance.BALANCE_TOLERANCE
    assert len(s["warnings"]) == 1 and "absorbed + escaped power differs from the emitted by +" in s["warnings"][0]
    assert "rows" not in s["warnings"][0]
