"""The command line, in-process at small resolution."""
import json
import time

import numpy as np
import warp as wp
from PIL import Image

import radiosity
import raytrace
from raytrace.tools.cli import main
from raytrace.scene.image_files import read_rgbe
from raytrace.scene.model import shipped_scene


def test_render_default_scene_writes_png_and_stats(tmp_path, capsys):
    out, stats = tmp_path / "c.png", tmp_path / "s.json"
    assert main(["render", "-o", str(out), "--width", "48", "--height", "40", "--spp", "2",
                 "--stats", str(stats), "--hdr", str(tmp_path / "c.hdr")]) == 0
    img = np.asarray(Image.open(out))
    assert img.shape == (40, 48, 3) and img.max() > 0
    s = json.loads(stats.read_text())
    for k in ("time_s", "compile_s", "trace_s", "width", "height", "spp", "device", "triangles", "rays", "effects"):
        assert k in s
    assert s["width"] == 48 and s["height"] == 40 and s["spp"] == 2 and s["device"] == "cpu"
    assert s["rays"]["primary"] == 48 * 40 * 2
    assert s["rays"]["shadow"] > 0 and s["rays"]["reflection"] > 0 and s["rays"]["refraction"] > 0
    hdr = read_rgbe(tmp_path / "c.hdr")
    assert hdr.shape == (40, 48, 3)
    assert "wrote" in capsys.readouterr().err
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".tmp-")]


def test_render_npy_is_linear(tmp_path):
    out = tmp_path / "c.npy"
    assert main(["render", shipped_scene("spheres.toml"), "-o", str(out), "--width", "16", "--height", "12",
                 "--spp", "1", "-q"]) == 0
    a = np.load(out)
    assert a.shape == (12, 16, 3) and a.dtype == np.float32


def test_info_lists_the_scene(capsys):
    assert main(["info", "--explain"]) == 0
    out = capsys.readouterr().out
    assert "triangles" in out and "mirror_sphere" in out and "point" in out and "refraction" in out


def test_verify_agrees(capsys):
    assert main(["verify", shipped_scene("cornell_box_classic.toml"), "--rays", "4000"]) == 0
    assert "agree" in capsys.readouterr().out


def test_bad_scene_is_one_line_and_exit_2(tmp_path, capsys):
    p = tmp_path / "bad.toml"
    p.write_text('[camera]\nposition = [0, 0, 5]\nlook_at = [0, 0, 0]\n[materials.m]\nkd = 2\n'
                 '[[objects]]\ntype = "box"\nmaterial = "m"\n')
    assert main(["render", str(p), "-o", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "bad.toml" in err and "materials.m.kd" in err and "Traceback" not in err
    assert not (tmp_path / "x.png").exists()


def test_missing_scene_and_bad_output_type(tmp_path, capsys):
    assert main(["render", str(tmp_path / "nope.toml")]) == 2
    assert main(["render", "-o", str(tmp_path / "x.gif")]) == 2
    err = capsys.readouterr().err
    assert "no such scene file" in err and "unsupported image type" in err


def test_compile_s_counts_every_module_load(tmp_path, monkeypatch):
    """compile_s holds the BVH builder's and the solve's module loads, not only the render kernel's:
    each load of those modules is made 0.3 s slower here."""
    for name in ("raytrace.accel.bvh_build_kernels", "radiosity.ff_kernels"):
        module = wp.get_module(name)
        real_load = module.load

        def slow_load(*args, real_load=real_load, **kwargs):
            time.sleep(0.3)
            return real_load(*args, **kwargs)
        monkeypatch.setattr(module, "load", slow_load)
    tiny = dict(width=8, height=8, spp=1)
    assert raytrace.render(shipped_scene("cornell_box.toml"), **tiny).stats["compile_s"] >= 0.3
    s = radiosity.render(shipped_scene("cornell_box_classic.toml"), effects={"radiosity": True}, max_patch_area=20000,
                         **tiny).stats
    assert s["compile_s"] >= 0.6   # the BVH builder's load and the form factors'
