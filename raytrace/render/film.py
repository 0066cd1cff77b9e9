"""From linear radiance to files: exposure, tone mapping, sRGB encoding and atomic writes.

Display mapping (8-bit PNG): ``x · 2**exposure`` → clamp to [0, 1] → sRGB OETF → round(255·s).
A render clamps each sample before the pixel's average (``RenderResult.display``, made by the
kernel at the render's exposure), so a pixel a quarter covered by a lamp of radiance 14 shows a
quarter white, not white; an image without it (or written at another exposure) clamps the mean.
HDR outputs keep linear radiance (scaled by ``2**exposure``): ``.npy`` (float32 array
(H, W, 3)), ``.hdr`` (Radiance RGBE), or ``.exr`` when the optional ``OpenEXR`` package is present.
Every file is written to a temporary file beside the target and renamed over it, so an interrupted
run never leaves a broken image.
"""
from __future__ import annotations

import json
import os
import tempfile

import numpy as np
from PIL import Image

from raytrace.numerics import srgb_encode

HDR_SUFFIXES = (".npy", ".hdr", ".exr")
LDR_SUFFIXES = (".png",)


def to_8bit(image: np.ndarray, exposure: float = 0.0, display: np.ndarray | None = None) -> np.ndarray:
    """(H, W, 3) linear radiance → uint8 sRGB, with ``exposure`` in stops; ``display``, when given,
    is the per-sample clamped mean at that exposure (in [0, 1]) and is encoded instead."""
    if display is not None:
        x = np.clip(np.nan_to_num(np.asarray(display, np.float64)), 0.0, 1.0)
        return np.round(srgb_encode(x) * 255.0).astype(np.uint8)
    x = np.nan_to_num(np.asarray(image, np.float64) * 2.0 ** exposure, nan=0.0, posinf=1.0, neginf=0.0)
    return np.round(srgb_encode(x) * 255.0).astype(np.uint8)


def atomic_write(path: str, write):
    """Call ``write(tmp_path)`` then rename the temporary file onto ``path``."""
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    suffix = os.path.splitext(path)[1]
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=suffix, dir=folder)
    os.close(fd)
    try:
        write(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the file the usual mode
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_json(path: str, data, default=float):
    """Write ``data`` as indented JSON, atomically (stats files, benchmark results)."""

    def write(p):
        with open(p, "w") as fh:
            json.dump(data, fh, indent=2, default=default)
    atomic_write(path, write)


def save_image(path: str, image: np.ndarray, exposure: float = 0.0, display: np.ndarray | None = None):
    """Write ``image`` (H, W, 3 linear radiance) as PNG (display-mapped; ``display``: see
    :func:`to_8bit`) or an HDR format (linear, ``display`` unused)."""
    ext = os.path.splitext(os.fspath(path))[1].lower()
    if ext in LDR_SUFFIXES:
        atomic_write(path, lambda p: Image.fromarray(to_8bit(image, exposure, display), "RGB").save(p, format="PNG"))
    elif ext == ".npy":
        atomic_write(path, lambda p: np.save(p, (image * 2.0 ** exposure).astype(np.float32)))
    elif ext == ".hdr":
        atomic_write(path, lambda p: write_rgbe(p, image * 2.0 ** exposure))
    elif ext == ".exr":
        atomic_write(path, lambda p: _write_exr(p, image * 2.0 ** exposure))
    else:
        raise ValueError(f"{path}: unsupported image type '{ext}' (use .png, .npy, .hdr or .exr)")


def write_rgbe(path: str, image: np.ndarray):
    """Radiance .hdr (RGBE, flat scanlines) of a linear (H, W, 3) image."""
    img = np.nan_to_num(np.maximum(np.asarray(image, np.float64), 0.0))
    h, w, _ = img.shape
    m = img.max(axis=2)
    mant, expo = np.frexp(m)
    scale = np.where(m > 1e-32, mant * 256.0 / np.where(m > 1e-32, m, 1.0), 0.0)
    rgbe = np.zeros((h, w, 4), np.uint8)
    rgbe[..., :3] = np.clip(img * scale[..., None], 0, 255).astype(np.uint8)
    rgbe[..., 3] = np.where(m > 1e-32, expo + 128, 0).astype(np.uint8)
    with open(path, "wb") as fh:
        fh.write(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n")
        fh.write(f"-Y {h} +X {w}\n".encode())
        fh.write(rgbe.tobytes())


def missing_writer(ext: str) -> str | None:
    """Why an image of type ``ext`` cannot be written here (its optional package is missing), or None."""
    if ext.lower() == ".exr":
        try:
            import OpenEXR  # noqa: F401  (optional)
        except ImportError:
            return ".exr output needs the optional 'OpenEXR' package (pip install OpenEXR); use .hdr or .npy"
    return None


def _write_exr(path: str, image: np.ndarray):
    why = missing_writer(".exr")
    if why:
        raise ValueError(why)
    import OpenEXR
    img = np.ascontiguousarray(image, np.float32)
    channels = {"RGB": img}
    with OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}, channels) as f:
        f.write(path)
