"""The benchmark commands run and write their figures (no timing is asserted)."""
import json
import os
import re

import numpy as np
import pytest

from radiosity.tools.cli import main as radiosity_main
from radiosity.tools.reference import path_reference, path_seconds_for, path_sweep
from raytrace.tools import bench
from raytrace.tools.cli import main as raytrace_main
from raytrace.tools.embree_ref import EmbreeReference


def test_raytrace_bench_writes_ratios(tmp_path, capsys):
    out = tmp_path / "b.json"
    # the 1.3M-triangle mesh is left out: its build alone takes seconds
    assert raytrace_main(["bench", "--rays", "2000", "--repeat", "1", "--threads", "2", "--mesh", "sphere_torus_100k",
                          "--mesh", "cornell_box", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    res = doc["results"]
    assert [(r["mesh"], r["rays"]) for r in res] == [(m, k) for m in ("sphere_torus_100k", "cornell_box")
                                                     for k in ("camera", "random")]
    assert doc["threads"] == 2 and all(r["embree_threads"] == 2 for r in res)
    for r in res:
        for q in ("closest", "anyhit"):
            ours, one, many = r[f"ours_{q}_mrays"], r[f"embree_{q}_mrays"], r[f"embree_threads_{q}_mrays"]
            assert 0 < ours < 1e4 and 0 < one < 1e4 and 0 < many < 1e4
            assert r[f"{q}_ratio"] == pytest.approx(ours / one)
            assert r[f"{q}_ratio_same_threads"] == pytest.approx(ours / many)
            assert r[f"embree_{q}_thread_scaling"] == pytest.approx(many / one)
    printed = capsys.readouterr().out
    assert "ours/Embree " in printed and "ours/Embree×2 " in printed


def test_bench_mesh_list_has_a_million_triangle_mesh():
    assert bench.MESHES == ("sphere_torus_100k", "cornell_box", "bumpy_sphere_1m")


def test_embree_threads_cover_every_ray_in_order():
    """Embree from several threads answers each ray as one call does, chunks in ray order."""
    mesh = bench._sphere_torus()
    emb = EmbreeReference(mesh.vertices[mesh.faces].astype(np.float32))
    rng = np.random.default_rng(3)
    o = (rng.random((1001, 3)) * 2 - 1).astype(np.float32)
    d = rng.normal(size=(1001, 3))
    d = (d / np.linalg.norm(d, axis=1, keepdims=True)).astype(np.float32)
    one = emb.closest(o, d)
    chunks = emb.run_threads(o, d, "INTERSECT", threads=3)
    assert len(chunks) > 3  # several chunks per thread
    assert np.array_equal(np.concatenate([c["primID"] for c in chunks]), one["triangle"])
    hit = np.concatenate(emb.run_threads(o, d, "OCCLUDED", threads=3))
    assert np.array_equal(hit != -1, one["triangle"] >= 0) and 0 < (one["triangle"] >= 0).sum() < 1001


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
