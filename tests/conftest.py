"""Shared test helpers: small scenes as dicts, device parametrisation, and a printed report."""
import numpy as np
import pytest

REPORT: list[str] = []


def pytest_terminal_summary(terminalreporter):
    if REPORT:
        terminalreporter.section("warplight cross-check counts")
        for line in REPORT:
            terminalreporter.write_line(line)


@pytest.fixture
def report():
    return REPORT.append


def _cuda_available():
    import raytrace  # noqa: F401  (quiet Warp)
    import warp as wp
    from raytrace.accel.accel import init_warp
    init_warp()  # without Warp's no-CUDA-driver warning
    return wp.is_cuda_available()


DEVICES = ["cpu", pytest.param("cuda", marks=pytest.mark.skipif("not config._cuda", reason="no CUDA device"))]


def pytest_configure(config):
    config._cuda = _cuda_available()


def mesh_scene(vertices, faces, camera=None, **extra):
    """A one-object scene dict around an inline triangle mesh."""
    d = {
        "camera": camera or {"position": [0, 0, 10], "look_at": [0, 0, 0]},
        "materials": {"m": {"kd": 0.5}},
        "objects": [{"name": "mesh", "type": "mesh", "material": "m",
                     "vertices": np.asarray(vertices, float).tolist(), "faces": np.asarray(faces, int).tolist()}],
    }
    d.update(extra)
    return d


def pixel_camera(z=5.0, view=1e-3):
    """An orthographic camera on the +z axis looking at the origin through a tiny view."""
    return {"type": "orthographic", "position": [0, 0, z], "look_at": [0, 0, 0], "up": [0, 1, 0], "view_height": view}


# --- the Khronos glTF-Validator (npm gltf-validator, installed by .ci/run into tests/.node) ---------
import json as _json  # noqa: E402
import pathlib as _pathlib  # noqa: E402
import shutil as _shutil  # noqa: E402
import subprocess as _subprocess  # noqa: E402

TESTS = _pathlib.Path(__file__).resolve().parent
VALIDATOR_SCRIPT = TESTS / "gltf_validate.cjs"
VALIDATOR_MODULE = TESTS / ".node" / "node_modules" / "gltf-validator"


def gltf_report(path) -> dict:
    """The glTF-Validator's report on ``path`` (a dict: ``issues.numErrors``, ``numWarnings``,
    ``messages``, ``info``). A missing Node or validator is a failure, never a skip: .ci/run
    installs both (``npm install --prefix tests/.node gltf-validator``)."""
    node = _shutil.which("node")
    assert node, "node is not installed (.ci/run installs it; the glTF tests need it)"
    assert VALIDATOR_MODULE.is_dir(), (f"{VALIDATOR_MODULE} is missing: run "
                                       "`npm install --prefix tests/.node gltf-validator` (.ci/run does)")
    r = _subprocess.run([node, str(VALIDATOR_SCRIPT), str(path)], capture_output=True, text=True, timeout=120)
    assert r.returncode in (0, 1), f"glTF-Validator failed on {path}: {r.stderr.strip()}"
    return _json.loads(r.stdout)


def assert_valid_gltf(path) -> dict:
    """Validate ``path``: 0 errors and 0 warnings (infos and hints are allowed); returns the report."""
    rep = gltf_report(path)
    issues = rep["issues"]
    bad = [m for m in issues["messages"] if m["severity"] <= 1]
    assert issues["numErrors"] == 0 and issues["numWarnings"] == 0, f"{path}: {_json.dumps(bad, indent=1)}"
    return rep


@pytest.fixture(scope="session")
def valid_gltf():
    """``valid_gltf(path)``: assert the glTF-Validator finds 0 errors and 0 warnings in ``path``."""
    return assert_valid_gltf


def pytest_addoption(parser):
    parser.addoption("--fuzz-cases", type=int, default=500,
                     help="cases of the scene fuzz test (tests/scene/test_fuzz.py); the CLI fuzz test "
                          "(tests/tools/test_fuzz_cli.py) runs a third as many")
