"""The API mirrors the command line: every option of ``raytrace render`` and ``radiosity bake`` is a
keyword of the function the command calls, by the same name, and the function writes what the
command writes."""
import argparse
import inspect
import json

import numpy as np
import pytest
from PIL import Image

import radiosity
import raytrace
from radiosity.tools import cli as radiosity_cli
from raytrace.scene.model import shipped_scene
from raytrace.scene.loading import load_scene
from raytrace.tools import cli as raytrace_cli
from raytrace.tools import cli_args


def subparser(parser: argparse.ArgumentParser, name: str) -> argparse.ArgumentParser:
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices[name]


def option_keywords(parser) -> set[str]:
    """The API keywords a subcommand's options stand for (``-q`` is ``progress=not quiet``)."""
    d = cli_args.dests(parser)
    assert "quiet" in d
    return (d - cli_args.NOT_KEYWORDS) | {"progress"}


@pytest.mark.parametrize("function", [raytrace.render, radiosity.render], ids=["raytrace.render", "radiosity.render"])
def test_every_render_option_is_a_keyword(function):
    params = set(inspect.signature(function).parameters)
    options = option_keywords(subparser(raytrace_cli._parser(), "render"))
    assert options <= params, options - params
    assert {"out", "hdr", "stats", "exposure", "quality", "time_budget", "target_error", "effects", "seed",
            "device", "width", "height", "spp", "max_depth", "cutoff", "gather", "accel"} <= params


def test_every_bake_option_is_a_keyword():
    params = set(inspect.signature(radiosity.bake).parameters)
    options = option_keywords(subparser(radiosity_cli._parser(), "bake"))
    assert options <= params, options - params
    assert {"form_factors", "quality", "time_budget", "target_error", "exposure", "seed", "device"} <= params


def test_both_render_functions_take_the_same_keywords():
    a, b = inspect.signature(raytrace.render), inspect.signature(radiosity.render)
    assert list(a.parameters) == list(b.parameters)
    assert {k: p.default for k, p in a.parameters.items()} == {k: p.default for k, p in b.parameters.items()}


def test_solve_takes_form_factors():
    params = inspect.signature(radiosity.solve).parameters
    assert params["form_factors"].default == "analytic"


def test_shared_flags_are_defined_once():
    # the same flag, the same definition, in both commands
    r = subparser(raytrace_cli._parser(), "render")
    b = subparser(radiosity_cli._parser(), "bake")
    for dest in ("device", "seed", "quiet", "quality", "time_budget", "target_error", "stats", "out"):
        ra = next(a for a in r._actions if a.dest == dest)
        ba = next(a for a in b._actions if a.dest == dest)
        assert ra.option_strings == ba.option_strings and ra.choices == ba.choices and ra.type == ba.type, dest


def test_render_out_writes_what_the_command_writes(tmp_path):
    size = ["--width", "24", "--height", "16", "--spp", "1"]
    assert raytrace_cli.main(["render", "-o", str(tmp_path / "cli.png"), "--hdr", str(tmp_path / "cli.npy"),
                              "--stats", str(tmp_path / "cli.json"), *size, "-q"]) == 0
    res = raytrace.render(shipped_scene("cornell_box.toml"), width=24, height=16, spp=1, out=tmp_path / "api.png",
                          hdr=tmp_path / "api.npy", stats=tmp_path / "api.json")
    cli_png, api_png = np.asarray(Image.open(tmp_path / "cli.png")), np.asarray(Image.open(tmp_path / "api.png"))
    assert api_png.shape == (16, 24, 3) and np.array_equal(cli_png, api_png)
    assert np.array_equal(np.load(tmp_path / "cli.npy"), np.load(tmp_path / "api.npy"))
    cli_stats, api_stats = (json.loads((tmp_path / f"{n}.json").read_text()) for n in ("cli", "api"))
    assert set(cli_stats) == set(api_stats) == set(res.stats)
    scene = load_scene(shipped_scene("cornell_box.toml"))
    assert api_stats["exposure"] == scene.render["exposure"] and api_stats["output"] == str(tmp_path / "api.png")
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".tmp-")]


def test_render_checks_its_outputs_before_rendering(tmp_path):
    with pytest.raises(ValueError, match="unsupported image type"):
        raytrace.render(shipped_scene("spheres.toml"), width=8, height=8, spp=1, out=tmp_path / "x.gif")
    assert not list(tmp_path.iterdir())


def test_render_quality_is_chosen_and_recorded(tmp_path):
    res = raytrace.render(shipped_scene("spheres.toml"), width=16, height=12, quality="draft", max_depth=1)
    q = res.stats["quality"]
    assert q["quality"] == "draft" and res.stats["spp"] == q["spp"] and res.stats["max_depth"] == 1


BAKE = ["--max-patch-area", "20000", "--tonemap", "reinhard"]


def test_bake_writes_what_the_command_writes(tmp_path):
    rc = radiosity_cli.main(["bake", "-o", str(tmp_path / "cli.ply"), "--stats", str(tmp_path / "cli.json"),
                             "--preview", str(tmp_path / "cli.png"), "--preview-size", "16", *BAKE, "-q"])
    assert rc == 0
    st = radiosity.bake(shipped_scene("cornell_box_classic.toml"), out=tmp_path / "api.ply", max_patch_area=20000,
                        tonemap="reinhard", stats=tmp_path / "api.json", preview=tmp_path / "api.png", preview_size=16)
    assert st["converged"] is True and st["output"] == [str(tmp_path / "api.ply"), str(tmp_path / "api.npz")]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        f"{n}.{e}" for n in ("api", "cli") for e in ("ply", "npz", "json", "png"))
    assert (tmp_path / "cli.ply").read_bytes() == (tmp_path / "api.ply").read_bytes()
    with np.load(tmp_path / "cli.npz") as a, np.load(tmp_path / "api.npz") as b:
        assert set(a.files) == set(b.files) and all(np.array_equal(a[k], b[k]) for k in a.files)
    assert np.array_equal(np.asarray(Image.open(tmp_path / "cli.png")), np.asarray(Image.open(tmp_path / "api.png")))
    cli_stats = json.loads((tmp_path / "cli.json").read_text())
    assert set(cli_stats) == set(st) == set(json.loads((tmp_path / "api.json").read_text()))
    # the exposure defaults to the scene's, as raytrace render's does
    assert st["exposure"] == cli_stats["exposure"] == load_scene(shipped_scene("cornell_box_classic.toml")).render["exposure"]


def test_bake_returns_unconverged_stats_and_the_command_exits_3(tmp_path, capsys, valid_gltf):
    st = radiosity.bake(shipped_scene("cornell_box_classic.toml"), tmp_path / "c.glb", max_patch_area=40000,
                        solver="jacobi", max_iters=1, tol=1e-9)
    assert st["converged"] is False and (tmp_path / "c.glb").exists()
    valid_gltf(tmp_path / "c.glb")
    assert radiosity_cli.main(["bake", "-o", str(tmp_path / "d.glb"), "--max-patch-area", "40000", "--solver",
                               "jacobi", "--max-iters", "1", "--tol", "1e-9", "-q"]) == 3


def test_bake_checks_its_arguments_before_solving(tmp_path):
    scene = shipped_scene("cornell_box_classic.toml")
    with pytest.raises(ValueError, match=r".glb, .gltf or .ply"):
        radiosity.bake(scene, tmp_path / "x.obj")
    with pytest.raises(ValueError, match="unsupported image type"):
        radiosity.bake(scene, tmp_path / "x.glb", preview=tmp_path / "p.gif")
    with pytest.raises(ValueError, match="--samples"):
        radiosity.bake(scene, tmp_path / "x.glb", samples=0)
    assert not list(tmp_path.iterdir())


def test_render_effect_radiosity_on_is_the_two_pass_render(tmp_path):
    out = tmp_path / "r.png"
    assert raytrace_cli.main(["render", shipped_scene("cornell_box_classic.toml"), "-o", str(out), "--width", "16",
                              "--height", "12", "--spp", "1", "--gather", "2", "--effect", "radiosity=on",
                              "--stats", str(tmp_path / "s.json"), "-q"]) == 0
    s = json.loads((tmp_path / "s.json").read_text())
    assert s["effects"]["radiosity"]["on"] and "radiosity" in s and s["output"] == str(out) and out.exists()


def test_bake_quality_is_chosen_around_explicit_settings(tmp_path, valid_gltf):
    st = radiosity.bake(shipped_scene("cornell_box_classic.toml"), tmp_path / "q.glb", quality="draft", samples=2)
    valid_gltf(tmp_path / "q.glb")
    q = st["quality"]
    assert q["quality"] == "draft" and q["samples"] == st["samples"] == 2 and st["solver"] == q["solver"]
    assert q["solve_kwargs"]["form_factors"] == "analytic"
