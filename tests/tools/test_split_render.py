"""Split renders: crops merged to the whole, frames of a camera path, tiles on a Dask LocalCluster
of two worker processes (bit-identical to the render in one process, a killed worker survived,
an unreachable scheduler is a one-line error)."""
from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import raytrace
from raytrace.render.split import parse_frames, tiles
from raytrace.scene.camera_path import camera_at
from raytrace.scene.model import shipped_scene
from raytrace.tools import cli

SIZE = dict(width=48, height=32, spp=2)
ARGS = ["--width", "48", "--height", "32", "--spp", "2", "-q"]
CROPS = [(0, 0, 20, 13), (20, 0, 48, 13), (0, 13, 20, 32), (20, 13, 48, 32)]


@pytest.fixture(scope="module")
def whole():
    return raytrace.render(shipped_scene("cornell_box.toml"), **SIZE).image


@pytest.mark.parametrize("ext", ["npy", "png"])
def test_four_crops_merge_to_the_whole_render_bit_for_bit(tmp_path, ext):
    assert cli.main(["render", "-o", str(tmp_path / f"whole.{ext}"), *ARGS]) == 0
    parts = []
    for i, c in enumerate(CROPS):
        part = tmp_path / f"part{i}.{ext}"
        assert cli.main(["render", "--crop", ",".join(map(str, c)), "-o", str(part), *ARGS]) == 0
        meta = json.loads((tmp_path / f"part{i}.{ext}.crop.json").read_text())
        assert meta["crop"] == list(c) and (meta["width"], meta["height"]) == (48, 32)
        parts.append(str(part))
    assert cli.main(["merge", *parts, "-o", str(tmp_path / f"merged.{ext}"), "-q"]) == 0
    if ext == "npy":
        a, b = np.load(tmp_path / "whole.npy"), np.load(tmp_path / "merged.npy")
        assert a.shape == (32, 48, 3) and np.array_equal(a, b)
    else:
        from PIL import Image
        assert np.array_equal(np.asarray(Image.open(tmp_path / "whole.png")), np.asarray(Image.open(tmp_path / "merged.png")))
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".tmp-")]
    # parts that leave a gap are refused, nothing written
    assert cli.main(["merge", *parts[:3], "-o", str(tmp_path / f"gap.{ext}"), "-q"]) == 2
    assert not (tmp_path / f"gap.{ext}").exists()


def test_crop_api_and_tiles_in_process(whole):
    sc = shipped_scene("cornell_box.toml")
    r = raytrace.render(sc, **SIZE, crop=(5, 3, 29, 30))
    assert r.image.shape == (27, 24, 3) and r.stats["crop"] == [5, 3, 29, 30]
    assert np.array_equal(r.image, whole[3:30, 5:29])
    t = raytrace.render(sc, **SIZE, tile=16)
    assert t.stats["tiles"] == 6 and np.array_equal(t.image, whole)
    with pytest.raises(ValueError, match="crop"):
        raytrace.render(sc, **SIZE, crop=(0, 0, 49, 32))
    assert tiles((0, 0, 5, 3), 2) == [(0, 0, 2, 2), (2, 0, 4, 2), (4, 0, 5, 2), (0, 2, 2, 3), (2, 2, 4, 3), (4, 2, 5, 3)]
    assert parse_frames("2:5") == [2, 3, 4] and parse_frames("3") == [0, 1, 2] and parse_frames("0:6:2") == [0, 2, 4]


ANIM = """
[[camera.keys]]
time = 0.0
position = [-2, 0.5, 5]
[[camera.keys]]
time = 0.5
position = [0, 1.5, 5]
fov = 30
[[camera.keys]]
time = 1.0
position = [2, 0.5, 5]
"""


def test_camera_path_frames(tmp_path):
    text = open(shipped_scene("spheres.toml")).read().replace("fov = 40\n", "fov = 40\nfps = 4\n", 1) + ANIM
    path = tmp_path / "anim.toml"
    path.write_text(text)
    sc = raytrace.load_scene(str(path))
    assert sc.camera.fps == 4 and len(sc.camera.keys) == 3
    mid = camera_at(sc.camera, 0.5)
    assert np.allclose(mid.position, [0, 1.5, 5]) and mid.fov_deg == 30
    assert np.allclose(camera_at(sc.camera, 9).position, [2, 0.5, 5])
    assert camera_at(sc.camera, 0.25).fov_deg == 35
    out = tmp_path / "f_{:02d}.npy"
    assert cli.main(["render", str(path), "--frames", "0:5:2", "--width", "16", "--height", "12", "--spp", "1",
                     "-o", str(out), "--stats", str(tmp_path / "s.json"), "-q"]) == 0
    frames = [np.load(tmp_path / f"f_{i:02d}.npy") for i in (0, 2, 4)]
    assert not np.array_equal(frames[0], frames[1])
    # frame 2 (time 0.5, at the middle key) is the still render from that key
    still = raytrace.render(dataclasses.replace(sc, camera=mid), width=16, height=12, spp=1).image
    assert np.array_equal(frames[1], still)
    s = json.loads((tmp_path / "s.json").read_text())
    assert [f["frame"] for f in s["frames"]] == [0, 2, 4] and s["frames"][1]["time"] == 0.5
    assert cli.main(["render", str(path), "--frames", "0:2", "-o", str(tmp_path / "x.png"), "-q"]) == 2


@pytest.fixture(scope="module")
def engine():
    pytest.importorskip("distributed")
    from raytrace.tools.cluster import DaskEngine
    with DaskEngine("local:2") as e:
        yield e


def test_tiles_on_a_local_cluster_are_bit_identical(engine, whole, tmp_path):
    r = raytrace.render(shipped_scene("cornell_box.toml"), **SIZE, cluster=engine, tile=16, out=tmp_path / "c.npy")
    assert np.array_equal(r.image, whole) and np.array_equal(np.load(tmp_path / "c.npy"), whole)
    assert r.stats["cluster"]["workers"] == 2 and r.stats["cluster"]["tasks"] == 6


def test_a_scene_rendered_again_on_the_cluster_is_sent_once(engine, whole, monkeypatch):
    sent = []
    scatter = engine.client.scatter
    monkeypatch.setattr(engine.client, "scatter", lambda *a, **k: sent.append(1) or scatter(*a, **k))
    sc = raytrace.load_scene(shipped_scene("cornell_box.toml"))
    sc = dataclasses.replace(sc, source=sc.source + "#again")   # a key of its own: no other test sent it
    first = raytrace.render(sc, **SIZE, cluster=engine, tile=16)
    again = raytrace.render(sc, **SIZE, cluster=engine, tile=16)
    other = raytrace.render(sc, **{**SIZE, "spp": 1}, cluster=engine, tile=16)   # other settings, the same scene
    assert len(sent) == 1
    assert np.array_equal(first.image, whole) and np.array_equal(again.image, whole)
    assert np.array_equal(other.image, raytrace.render(sc, **{**SIZE, "spp": 1}).image)
    assert first.stats["build_s"] > 0 and other.stats["build_s"] == 0.0   # the workers' BVHs were kept


def test_frames_on_a_local_cluster_equal_the_frames_here(engine, tmp_path):
    text = open(shipped_scene("spheres.toml")).read().replace("fov = 40\n", "fov = 40\nfps = 4\n", 1) + ANIM
    (tmp_path / "anim.toml").write_text(text)
    sc = raytrace.load_scene(str(tmp_path / "anim.toml"))
    here = raytrace.render(sc, width=16, height=12, spp=1, frames="1:4:2", out=tmp_path / "h_{}.npy")
    there = raytrace.render(sc, width=16, height=12, spp=1, frames="1:4:2", out=tmp_path / "c_{}.npy", cluster=engine)
    assert there.stats["cluster"]["tasks"] == 2 and np.array_equal(here.image, there.image)
    for f in (1, 3):
        assert np.array_equal(np.load(tmp_path / f"h_{f}.npy"), np.load(tmp_path / f"c_{f}.npy"))


def test_a_killed_worker_has_its_tile_run_elsewhere(engine, whole, tmp_path):
    from raytrace.tools.cluster import _KillOnce
    marker = tmp_path / "killed"
    r = raytrace.render(shipped_scene("cornell_box.toml"), **SIZE, cluster=_KillOnce(engine, marker), tile=16,
                        out=tmp_path / "k.npy")
    assert marker.exists()  # a worker did die
    assert np.array_equal(r.image, whole) and np.array_equal(np.load(tmp_path / "k.npy"), whole)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["k.npy", "killed"]


def test_an_unreachable_scheduler_is_one_line_and_status_2(monkeypatch, capsys, tmp_path):
    pytest.importorskip("distributed")
    from raytrace.tools import cluster
    monkeypatch.setattr(cluster, "CONNECT_TIMEOUT_S", 1)
    assert cli.main(["render", "--cluster", "tcp://127.0.0.1:1", "-o", str(tmp_path / "x.png"), *ARGS]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot reach the scheduler" in err[0]
    assert not list(tmp_path.iterdir())


def test_a_bake_with_its_form_factors_on_the_cluster_equals_the_local_bake(engine, tmp_path):
    import radiosity
    scene = shipped_scene("cornell_box_classic.toml")
    a = radiosity.solve(scene, max_patch_area=20000, matrix="dense")
    b = radiosity.solve(scene, max_patch_area=20000, matrix="dense", cluster=engine)
    assert np.abs(np.asarray(a.B) - np.asarray(b.B)).max() <= 1e-12
    radiosity.bake(scene, tmp_path / "local.ply", max_patch_area=20000)
    radiosity.bake(scene, tmp_path / "cluster.ply", max_patch_area=20000, cluster=engine)
    assert (tmp_path / "local.ply").read_bytes() == (tmp_path / "cluster.ply").read_bytes()
