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
    wp.init()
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


def pytest_addoption(parser):
    parser.addoption("--fuzz-cases", type=int, default=500,
                     help="cases of the scene fuzz test (tests/scene/test_fuzz.py)")
