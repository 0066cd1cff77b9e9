"""Fuzzing the command line: bad values of every numeric flag, bad paths, and Ctrl-C at random moments.

The clean-rejection rule (docs/robustness.md) for ``raytrace render``, ``raytrace info`` and
``radiosity bake``: a value outside a flag's range (NaN, ±inf, huge, negative, zero, the wrong
type) or a path that cannot be read or written is refused with status 2 and one line on stderr,
before any work and with nothing written; a value inside it is accepted. Ctrl-C (a real SIGINT)
at any moment of a run gives status 130 and the one line ``interrupted``, and either the
previous output files all untouched or (when the run had finished) all new, and no temporary file.

Everything runs in this process through each command's ``main()`` (a process start costs seconds).
Accepted render and bake cases stop where the work would start (the kernel load of the render,
the BVH of the bake) so that a huge but valid ``--spp`` costs nothing. Fixed seed; the case count
is a third of ``--fuzz-cases`` (``pytest tests/tools/test_fuzz_cli.py --fuzz-cases 5000``).
"""
from __future__ import annotations

import os
import pathlib
import random
import signal
import threading
import time

import pytest

from radiosity import pipeline
from radiosity.tools import cli as radiosity_cli
from raytrace.render import pass_setup
from raytrace.scene.model import shipped_scene
from raytrace.tools import cli as raytrace_cli

SEED = 20261216
SCENE = shipped_scene("cornell_box_classic.toml")   # 32 triangles: the BVH takes milliseconds
F32 = 3.4028234663852886e38
INT = 2 ** 31 - 1
I, R = int, float

#: each numeric flag's range, as documented (docs/cli.md): (type, lo, hi, lo excluded, refused
#: within the range when over this machine's memory budget); None: refused whatever the value
RANGES = {
    "render": {"--width": (I, 1, 32768, 0, 0), "--height": (I, 1, 32768, 0, 0), "--spp": (I, 1, 32768, 0, 0),
               "--max-depth": (I, 0, 32768, 0, 0), "--cutoff": (R, 0, 1, 0, 0), "--exposure": (R, -64, 64, 0, 0),
               "--seed": (I, -INT, INT, 0, 0), "--gather": (I, 0, 32768, 0, 0), "--light-samples": (I, 1, 4096, 0, 0),
               "--threads": (I, 1, 1024, 0, 0), "--time-budget": (R, 0, F32, 1, 0), "--target-error": (R, 0, F32, 1, 0),
               "--tile": (I, 1, 32768, 0, 0),
               "--max-patch-area": None, "--samples": None},   # the radiosity pass's, which this render lacks
    "info": {"--spp": (I, 1, 32768, 0, 0), "--max-depth": (I, 0, 32768, 0, 0)},
    "bake": {"--max-patch-area": (R, 0, F32, 1, 1), "--samples": (I, 1, INT, 0, 1), "--tol": (R, 0, 1, 1, 0),
             "--max-iters": (I, 1, INT, 0, 0), "--exposure": (R, -64, 64, 0, 0), "--preview-size": (I, 1, INT, 0, 1),
             "--seed": (I, -INT, INT, 0, 0), "--threads": (I, 1, 1024, 0, 0), "--time-budget": (R, 0, F32, 1, 0),
             "--target-error": (R, 0, F32, 1, 0)},
}
VALUES = ["nan", "inf", "-inf", "1e308", "-1e308", "1e39", "99999999999999999999", "2147483648", "-1", "0", "-0",
          "-0.5", "0.5", "1.5", "2", "7", "abc", "", "0x10", "1e-300", "32768", "4096", "1e-3", "3.4e38"]


class Accepted(Exception):
    """Raised where an accepted case's work would start."""


def _stop(*a, **k):
    raise Accepted


def expected(command: str, flag: str, text: str) -> str:
    """What the documented range says of ``flag`` = ``text``: "reject", "accept" or "either"
    (inside the range but maybe over this machine's memory budget)."""
    spec = RANGES[command][flag]
    if spec is None:
        return "reject"
    kind, lo, hi, lo_open, budget = spec
    try:
        v = kind(text)
    except ValueError:
        return "reject"
    if not abs(v) <= F32 or v < lo or v > hi or (lo_open and v == lo):
        return "reject"
    return "either" if budget else "accept"


def base_argv(command: str, d: pathlib.Path) -> list[str]:
    if command == "render":
        return ["render", SCENE, "-o", str(d / "r.png"), "--width", "8", "--height", "6", "--spp", "1", "-q"]
    if command == "info":
        return ["info", SCENE, "--explain", "-q"]
    return ["bake", SCENE, "-o", str(d / "b.glb"), "--max-patch-area", "40000", "-q"]


def _main(command):
    return radiosity_cli.main if command == "bake" else raytrace_cli.main


def run_case(command, argv, d, capsys):
    """(status: an exit status or "accepted", stdout, stderr, files made in ``d``)."""
    before = set(os.listdir(d))
    try:
        rc = _main(command)(argv)
    except Accepted:
        rc = "accepted"
    except SystemExit as e:   # argparse
        rc = e.code
    except Exception as e:  # noqa: BLE001 - the rule under test: a traceback for the user
        rc = f"{type(e).__name__}: {str(e)[:200]}"
    out, err = capsys.readouterr()
    return rc, out, err, sorted(set(os.listdir(d)) - before)


def rejected_cleanly(rc, out, err, new) -> bool:
    return rc == 2 and err.count("\n") == 1 and err.strip() != "" and not new and out == ""


def _stubbed(monkeypatch):
    monkeypatch.setattr(pass_setup, "load_kernel", _stop)   # the render's work starts here
    monkeypatch.setattr(pipeline, "Accel", _stop)           # the bake's (after its budgets)


def value_cases(n: int, seed: int = SEED):
    rng = random.Random(seed)
    for _ in range(n):
        command = rng.choice(("render", "render", "info", "bake", "bake"))
        flags = sorted(RANGES[command])
        picks = [(flag, rng.choice(VALUES)) for flag in rng.sample(flags, rng.choice((1, 1, 1, 2)))]
        yield command, picks


def test_fuzzed_flag_values_are_accepted_or_cleanly_rejected(tmp_path, monkeypatch, capsys, request, report):
    _stubbed(monkeypatch)
    monkeypatch.chdir(tmp_path)
    n = max(50, request.config.getoption("--fuzz-cases") // 3)
    counts, bad = {}, []
    for command, picks in value_cases(n):
        want = [expected(command, f, v) for f, v in picks]
        want = "reject" if "reject" in want else "either" if "either" in want else "accept"
        argv = base_argv(command, tmp_path) + [f"{f}={v}" for f, v in picks]
        rc, out, err, new = run_case(command, argv, tmp_path, capsys)
        accepted = rc == ("accepted" if command != "info" else 0) and "error" not in err
        clean = rejected_cleanly(rc, out, err, new)
        ok = clean if want == "reject" else accepted if want == "accept" else (accepted or clean and "limit" in err)
        kind = f"{want}ed: " + ("rejected" if clean else "accepted" if accepted else f"status {rc}")
        counts[kind] = counts.get(kind, 0) + 1
        if not ok:
            bad.append(f"{command} {picks}: status {rc}, stderr {err[-300:]!r}, new files {new}")
    report(f"CLI fuzz: {n} cases: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    assert not bad, bad[:8]
    assert counts.get("rejected: rejected", 0) > n // 4 and counts.get("accepted: accepted", 0) > n // 10


def path_cases(d: pathlib.Path):
    """(command, extra or replaced arguments, accepted?) for outputs and scenes that cannot work."""
    f, folder = str(d / "file"), str(d / "folder")
    render = [(["-o", str(d / "x.bmp")], 0), (["-o", str(d / "x")], 0), (["-o", folder], 0),
              (["-o", f + "/x.png"], 0), (["--hdr", str(d / "x.txt")], 0), (["--hdr", str(d / "r.png")], 0),
              (["--stats", folder], 0), (["--stats", f + "/s.json"], 0), (["--crop", "a,b"], 0),
              (["--crop", "0,0,9,6"], 0), (["--frames", "x"], 0), (["--frames", "3:1"], 0),
              (["--camera", "5"], 0), (["--effect", "shadows=maybe"], 0), (["--device", "tpu"], 0),
              (["-o", str(d / "x.PNG")], 1)]
    bake = [(["-o", str(d / "b.obj")], 0), (["-o", folder], 0), (["-o", f + "/b.glb"], 0),
            (["--preview", str(d / "p.bmp")], 0), (["--preview", folder], 0), (["--stats", str(d / "b.glb")], 0),
            (["--stats", str(d / "b.npz")], 0), (["--solver", "magic"], 0), (["--preview", str(d / "p.png")], 1)]
    for extra, ok in render:
        yield "render", extra, ok
    for extra, ok in bake:
        yield "bake", extra, ok
    for command in ("render", "info", "bake"):
        for scene in (str(d / "missing.toml"), f, folder, str(d / "garbage.toml"), str(d / "scene.txt")):
            yield command, ["SCENE", scene], 0


def test_bad_paths_are_cleanly_rejected(tmp_path, monkeypatch, capsys):
    _stubbed(monkeypatch)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "file").write_text("")
    (tmp_path / "folder").mkdir()
    (tmp_path / "garbage.toml").write_bytes(bytes(range(256)))
    (tmp_path / "scene.txt").write_text("[camera]\n")
    bad = []
    for command, extra, ok in path_cases(tmp_path):
        argv = base_argv(command, tmp_path)
        if extra[0] == "SCENE":
            argv[1] = extra[1]
        else:
            argv += extra
        rc, out, err, new = run_case(command, argv, tmp_path, capsys)
        if not (rc == "accepted" and "error" not in err if ok else rejected_cleanly(rc, out, err, new)):
            bad.append(f"{command} {extra}: status {rc}, stderr {err[-300:]!r}, new files {new}")
    assert not bad, bad


# -- Ctrl-C ------------------------------------------------------------------------------------------

def interrupted(main, argv, delay: float):
    """``main(argv)`` with a real SIGINT sent to this process ``delay`` seconds in (none once it has
    returned); (status or "escaped" when KeyboardInterrupt got out of main, seconds taken)."""
    armed = threading.Event()
    armed.set()

    def on_sigint(signum, frame):
        if armed.is_set():
            raise KeyboardInterrupt
    previous = signal.signal(signal.SIGINT, on_sigint)
    timer = threading.Timer(delay, os.kill, (os.getpid(), signal.SIGINT))
    t0 = time.perf_counter()
    try:
        timer.start()   # within the try: a SIGINT at once must not reach pytest
        rc = main(argv)
    except KeyboardInterrupt:
        rc = "escaped"
    finally:
        armed.clear()
        timer.cancel()
        timer.join()
        signal.signal(signal.SIGINT, previous)
    return rc, time.perf_counter() - t0


RUNS = {
    "render": (raytrace_cli.main, ["render", shipped_scene("cornell_box.toml"), "--width", "48", "--height", "36",
                                   "--spp", "4", "-q"], {"-o": "r.png", "--hdr": "r.hdr", "--stats": "r.json"}),
    "bake": (radiosity_cli.main, ["bake", SCENE, "--max-patch-area", "4000", "--preview-size", "32", "-q"],
             {"-o": "b.glb", "--preview": "p.png", "--stats": "b.json"}),
}


@pytest.mark.parametrize("command", sorted(RUNS))
def test_ctrl_c_at_random_moments(tmp_path, capsys, command, report):
    main, argv, outputs = RUNS[command]
    files = {flag: tmp_path / name for flag, name in outputs.items()}
    argv = argv + [x for flag, p in files.items() for x in (flag, str(p))]
    names = sorted([p.name for p in files.values()] + (["b.npz"] if command == "bake" else []))
    assert main(argv) == 0 and sorted(os.listdir(tmp_path)) == names   # warm, and how long a run takes
    t0 = time.perf_counter()
    assert main(argv) == 0
    duration = time.perf_counter() - t0
    capsys.readouterr()
    rng = random.Random(SEED + len(command))
    outcomes = []
    for i in range(6):
        previous = {}
        for name in names:
            (tmp_path / name).write_bytes(f"previous {i} {name}".encode())
            previous[name] = (tmp_path / name).read_bytes()
        delay = rng.uniform(0.0, 1.1 * duration) if i else 0.3 * duration   # the first surely within the run
        rc, took = interrupted(main, argv, delay)
        err = capsys.readouterr().err
        now = {name: (tmp_path / name).read_bytes() for name in names}
        assert sorted(os.listdir(tmp_path)) == names, f"a temporary or partial file after SIGINT at {delay:.2f} s"
        fresh = all(now[n] != previous[n] for n in names)
        # "escaped": the signal came just before or after main's guard (a window of a few bytecodes)
        assert rc in (130, 0, "escaped"), (rc, err)
        if rc == 130:
            assert err == "interrupted\n", err
            assert took < delay + 2.0, f"SIGINT at {delay:.2f} s stopped the run only after {took:.2f} s"
        # every output as it was, or every one new (the renames hold Ctrl-C back until all are done)
        assert now == previous or fresh, f"SIGINT at {delay:.2f} s changed only some outputs"
        assert rc != 0 or fresh
        outcomes.append(rc)
    report(f"Ctrl-C {command}: {len(outcomes)} runs of {duration:.2f} s, SIGINT at random: "
           f"{outcomes.count(130)} interrupted (130), {len(outcomes) - outcomes.count(130)} finished first")
    assert 130 in outcomes
