"""The benchmark commands run and write their figures (no timing is asserted)."""
import json

from radiosity.tools.cli import main as radiosity_main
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


def test_radiosity_bench_clustered_rows(tmp_path):
    out = tmp_path / "r.json"
    assert radiosity_main(["bench", "--areas", "40000", "--reference-area", "20000", "--size", "16",
                           "--matrix", "clustered", "--json", str(out)]) == 0
    res = json.loads(out.read_text())
    row = res["results"][0]
    assert row["matrix"] == "clustered" and row["clusters"] < row["patches"]
    assert row["form_factor_mib"] > 0 and row["visibility_rays_per_s"] > 0
    assert res["target_20k"] is None   # no row reached 20,000 patches
