"""Radiosity end to end: form factors against closed forms, furnace, energy, occlusion, Cornell box."""
import json

import numpy as np
import pytest
import trimesh

import radiosity
from radiosity import analytic, gltf
from radiosity.tools.cli import main
from raytrace.scene.model import shipped_scene
from radiosity_scenes import CAM, object_ff, plates, quad


FACING = [{"rotate": [1, 0, 0], "degrees": 180}, {"translate": [0, 0, 1]}]   # faces −z, 1 above


def test_parallel_plates_converge_to_closed_form():
    scene = plates(quad("a", []), quad("b", FACING))
    exact = analytic.parallel_rectangles(1, 1, 1)
    errors = []
    for area in (0.2, 0.02, 0.002):
        pt, F, _ = radiosity.form_factors(scene, max_patch_area=area, samples=4)
        errors.append(abs(object_ff(pt, F, 0, 1) - exact))
    assert errors[0] > errors[2] and errors[2] < 5e-4, errors


@pytest.mark.parametrize("method,samples,tol", [("analytic", 4, 2e-3), ("montecarlo", 64, 2e-2)])
def test_perpendicular_plates_sharing_an_edge(method, samples, tol):
    # a in z=0 (x, y ∈ [-0.5, 0.5]) facing +z; b in the plane y = -0.5 facing +y, sharing the edge
    b = quad("b", [{"rotate": [1, 0, 0], "degrees": -90}, {"translate": [0, -0.5, 0.5]}])
    pt, F, _ = radiosity.form_factors(plates(quad("a", []), b), max_patch_area=0.005, method=method, samples=samples)
    F_ab = object_ff(pt, F, 0, 1)
    assert np.isfinite(F).all()
    assert F_ab == pytest.approx(analytic.perpendicular_rectangles(1, 1, 1), abs=tol)


def test_coaxial_disks():
    n = 96
    ang = np.linspace(0, 2 * np.pi, n, endpoint=False)
    ring = np.stack([np.cos(ang), np.sin(ang), np.zeros(n)], 1)
    d1 = {"name": "d1", "type": "polygons", "material": "m", "polygons": [ring.tolist()]}
    d2 = {"name": "d2", "type": "polygons", "material": "m", "polygons": [ring[::-1].tolist()],
          "transforms": [{"translate": [0, 0, 1]}]}
    pt, F, _ = radiosity.form_factors(plates(d1, d2), max_patch_area=0.01, samples=4)
    # a 96-gon has 0.07 % less area than the disk; allow for it
    assert object_ff(pt, F, 0, 1) == pytest.approx(analytic.coaxial_disks(1, 1, 1), rel=3e-3)


def test_occluder_hides_half_the_plate():
    # a blocker just in front of the left half of plate b: F(a→b) falls to F(a→right half) = F/2
    blocker = quad("blocker", [{"translate": [-0.26, 0, 0.995]}], size=(0.52, 1.2))
    pt, F, _ = radiosity.form_factors(plates(quad("a", []), quad("b", FACING), blocker), max_patch_area=0.002, samples=8)
    half = analytic.parallel_rectangles(1, 1, 1) / 2
    assert object_ff(pt, F, 0, 1) == pytest.approx(half, rel=0.03)


def inward_box(**mat):
    box = trimesh.creation.box()
    return {"camera": CAM, "materials": {"w": mat},
            "objects": [{"name": "box", "type": "mesh", "material": "w", "vertices": box.vertices.tolist(),
                         "faces": box.faces[:, ::-1].tolist()}]}


@pytest.mark.parametrize("rho", [0.5, 0.9, 0.99])
def test_white_furnace(rho):
    L = 0.3
    sol = radiosity.solve(inward_box(kd=rho, emission=L), max_patch_area=0.05, solver="gauss-seidel", tol=1e-8)
    s = sol.stats
    assert s["converged"] and s["closed"]
    assert s["row_sum_error"] < 1e-4
    expect = np.pi * L / (1 - rho)
    np.testing.assert_allclose(sol.B, expect, rtol=2e-4 / (1 - rho))
    assert s["energy_relative_error"] < 1e-3


def test_reciprocity_improves_with_samples():
    from radiosity.balance import reciprocity_total
    from radiosity.solver import reciprocity_error
    errs = []
    for samples in (1, 16):
        pt, F, _ = radiosity.form_factors(inward_box(kd=0.5, emission=1), max_patch_area=0.05, samples=samples)
        errs.append((reciprocity_error(F, pt.area), reciprocity_total(F, pt.area)))
    assert errs[1][0] < 0.5 * errs[0][0] and errs[1][1] < 0.5 * errs[0][1], errs
    assert errs[1][1] < 0.1


def test_furnace_at_the_iteration_cap_reports_not_converged():
    sol = radiosity.solve(inward_box(kd=0.999, emission=1.0), max_patch_area=0.5, solver="jacobi", tol=1e-6, max_iters=20)
    assert not sol.stats["converged"] and sol.stats["residual"] > 1e-6 and sol.stats["iterations"] == 20


def test_cornell_box_bleeds_colour_and_converges():
    sol = radiosity.solve(shipped_scene("cornell_box_classic.toml"))
    s = sol.stats
    assert s["converged"]
    pt = sol.patches
    names = [o for o in s["objects"]]
    floor = pt.object == names.index("floor")
    x = pt.centroid[:, 0]
    near_red = floor & (x > 450)     # the red wall stands at x ≈ 550
    near_green = floor & (x < 100)   # the green wall at x = 0
    red_ratio = lambda m: (sol.B[m, 0] / sol.B[m, 1]).mean()  # noqa: E731
    assert red_ratio(near_red) > 1.05 * red_ratio(near_green)
    # energy: what is emitted is absorbed or leaves through the open front
    assert s["energy_relative_error"] < 0.02


def test_bake_cli_writes_mesh_stats_and_preview(tmp_path, capsys, valid_gltf):
    out, stats, prev = tmp_path / "c.glb", tmp_path / "s.json", tmp_path / "p.png"
    rc = main(["bake", "-o", str(out), "--max-patch-area", "20000", "--stats", str(stats),
               "--preview", str(prev), "--preview-size", "32"])
    assert rc == 0
    s = json.loads(stats.read_text())
    for k in ("patches", "form_factor_s", "solve_s", "total_s", "iterations", "residual", "converged",
              "reciprocity_error", "row_sum_error", "power_emitted", "power_absorbed", "objects"):
        assert k in s
    assert s["objects"]["red_wall"]["mean_B"][0] > s["objects"]["red_wall"]["mean_B"][1]
    assert out.exists() and (tmp_path / "c.npz").exists() and prev.exists()
    mesh = trimesh.load(out, force="mesh", process=False)
    assert len(mesh.vertices) == s["baked_vertices"]
    doc, _ = gltf.read(out)
    color = doc["accessors"][doc["meshes"][0]["primitives"][0]["attributes"]["COLOR_0"]]
    assert color["count"] == s["baked_vertices"] and color["componentType"] == 5126   # linear float
    valid_gltf(out)


def test_bake_cli_says_when_it_did_not_converge(tmp_path, capsys):
    rc = main(["bake", "-o", str(tmp_path / "c.ply"), "--max-patch-area", "40000", "--solver", "jacobi",
               "--max-iters", "1", "--tol", "1e-9", "-q"])
    assert rc == 3
    assert "NOT converged" in capsys.readouterr().err


def test_a_bake_in_metres_previews_as_the_scene_in_its_own_units(tmp_path, valid_gltf):
    """The Cornell box is in millimetres and its .glb in metres; the preview scales the file back,
    so it sees what a bake of the same box declared in metres sees."""
    from PIL import Image
    from raytrace.scene.loading import load_scene
    scene = load_scene(shipped_scene("cornell_box_classic.toml"))
    assert scene.unit == "mm"
    images = {}
    for unit in ("mm", "m"):
        scene.unit = unit
        st = radiosity.bake(scene, tmp_path / f"{unit}.glb", max_patch_area=20000, preview=tmp_path / f"{unit}.png",
                            preview_size=24)
        doc, _ = gltf.read(tmp_path / f"{unit}.glb")
        assert np.isclose(doc["accessors"][0]["max"][0], 556.0 * gltf.metres_per_unit(unit), rtol=1e-3)
        assert doc["scenes"][0]["extras"]["warplight"]["unit"] == unit
        valid_gltf(tmp_path / f"{unit}.glb")
        images[unit] = np.asarray(Image.open(st["preview"]), np.float64)
    assert images["mm"].mean() > 10
    assert np.abs(images["mm"] - images["m"]).mean() < 0.5
