"""The benchmark commands run and write their figures (no timing is asserted)."""
import json
import os
import re

import numpy as np
import pytest

from radiosity.tools.cli import main as radiosity_main
from radiosity.tools.reference import path_reference, path_seconds_for, path_sweep
from raytrace.tools.cli import main as raytrace_main


def test_raytrace_bench_writes_ratios(tmp_path, capsys):
    out = tmp_path / "b.json"
    assert raytrace_main(["bench", "--rays", "2000", "--repeat", "1", "--json", str(out)]) == 0
    res = json.loads(out.read_text())["results"]
    assert {r["mesh"] for r in res} == {"sphere_torus_100k", "cornell_box"}
    assert all(r["closest_ratio"] > 0 and r["anyhit_ratio"] > 0 for r in res)
    assert "ours/Embree" in capsys.readouterr().out


def test_radiosity_bench_writes_rows(tmp_path):
    out = tmp_path / "r.json"
    assert radiosity_main(["bench", "--areas", "40000", "--reference-area", "20000", "--size", "16",
                           "--json", str(out)]) == 0
    res = json.loads(out.read_text())
    row = res["results"][0]
    assert row["patches"] > 0 and row["rows_per_s"] > 0 and 0 <= row["rel_rmse_vs_reference"] < 1
    # the shipped classic box is also measured against the path-traced reference
    pr = row["path_reference"]
    assert 0 < pr["rel_rmse_split"] < pr["rel_rmse_bake"] and pr["split_render_s"] > 0
    # the final gather takes the bake's errors two bounces away: better than the split even here
    assert 0 < pr["rel_rmse_gather"] < pr["rel_rmse_split"] and pr["gather_render_s"] > 0
    assert res["path_reference"]["spp"] == 8192 and res["target_rmse"]["met"] is False
    # the path tracer's seconds for the bake alone's error, and their ratio to the bake's
    cpu = lambda s, cores: s * cores  # noqa: E731  (CPU seconds from CPU seconds over the cores)
    assert pr["path_tracer_s"] > 0 and pr["path_tracer_ratio"] == pytest.approx(
        cpu(pr["path_tracer_s"], path_sweep()["cores"]) / cpu(row["bake_cpu_s"], os.cpu_count()))


def test_radiosity_bench_clustered_rows(tmp_path):
    out = tmp_path / "r.json"
    assert radiosity_main(["bench", "--areas", "40000", "--reference-area", "20000", "--size", "16",
                           "--matrix", "clustered", "--json", str(out)]) == 0
    res = json.loads(out.read_text())
    row = res["results"][0]
    assert row["matrix"] == "clustered" and row["clusters"] < row["patches"]
    assert row["form_factor_mib"] > 0 and row["visibility_rays_per_s"] > 0
    assert res["target_20k"] is None   # no row reached 20,000 patches


def test_path_seconds_for_follows_the_shipped_sweep():
    """The fits of the shipped spp sweep give back each swept render's spp from its error (within
    its Monte Carlo scatter: ±30 %), a quarter of the excess error² needs 4× the spp, and errors at
    or below the reference's own noise are out of the path tracer's reach."""
    sweep = path_sweep()
    rows = sweep["sweep"]
    for row in rows:
        need = path_seconds_for(row["rel_rmse"], sweep)
        assert need["spp"] == pytest.approx(row["spp"], rel=0.3)
        assert need["seconds"] == pytest.approx(row["seconds"], rel=0.3)
        assert need["extrapolated"] is False or row in (rows[0], rows[-1])
    assert path_seconds_for(0.95, sweep)["extrapolated"]
    assert path_seconds_for(rows[-1]["rel_rmse"] * 0.9, sweep)["extrapolated"]
    noise = sweep["fit"]["error"]["noise"]
    # the noise floor the fit finds is the reference's own noise, as its 8 passes' spread gave it
    own = float(re.search(r"([0-9.]+) % without emitter", path_reference()[1]["noise"]).group(1)) / 100
    assert own == pytest.approx(noise, rel=0.25)
    e = 0.03
    quarter = np.sqrt(noise ** 2 + (e ** 2 - noise ** 2) / 4)
    ratio = path_seconds_for(quarter, sweep)["spp"] / path_seconds_for(e, sweep)["spp"]
    assert ratio == pytest.approx(4.0)
    assert path_seconds_for(noise, sweep) is None and path_seconds_for(noise / 2, sweep) is None
