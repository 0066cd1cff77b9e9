"""The package's version: the installed ``warplight`` distribution's, else (a checkout that was not
installed) the ``version`` in the checkout's ``pyproject.toml``."""
from __future__ import annotations

import pathlib

DISTRIBUTION = "warplight"


def package_version() -> str:
    from importlib import metadata
    try:
        return metadata.version(DISTRIBUTION)
    except metadata.PackageNotFoundError:
        return pyproject_version()


def pyproject_version(root: pathlib.Path | None = None) -> str:
    """``[project] version`` of ``root/pyproject.toml`` (the checkout's), or "unknown"."""
    import tomllib
    path = (root or pathlib.Path(__file__).resolve().parents[1]) / "pyproject.toml"
    try:
        with open(path, "rb") as fh:
            return str(tomllib.load(fh)["project"]["version"])
    except (OSError, KeyError, tomllib.TOMLDecodeError):
        return "unknown"
