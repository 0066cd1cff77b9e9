"""Multi-file results are all or nothing: every output path is checked before any work, and the
files of one result (render: image, --hdr, --stats; bake: mesh, .npz, preview, stats) are renamed
into place only once all are written (raytrace.render.film.OutputBatch). A failure after the work
leaves no new file, no temporary file, and the previous files as they were."""
from __future__ import annotations

import os

import pytest

import radiosity
import raytrace
from radiosity.tools import cli as radiosity_cli
from raytrace.render import film, host
from raytrace.render.film import OutputBatch, atomic_write, check_output_paths, written_path
from raytrace.scene.model import shipped_scene
from raytrace.tools import cli as raytrace_cli

BOX = shipped_scene("cornell_box_classic.toml")
SMALL_RENDER = ["--width", "16", "--height", "12", "--spp", "1", "-q"]
SMALL_BAKE = ["--max-patch-area", "40000", "--preview-size", "8", "-q"]


def _write(path, text):
    atomic_write(path, lambda p: open(p, "w").write(text))


def test_a_batch_renames_all_its_files_at_its_end(tmp_path):
    (tmp_path / "a.txt").write_text("old a")
    with OutputBatch() as batch:
        _write(tmp_path / "a.txt", "new a")
        _write(tmp_path / "b.txt", "new b")
        assert (tmp_path / "a.txt").read_text() == "old a" and not (tmp_path / "b.txt").exists()
        assert open(written_path(tmp_path / "b.txt")).read() == "new b"
        with OutputBatch() as inner:            # a batch within a batch is the outer one
            assert inner is batch
            _write(tmp_path / "c.txt", "new c")
        assert not (tmp_path / "c.txt").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.txt", "c.txt"]
    assert (tmp_path / "a.txt").read_text() == "new a"


@pytest.mark.parametrize("error", [OSError("disk full"), KeyboardInterrupt()])
def test_a_failed_batch_leaves_nothing_new(tmp_path, error):
    (tmp_path / "a.txt").write_text("old a")
    with pytest.raises(type(error)):
        with OutputBatch():
            _write(tmp_path / "a.txt", "new a")
            _write(tmp_path / "b.txt", "new b")
            raise error
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"] and (tmp_path / "a.txt").read_text() == "old a"


def test_output_paths_are_checked(tmp_path):
    (tmp_path / "file").write_text("")
    (tmp_path / "folder").mkdir()
    check_output_paths(tmp_path / "new" / "deeper" / "x.png", None, tmp_path / "y.json")
    for paths, message in [((tmp_path / "folder",), "is a folder"),
                           ((tmp_path / "file" / "x.png",), "cannot make its folder"),
                           ((tmp_path / "x.png", tmp_path / "." / "x.png"), "given as two outputs")]:
        with pytest.raises(ValueError, match=message):
            check_output_paths(*paths)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file", "folder"]


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into a read-only folder")
def test_a_read_only_folder_is_refused_before_work(tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        assert raytrace_cli.main(["render", BOX, "-o", str(tmp_path / "r.png"), "--hdr", str(ro / "x.hdr"),
                                  *SMALL_RENDER]) == 2
        assert "cannot write there" in capsys.readouterr().err
    finally:
        ro.chmod(0o755)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ro"] and not list(ro.iterdir())


@pytest.mark.parametrize("extra, message", [
    (["--stats", "{tmp}"], "is a folder"),
    (["--hdr", "{tmp}/file/x.hdr"], "cannot make its folder"),
    (["--hdr", "{tmp}/r.png"], "given as two outputs"),
])
def test_render_outputs_are_refused_before_work(tmp_path, capsys, extra, message):
    (tmp_path / "file").write_text("")
    argv = ["render", BOX, "-o", str(tmp_path / "r.png"), *SMALL_RENDER, *(a.format(tmp=tmp_path) for a in extra)]
    assert raytrace_cli.main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err
    assert [p.name for p in tmp_path.iterdir()] == ["file"]


@pytest.mark.parametrize("extra, message", [
    (["--preview", "{tmp}/p.bmp"], "unsupported image type"),
    (["--preview", "{tmp}/p.png", "--preview-size", "-1"], "--preview-size"),
    (["--stats", "{tmp}"], "is a folder"),
    (["--stats", "{tmp}/b.npz"], "given as two outputs"),
])
def test_bake_outputs_are_refused_before_work(tmp_path, capsys, extra, message, monkeypatch):
    import radiosity.baking as baking

    def no_solve(*a, **k):
        raise AssertionError("the solve ran")
    monkeypatch.setattr(baking, "solve", no_solve)
    argv = ["bake", BOX, "-o", str(tmp_path / "b.glb"), *SMALL_BAKE, *(a.format(tmp=tmp_path) for a in extra)]
    assert radiosity_cli.main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err
    assert not list(tmp_path.iterdir())


def _failing_png_writer(monkeypatch):
    """Make the next .png written fail at write time, as a full disk would."""
    real = film.save_image

    def save_image(path, image, exposure=0.0, display=None):
        if os.fspath(path).endswith(".png"):
            raise OSError(28, "No space left on device")
        real(path, image, exposure, display)
    monkeypatch.setattr(host, "save_image", save_image)


def test_a_bake_whose_preview_fails_writes_nothing(tmp_path, monkeypatch, capsys):
    (tmp_path / "b.glb").write_bytes(b"the previous bake")
    _failing_png_writer(monkeypatch)
    argv = ["bake", BOX, "-o", str(tmp_path / "b.glb"), "--preview", str(tmp_path / "p.png"),
            "--stats", str(tmp_path / "s.json"), *SMALL_BAKE]
    assert radiosity_cli.main(argv) == 2
    err = capsys.readouterr().err
    assert "No space left" in err and err.count("\n") == 1, err
    assert [p.name for p in tmp_path.iterdir()] == ["b.glb"]
    assert (tmp_path / "b.glb").read_bytes() == b"the previous bake"
    monkeypatch.undo()
    st = radiosity.bake(BOX, tmp_path / "b.glb", max_patch_area=40000, preview=tmp_path / "p.png", preview_size=8,
                        stats=tmp_path / "s.json")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.glb", "b.npz", "p.png", "s.json"]
    assert st["preview"] == str(tmp_path / "p.png")


@pytest.mark.parametrize("function", [raytrace.render, radiosity.render], ids=["raytrace.render", "radiosity.render"])
def test_a_render_whose_stats_fail_writes_no_image(tmp_path, monkeypatch, function):
    def write_json(path, data, default=float):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(host, "write_json", write_json)
    kw = {"gather": 0, "max_patch_area": 40000} if function is radiosity.render else {}
    with pytest.raises(OSError, match="No space"):
        function(BOX, width=8, height=6, spp=1, out=tmp_path / "r.png", hdr=tmp_path / "r.hdr",
                 stats=tmp_path / "s.json", **kw)
    assert not list(tmp_path.iterdir())
