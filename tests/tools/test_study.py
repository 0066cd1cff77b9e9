"""Accuracy against time: the studies sweep, fit and write; the quality chooser follows the curves."""
import argparse
import csv
import importlib.util
import json
import math

import numpy as np
import pytest

from radiosity.tools import study as rstudy
from raytrace import fits
from radiosity import quality as bake_quality
from raytrace.render import quality
from raytrace.tools import cli_args
from raytrace.tools import study
from raytrace.scene.model import shipped_scene

HAVE_MPL = importlib.util.find_spec("matplotlib") is not None
MODELS = quality.load_models()


def run_cli(module, argv):
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="command", required=True)
    module.add_study_parser(sub)
    args = ap.parse_args(["study", *argv])
    assert args.func is module.run_study
    return args.func(args)


def read_csv(path):
    lines = [line for line in path.read_text().splitlines() if not line.startswith("#")]
    return list(csv.DictReader(lines))


# ------------------------------------------------------------------------------------------------
# sweeps
# ------------------------------------------------------------------------------------------------

def test_tiny_spp_sweep_writes_table_and_plot_and_fits_an_exponent(tmp_path):
    out, png = tmp_path / "spp.csv", tmp_path / "spp.png"
    rc = run_cli(study, ["--knob", "spp", "--values", "1,2,4,8,16", "--reference", "256", "--width", "48",
                         "--height", "36", "--repeat", "1", "-o", str(out), "--plot", str(png), "-q"])
    assert rc == 0
    text = out.read_text()
    assert "# reference:" in text and "# metric: relative RMSE" in text and "# fit [spp-grid]" in text
    rows = read_csv(out)
    assert [int(float(r["x"])) for r in rows] == [1, 4, 16, 2, 8]       # grid series, then lattice
    assert all(float(r["time_s"]) > 0 and float(r["error"]) > 0 for r in rows)
    if HAVE_MPL:
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    else:
        assert not png.exists()


def test_spp_error_exponent_on_a_small_run():
    res = study.study_spp(values=[1, 2, 4, 8, 16], reference=256, width=48, height=36, repeat=1)
    b = res["fits_all"]["error"]["b"]
    assert -0.8 <= b <= -0.25, b
    grid = next(s for s in res["series"] if s["name"] == "spp-grid")
    assert -0.8 <= grid["fits"]["error"]["b"] <= -0.25
    errors = [r["error"] for r in grid["rows"]]
    assert errors == sorted(errors, reverse=True)
    assert res["reference"]["noise"] < errors[-1]      # the reference is finer than the finest setting


def test_depth_sweep_json_falls_geometrically(tmp_path):
    out = tmp_path / "depth.json"
    rc = run_cli(study, ["--knob", "depth", "--values", "0,1,2,4,8", "--reference", "48", "--width", "32",
                         "--height", "24", "--repeat", "1", "-o", str(out), "-q"])
    assert rc == 0
    d = json.loads(out.read_text())
    assert d["reference"]["setting"] == {"max_depth": 48, "cutoff": 0.0}
    s = d["series"][0]
    errors = [r["error"] for r in s["rows"]]
    assert errors == sorted(errors, reverse=True) and errors[-1] < 0.2 * errors[0]
    assert 0.3 < s["fits"]["error"]["r"] < 0.95          # error = c·r^depth, mirrors keep 0.8
    assert d["machine"]["cores"] >= 1 and d["date"]


def test_shadow_samples_sweep_on_the_area_light(tmp_path):
    out = tmp_path / "s.csv"
    rc = run_cli(study, ["--knob", "shadow-samples", "--values", "1,4,16", "--reference", "256", "--width", "32",
                         "--height", "32", "--repeat", "1", "-o", str(out), "-q"])
    assert rc == 0
    rows = read_csv(out)
    errors = [float(r["error"]) for r in rows]
    assert errors == sorted(errors, reverse=True)
    shadow = [int(r["shadow_rays"]) for r in rows]
    assert shadow[0] < shadow[1] < shadow[2]


def test_shadow_samples_sweep_without_area_lights_is_skipped_and_says_why(tmp_path, capsys):
    out = tmp_path / "s.json"
    assert run_cli(study, [shipped_scene("edge_rich.toml"), "--knob", "shadow-samples", "-o", str(out)]) == 0
    assert "no area lights" in capsys.readouterr().err
    assert "no area lights" in json.loads(out.read_text())["skipped"]


def test_bad_study_arguments_exit_2(tmp_path, capsys):
    assert run_cli(study, ["--knob", "spp", "-o", str(tmp_path / "x.txt"), "-q"]) == 2
    assert run_cli(study, ["--knob", "spp", "--values", "1,x", "-q"]) == 2
    assert run_cli(rstudy, ["--knob", "solver", "--solvers", "newton", "-q"]) == 2
    assert "error" in capsys.readouterr().err


def test_radiosity_patch_size_sweep(tmp_path):
    out = tmp_path / "p.json"
    rc = run_cli(rstudy, ["--knob", "patch-size", "--values", "16,8", "--reference", "4", "--no-furnace",
                          "--points", "500", "--repeat", "1", "-o", str(out), "-q"])
    assert rc == 0
    s = json.loads(out.read_text())["series"][0]
    coarse, fine = s["rows"]
    assert coarse["area_fraction"] == 16 and fine["patches"] > coarse["patches"]
    assert 0 < fine["error"] < coarse["error"]


def test_radiosity_form_factor_and_solver_sweeps(tmp_path):
    ff = rstudy.study_form_factors(values=[1, 16], methods=("analytic",), patch_area=0.05, repeat=1, cornell=False)
    rows = ff["series"][0]["rows"]
    assert rows[1]["error"] < rows[0]["error"]
    assert ff["reference"]["kind"] == "analytic"
    out = tmp_path / "s.csv"
    rc = run_cli(rstudy, ["--knob", "solver", "--values", "1e-2,1e-5", "--solvers", "jacobi,gauss-seidel",
                          "--patch-area", "8", "--repeat", "1", "-o", str(out), "-q"])
    assert rc == 0
    rows = [r for r in read_csv(out) if r["series"] != "direct"]
    for name in ("jacobi", "gauss-seidel"):
        loose, tight = [r for r in rows if r["series"] == name]
        assert float(tight["error"]) < float(loose["error"])
        assert float(tight["residual"]) <= 1e-5


def test_furnace_with_analytic_form_factors_is_exact_at_every_patch_size():
    s = rstudy.furnace_series("analytic", repeat=1, device=None, progress=False)
    assert all(r["error"] < 1e-6 for r in s["rows"])


# ------------------------------------------------------------------------------------------------
# fits
# ------------------------------------------------------------------------------------------------

def test_fits_recover_known_laws():
    x = np.array([1, 2, 4, 8, 16.0])
    p = fits.fit_power(x, 3 * x ** -0.5)
    assert p["a"] == pytest.approx(3) and p["b"] == pytest.approx(-0.5) and p["r2"] == pytest.approx(1)
    e = fits.fit_exp(x, 2 * 0.7 ** x)
    assert e["r"] == pytest.approx(0.7)
    lin = fits.fit_linear(x, 0.01 + 0.002 * x)
    assert lin["a"] == pytest.approx(0.01) and lin["b"] == pytest.approx(0.002)
    assert fits.evaluate(p, 4.0) == pytest.approx(1.5)


def test_error_against_the_truth_takes_the_reference_out():
    x = np.array([4, 2, 1.0])
    c, d, x_ref = 0.1, 0.7, 0.5
    measured = np.hypot(c * x ** d, c * x_ref ** d)
    f = fits.fit_power_vs_truth(x, measured, x_ref)
    assert f["b"] == pytest.approx(d, abs=0.02) and f["a"] == pytest.approx(c, rel=0.03)


def test_knee_of_an_elbow_and_none_for_a_straight_line():
    t = np.array([1, 2, 3, 4, 8, 16, 32.0])
    e = np.array([1, 0.3, 0.1, 0.05, 0.04, 0.035, 0.03])
    assert fits.knee_index(t, e) in (2, 3)      # (3, 0.1) or (4, 0.05): where the fall stops
    assert fits.knee_index(t, 1 / t) is None


def test_shipped_fits_match_their_measured_points():
    for key, model in MODELS.items():
        for s in model["series"]:
            f = s.get("fits", {}).get("error")
            if not f or f["r2"] < 0.9:
                continue
            for r in s["rows"]:
                if isinstance(r["x"], (int, float)) and r["error"] and (f["model"] == "exp" or r["x"] > 0):
                    assert abs(math.log(fits.evaluate(f, r["x"]) / r["error"])) < math.log(3), (key, s["name"], r)


# ------------------------------------------------------------------------------------------------
# the quality chooser
# ------------------------------------------------------------------------------------------------

def test_quality_presets_trade_time_for_error():
    for scene in (None, shipped_scene("edge_rich.toml")):
        d, m, h = (quality.choose_render(quality=q, scene=scene) for q in ("draft", "default", "high"))
        assert d["predicted_time_s"] < m["predicted_time_s"] < h["predicted_time_s"]
        assert d["predicted_error"] > m["predicted_error"] > h["predicted_error"]
        assert d["target_met"] and m["target_met"] and h["target_met"]
        assert h["predicted_error"] <= quality.PRESETS["render"]["high"]
    d, h = bake_quality.choose_bake(quality="draft"), bake_quality.choose_bake(quality="high")
    assert d["predicted_time_s"] < h["predicted_time_s"] and d["predicted_error"] > h["predicted_error"]
    assert d["patches"] < h["patches"]


def _spp_curve(width, height):
    """Predicted (time, error) for every spp candidate, straight from the shipped JSON."""
    m = MODELS["raytrace/spp"]
    W0, H0 = m["settings"]["width"], m["settings"]["height"]
    t = m["fits_all"]["time"]
    fits = {s["name"]: s["fits"]["error"] for s in m["series"]}
    out = {}
    for spp in quality.SPP_CANDIDATES:
        r = int(math.floor(math.sqrt(spp) + 0.5))
        f = fits["spp-grid" if r * r == spp else "spp-lattice"]
        out[spp] = (t["a"] + t["b"] * spp * width * height / (W0 * H0), f["a"] * spp ** f["b"])
    return out


@pytest.mark.parametrize("budget", [0.02, 0.05, 0.1, 0.3, 1.0])
def test_time_budget_picks_the_most_accurate_point_within_it(budget):
    W, H = 128, 96
    c = quality.choose_render(time_budget=budget, scene=shipped_scene("edge_rich.toml"), width=W, height=H)
    curve = _spp_curve(W, H)
    t, e = curve[c["spp"]]
    assert c["predicted_time_s"] == pytest.approx(t) and c["predicted_error"] == pytest.approx(e)
    assert c["within_budget"] and t <= budget
    assert all(err >= e for tt, err in curve.values() if tt <= budget)
    assert c["max_depth"] is None and c["render_kwargs"] == {"spp": c["spp"]}   # the scene reflects nothing
    # and the prediction stays near what was measured at the neighbouring spp
    rows = [r for s in MODELS["raytrace/spp"]["series"] for r in s["rows"]]
    near = min(rows, key=lambda r: abs(math.log(r["x"] / c["spp"])))
    if near["x"] == c["spp"]:
        assert abs(math.log(e / near["error"])) < math.log(2)


def test_target_error_picks_the_cheapest_point_that_meets_it():
    W, H = 128, 96
    for target in (0.1, 0.03, 0.01):
        c = quality.choose_render(target_error=target, scene=shipped_scene("edge_rich.toml"), width=W, height=H)
        curve = _spp_curve(W, H)
        t, e = curve[c["spp"]]
        assert e <= target and all(tt >= t for tt, err in curve.values() if err <= target)


def test_reflective_scene_chooses_depth_and_budget_holds():
    c = quality.choose_render(time_budget=2.0, scene=shipped_scene("cornell_box.toml"))
    assert c["max_depth"] is not None and c["predicted_time_s"] <= 2.0
    cands, _ = quality.render_candidates(shipped_scene("cornell_box.toml"))
    assert all(x["predicted_error"] >= c["predicted_error"] for x in cands if x["predicted_time_s"] <= 2.0)
    e_d = MODELS["raytrace/depth"]["series"][0]["fits"]["error"]
    assert c["error_parts"]["depth"] == pytest.approx(e_d["a"] * e_d["r"] ** c["max_depth"])


def test_area_light_scene_chooses_shadow_samples():
    classic = shipped_scene("cornell_box_classic.toml")
    c = quality.choose_render(time_budget=0.5, scene=classic, width=256, height=256)
    cands, basis = quality.render_candidates(classic, 256, 256)
    assert c["shadow_samples"] and "shadow_samples" in basis
    assert all(x["predicted_error"] >= c["predicted_error"] for x in cands if x["predicted_time_s"] <= 0.5)
    sc = quality.apply_scene(classic, c)
    assert [x.samples for x in sc.lights if x.kind == "area"] == [c["shadow_samples"]]
    e = MODELS["raytrace/shadow-samples"]["series"][0]["fits"]["error"]
    assert c["error_parts"]["shadow_samples"] == pytest.approx(e["a"] * (c["shadow_samples"] * c["spp"]) ** e["b"])
    assert quality.choose_render(scene=shipped_scene("edge_rich.toml"))["shadow_samples"] is None


def test_bake_budget_is_most_accurate_within_it_and_follows_the_patch_curve():
    budget = 1.0
    c = bake_quality.choose_bake(time_budget=budget)
    cands, _ = bake_quality.bake_candidates()
    assert c["predicted_time_s"] <= budget
    assert all(x["predicted_error"] >= c["predicted_error"] for x in cands if x["predicted_time_s"] <= budget)
    f = next(s for s in MODELS["radiosity/patch-size"]["series"] if s["name"] == "cornell")["fits"]["error_true"]
    assert c["error_parts"]["patch_size"] == pytest.approx(f["a"] * c["max_patch_area_fraction"] ** (f["b"] / 2))
    assert set(c["solve_kwargs"]) >= {"max_patch_area", "samples", "solver", "form_factors"}


def test_unreachable_requests_say_so():
    c = quality.choose_render(time_budget=1e-6)
    assert c["within_budget"] is False and c["spp"] == 1
    c = quality.choose_render(target_error=1e-9, scene=shipped_scene("edge_rich.toml"))
    cands, _ = quality.render_candidates(shipped_scene("edge_rich.toml"))
    assert c["target_met"] is False and c["predicted_error"] == min(x["predicted_error"] for x in cands)
    assert "not reachable" in quality.summary(c)
    with pytest.raises(ValueError):
        quality.choose_render(quality="ultra")


def test_quality_arguments():
    p = argparse.ArgumentParser()
    cli_args.add_quality_args(p)
    none = p.parse_args([])
    assert not quality.requested(none.quality, none.time_budget, none.target_error)
    a = p.parse_args(["--quality", "draft", "--time-budget", "0.5"])
    c = quality.choose_render(quality=a.quality, time_budget=a.time_budget, target_error=a.target_error,
                              scene=shipped_scene("spheres.toml"))
    assert c["quality"] == "draft" and c["predicted_time_s"] <= 0.5 and "spp" in c["render_kwargs"]
    b = bake_quality.choose_bake(target_error=p.parse_args(["--target-error", "0.2"]).target_error)
    assert b["predicted_error"] <= 0.2 and b["solve_kwargs"]["max_patch_area"] > 0
    json.dumps({"quality": c}), json.dumps({"quality": b})     # --stats can carry them


def test_gather_sweep_against_the_path_traced_reference(tmp_path):
    out = tmp_path / "g.json"
    rc = run_cli(study, ["--knob", "gather", "--values", "0,2,16", "--spp", "4", "--repeat", "1", "-o", str(out), "-q"])
    assert rc == 0
    d = json.loads(out.read_text())
    assert d["reference"]["kind"] == "path-traced"
    rows = d["series"][0]["rows"]
    assert [r["x"] for r in rows] == [2, 16]      # gather 0 (the split render) is a note, not a fit point
    assert rows[1]["error"] < rows[0]["error"] and rows[0]["gather_rays"] < rows[1]["gather_rays"]
    assert any("gather 0" in n for n in d["notes"])


def test_gather_sweep_without_area_lights_is_skipped(tmp_path, capsys):
    out = tmp_path / "g.json"
    assert run_cli(study, [shipped_scene("edge_rich.toml"), "--knob", "gather", "-o", str(out)]) == 0
    assert "area light" in json.loads(out.read_text())["skipped"]


def test_fits_of_points_that_barely_differ_are_none_not_an_overflow():
    # two timings within noise of each other (seen in CI: 0.01331 s and 0.01324 s) give a slope
    # whose intercept overflows exp(): no fit, not an OverflowError
    assert fits.fit_power([0.01330814, 0.01324415], [0.15605189, 0.0462385]) is None
    assert fits.fit_exp([1.0, 1.0 + 1e-9], [1.0, 10.0]) is None
    assert fits.fit_power([1.0, 2.0], [1.0, 0.5])["b"] == pytest.approx(-1.0)
