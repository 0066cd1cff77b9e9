"""The commands behave as command-line users expect: quiet on the CPU, ``--version``, ``--threads``,
``-q`` everywhere, defaults and exit statuses in ``--help``, sizes of 0 and unwritable output types
refused before any work, Ctrl-C one line and status 130 with no partial file, progress with rate
and time left."""
from __future__ import annotations

import argparse
import io
import json
import pathlib
import signal
import subprocess
import sys
import time
import tomllib

import pytest

import radiosity
import raytrace
from radiosity.tools import cli as radiosity_cli
from raytrace import parallel
from raytrace.progress import Progress
from raytrace.scene.model import shipped_scene
from raytrace.tools import cli as raytrace_cli
from raytrace.tools import cli_args

ROOT = pathlib.Path(__file__).resolve().parents[2]
#: the subcommands that run kernels (``info`` only reads the scene)
COMPUTING = {"raytrace": ("render", "verify", "bench", "study"), "radiosity": ("bake", "bench", "study")}
TINY = ["--width", "8", "--height", "6", "--spp", "1"]


def _parsers():
    return {"raytrace": raytrace_cli._parser(), "radiosity": radiosity_cli._parser()}


def _subcommands():
    return [(prog, name, sub) for prog, p in _parsers().items() for name, sub in cli_args.subparsers_of(p).items()]


def _run(*args, timeout=300):
    return subprocess.run([sys.executable, *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout)


# -- quiet on the CPU ------------------------------------------------------------------------------

def test_a_cpu_render_prints_no_cuda_warning(tmp_path):
    r = _run("-m", "raytrace.tools.cli", "render", "scenes/spheres.toml", *TINY, "--device", "cpu", "-q",
             "-o", str(tmp_path / "a.png"))
    assert r.returncode == 0 and r.stderr == "", r.stderr
    r = _run("-m", "raytrace.tools.cli", "render", "scenes/spheres.toml", *TINY, "-q", "-o", str(tmp_path / "b.png"))
    assert r.returncode == 0 and "CUDA" not in r.stderr, r.stderr


def test_cuda_asked_for_without_one_is_a_clear_error(tmp_path):
    import warp as wp
    raytrace.accel.accel.init_warp()
    if wp.is_cuda_available():
        pytest.skip("this machine has CUDA")
    r = _run("-m", "raytrace.tools.cli", "render", "scenes/spheres.toml", *TINY, "--device", "cuda",
             "-o", str(tmp_path / "a.png"))
    assert r.returncode == 2
    assert r.stderr.splitlines()[-1].startswith("raytrace: error: --device cuda: no CUDA device")
    assert not list(tmp_path.iterdir())


# -- --version -------------------------------------------------------------------------------------

def test_version_of_the_packages_and_the_commands(capsys):
    from importlib import metadata

    from raytrace.version import pyproject_version
    declared = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    assert pyproject_version() == declared
    try:
        expected = metadata.version("warplight")
    except metadata.PackageNotFoundError:
        expected = declared
    assert raytrace.__version__ == radiosity.__version__ == expected
    for prog, main in (("raytrace", raytrace_cli.main), ("radiosity", radiosity_cli.main)):
        with pytest.raises(SystemExit) as e:
            main(["--version"])
        assert e.value.code == 0 and capsys.readouterr().out.strip() == f"{prog} {expected}"


# -- --threads and WARPLIGHT_THREADS ---------------------------------------------------------------

def test_every_computing_command_takes_threads():
    have = {(prog, name) for prog, name, sub in _subcommands() if "threads" in cli_args.dests(sub)}
    assert have == {(prog, name) for prog, names in COMPUTING.items() for name in names}


def test_worker_count_honours_threads_then_the_environment(monkeypatch):
    monkeypatch.setenv("WARPLIGHT_THREADS", "3")
    assert parallel.worker_count() == 3
    with parallel.using_threads(5):
        assert parallel.worker_count() == 5
    assert parallel.worker_count() == 3
    monkeypatch.setenv("WARPLIGHT_THREADS", "many")
    with pytest.raises(ValueError, match="WARPLIGHT_THREADS"):
        parallel.worker_count()
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="threads"):
            with parallel.using_threads(bad):
                pass


@pytest.mark.parametrize("function", [raytrace.render, radiosity.render], ids=["raytrace.render", "radiosity.render"])
def test_render_threads_holds_for_the_call(function):
    before = parallel.worker_count()
    kw = {"gather": 0, "max_patch_area": 40000} if function is radiosity.render else {}
    res = function(shipped_scene("cornell_box_classic.toml"), width=8, height=6, spp=1, device="cpu", threads=1, **kw)
    assert res.stats["threads"] == 1 and parallel.worker_count() == before


def test_bake_threads_holds_for_the_call(monkeypatch, tmp_path):
    import radiosity.baking as baking
    seen = []

    def spy(*a, **k):
        seen.append(parallel.worker_count())
        raise KeyboardInterrupt  # stop before any work
    monkeypatch.setattr(baking, "solve", spy)
    with pytest.raises(KeyboardInterrupt):
        radiosity.bake(shipped_scene("cornell_box_classic.toml"), tmp_path / "x.glb", threads=2)
    assert seen == [2]
    assert radiosity_cli.main(["bake", "-o", str(tmp_path / "y.glb"), "--threads", "1", "-q"]) == 130
    assert seen == [2, 1] and not list(tmp_path.iterdir())


# -- -q, defaults and exit statuses in --help ------------------------------------------------------

def test_every_subcommand_has_quiet():
    missing = [f"{prog} {name}" for prog, name, sub in _subcommands() if "quiet" not in cli_args.dests(sub)]
    assert not missing


def test_every_option_shows_its_default_and_every_help_its_exit_statuses():
    fmt = cli_args.HelpFormatter("x")
    missing = []
    for prog, name, sub in _subcommands():
        for a in sub._actions:
            if a.option_strings and a.default is not argparse.SUPPRESS and "default" not in fmt._get_help_string(a):
                missing.append(f"{prog} {name} {a.option_strings[-1]}")
        text = sub.format_help()
        assert "exit status:" in text and "130" in text and " 2  " in text, f"{prog} {name}"
    assert not missing, missing
    assert " 3  the solver stopped" in cli_args.subparsers_of(_parsers()["radiosity"])["bake"].format_help()
    assert " 1  our BVH and Embree disagree" in cli_args.subparsers_of(_parsers()["raytrace"])["verify"].format_help()
    assert "verify: our BVH" in _parsers()["raytrace"].format_help()


def test_quiet_info_and_verify(capsys):
    assert raytrace_cli.main(["info", "-q"]) == 0
    out = capsys.readouterr().out
    assert "objects:" in out and "material " not in out
    assert raytrace_cli.main(["verify", "--rays", "200", "-q", "--threads", "1"]) == 0
    assert capsys.readouterr().out == ""


# -- sizes of 0 and outputs that cannot be written: errors before any work -------------------------

@pytest.mark.parametrize("key", ["width", "height", "spp"])
def test_zero_size_is_an_error_in_the_api_and_the_cli(key, tmp_path, capsys):
    for function in (raytrace.render, radiosity.render):
        with pytest.raises(ValueError, match=f"{key}=0"):
            function(shipped_scene("spheres.toml"), out=tmp_path / "a.png", **{key: 0})
    assert raytrace_cli.main(["render", "scenes/spheres.toml", "-o", str(tmp_path / "b.png"), f"--{key}", "0"]) == 2
    assert capsys.readouterr().err.strip() == f"raytrace: error: {key}=0 (--{key}): must be a whole number ≥ 1"
    assert not list(tmp_path.iterdir())


def test_an_output_without_its_writer_is_an_error_before_work(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "OpenEXR", None)  # import OpenEXR fails, as without the package
    with pytest.raises(ValueError, match="OpenEXR"):
        raytrace.render(shipped_scene("spheres.toml"), out=tmp_path / "a.exr")
    with pytest.raises(ValueError, match="OpenEXR"):
        raytrace.render(shipped_scene("spheres.toml"), out=tmp_path / "a.png", hdr=tmp_path / "a.exr")
    with pytest.raises(ValueError, match="OpenEXR"):
        radiosity.bake(shipped_scene("cornell_box_classic.toml"), tmp_path / "b.glb", preview=tmp_path / "p.exr")
    assert raytrace_cli.main(["render", "-o", str(tmp_path / "c.exr")]) == 2
    assert "needs the optional 'OpenEXR' package" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


# -- Ctrl-C ----------------------------------------------------------------------------------------

def test_ctrl_c_is_one_line_status_130_and_no_partial_file(tmp_path):
    out = tmp_path / "box.png"
    out.write_bytes(b"the previous image")
    p = subprocess.Popen([sys.executable, "-m", "raytrace.tools.cli", "render", "scenes/cornell_box.toml",
                          "--spp", "256", "-o", str(out)], cwd=ROOT, stderr=subprocess.PIPE, text=True)
    try:
        first = p.stderr.readline()          # the first progress line: the render is under way
        if first.startswith("render: 100%"):
            pytest.skip("the render finished before its first progress line")
        assert first.startswith("render: "), first
        p.send_signal(signal.SIGINT)
        t0 = time.perf_counter()
        rest = p.stderr.read()
        rc = p.wait(timeout=120)
    finally:
        if p.poll() is None:
            p.kill()
    assert rc == 130
    lines = rest.splitlines()
    assert lines[-1] == "interrupted" and all(x.startswith("render: ") for x in lines[:-1]), rest
    assert time.perf_counter() - t0 < 60   # the chunks not started are dropped
    assert out.read_bytes() == b"the previous image"
    assert [p.name for p in tmp_path.iterdir()] == ["box.png"]


# The console scripts' own code (pyproject.toml), run as pip's wrapper runs it; the child sends
# itself SIGINT when the import of warp starts, deep inside ``import raytrace``.
_SCRIPT_INTERRUPTED_IN_IMPORTS = """
import builtins, os, signal, sys
real_import = builtins.__import__
def hooked(name, *args, **kwargs):
    if name == "warp":
        builtins.__import__ = real_import
        os.kill(os.getpid(), signal.SIGINT)
    return real_import(name, *args, **kwargs)
builtins.__import__ = hooked
import warplight_entry
sys.exit(getattr(warplight_entry, sys.argv[1])())
"""


@pytest.mark.parametrize("prog", ["raytrace", "radiosity"])
def test_ctrl_c_during_imports_is_one_line_status_130(prog, tmp_path):
    done = subprocess.run([sys.executable, "-c", _SCRIPT_INTERRUPTED_IN_IMPORTS, prog, "info" if prog == "raytrace"
                           else "bake", "-o", str(tmp_path / "x.glb")], cwd=ROOT, capture_output=True, text=True,
                          timeout=120)
    assert (done.returncode, done.stderr, done.stdout) == (130, "interrupted\n", "")
    assert not list(tmp_path.iterdir())


def test_ctrl_c_at_start_is_one_line_status_130(tmp_path):
    """A real SIGINT from outside as soon as the interpreter has started (Python's own start-up,
    before any of our code, still ends in a traceback): it lands in the imports, or in the render
    after them on a fast machine."""
    # 'started' is printed as the entry point begins importing the command, inside its guard: a
    # signal sent before that lands in Python's or the wrapper's own lines, which no code can guard
    code = ("import importlib, sys, warplight_entry\n"
            "real = importlib.import_module\n"
            "def started(name):\n"
            "    print('started', flush=True)\n"
            "    return real(name)\n"
            "importlib.import_module = started\n"
            "sys.exit(warplight_entry.raytrace())\n")
    p = subprocess.Popen([sys.executable, "-c", code, "render", "-o", str(tmp_path / "x.png")], cwd=ROOT,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert p.stdout.readline() == "started\n"
        p.send_signal(signal.SIGINT)
        err = p.stderr.read()
        rc = p.wait(timeout=120)
    finally:
        if p.poll() is None:
            p.kill()
    assert (rc, err.splitlines()[-1:]) == (130, ["interrupted"]), err
    assert all(x.startswith("render: ") for x in err.splitlines()[:-1]), err
    assert not list(tmp_path.iterdir())


def test_run_guarded_turns_keyboard_interrupt_into_130(capsys):
    def command(args):
        raise KeyboardInterrupt
    assert cli_args.run_guarded("raytrace", command, argparse.Namespace()) == 130
    assert capsys.readouterr().err == "interrupted\n"


# -- progress --------------------------------------------------------------------------------------

def test_progress_shows_rate_and_time_left(monkeypatch):
    clock = iter([0.0, 4.0, 8.0])
    monkeypatch.setattr(time, "perf_counter", lambda: next(clock))
    s = io.StringIO()
    bar = Progress("render", 1000, stream=s, unit=" px")
    bar.update(250)
    bar.update(1000)
    first, last = s.getvalue().splitlines()
    assert first == "render: 25% (4.0s, 62.5 px/s, 12.0s left)"
    assert last == "render: 100% (8.0s, 125 px/s)"


# -- the radiosity pass's settings and the area lights' samples on render --------------------------

def test_render_passes_the_bake_settings_to_the_radiosity_pass(tmp_path):
    assert raytrace_cli.main(["render", shipped_scene("cornell_box_classic.toml"), "-o", str(tmp_path / "r.png"),
                              *TINY, "--gather", "0", "--effect", "radiosity=on", "--max-patch-area", "30000",
                              "--form-factors", "montecarlo", "--samples", "3", "--light-samples", "2",
                              "--stats", str(tmp_path / "s.json"), "-q"]) == 0
    r = json.loads((tmp_path / "s.json").read_text())["radiosity"]
    assert r["samples"] == 3 and r["form_factors"] == "montecarlo" and r["max_patch_area"] <= 30000


def test_plain_render_refuses_the_bake_settings(tmp_path, capsys):
    for kw in ({"samples": 2}, {"form_factors": "analytic"}, {"max_patch_area": 1.0}):
        with pytest.raises(ValueError, match="radiosity pass"):
            raytrace.render(shipped_scene("spheres.toml"), width=8, height=6, spp=1, **kw)
    assert raytrace_cli.main(["render", "scenes/spheres.toml", "-o", str(tmp_path / "a.png"), "--samples", "2"]) == 2
    assert "--samples: a setting of the radiosity pass" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_light_samples_sets_every_area_light(tmp_path):
    scene = shipped_scene("cornell_box_classic.toml")
    one, three = (raytrace.render(scene, width=8, height=6, spp=1, max_depth=0, light_samples=n).stats["rays"]["shadow"]
                  for n in (1, 3))
    assert one > 0 and 2.5 * one < three < 3.5 * one  # shadow rays: one per sample of each light
    with pytest.raises(ValueError, match="light_samples=0"):
        raytrace.render(scene, width=8, height=6, spp=1, light_samples=0)


def test_an_interrupted_terminal_bar_is_ended_before_the_message(capsys):
    class Tty(io.StringIO):
        def isatty(self):
            return True
    s = Tty()
    bar = Progress("render", 10, stream=s)
    bar.update(3)

    def command(args):
        raise KeyboardInterrupt
    assert cli_args.run_guarded("raytrace", command, argparse.Namespace()) == 130
    assert s.getvalue().endswith("\n") and s.getvalue().count("\n") == 1
    assert capsys.readouterr().err == "interrupted\n"


def test_run_guarded_puts_threads_in_force_for_the_command():
    seen = []
    assert cli_args.run_guarded("raytrace", lambda a: seen.append(parallel.worker_count()) or 0,
                                argparse.Namespace(threads=2)) == 0
    assert seen == [2]


def test_quiet_bench_prints_nothing(capsys, tmp_path):
    assert raytrace_cli.main(["bench", "--rays", "400", "--repeat", "1", "-q", "--threads", "1",
                              "--json", str(tmp_path / "b.json")]) == 0
    assert capsys.readouterr().out == "" and json.loads((tmp_path / "b.json").read_text())["threads"] == 1


@pytest.mark.parametrize("main", [raytrace_cli.main, radiosity_cli.main], ids=["raytrace", "radiosity"])
def test_study_plot_without_matplotlib_is_an_error_before_the_sweep(main, monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    assert main(["study", "--plot", str(tmp_path / "p.png"), "-q"]) == 2
    assert "--plot needs matplotlib" in capsys.readouterr().err and not list(tmp_path.iterdir())


def test_version_falls_back_to_pyproject_without_package_metadata(monkeypatch):
    from importlib import metadata

    from raytrace import version

    def missing(name):
        raise metadata.PackageNotFoundError(name)
    monkeypatch.setattr(metadata, "version", missing)
    assert version.package_version() == tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    assert version.pyproject_version(ROOT / "no-such-folder") == "unknown"
