"""What ``pip install .`` ships: every package of the source tree, and the data the code reads."""
import pathlib
import tomllib

ROOT = pathlib.Path(__file__).resolve().parents[2]


def _setuptools():
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]


def test_every_package_in_the_tree_is_listed():
    tree = {".".join(p.parent.relative_to(ROOT).parts) for pkg in ("raytrace", "radiosity")
            for p in (ROOT / pkg).rglob("__init__.py")}
    listed = set(_setuptools()["packages"])
    assert tree - listed == set(), "packages missing from pyproject.toml: " + ", ".join(sorted(tree - listed))


def test_package_data_patterns_match_the_files_the_code_reads():
    data = _setuptools()["package-data"]
    for pkg, must in (("raytrace", "data/cost_models.json"),
                      ("radiosity", "data/reference/cornell_box_classic_path_96.npz"),
                      ("radiosity", "viewer/static/vendor/three/build/three.module.js")):
        assert any(ROOT / pkg / must in set((ROOT / pkg).glob(pattern)) for pattern in data[pkg]), (pkg, must)
