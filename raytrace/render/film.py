"""From linear radiance to files: exposure, tone mapping, sRGB encoding and atomic writes.

Display mapping (8-bit PNG): ``x · 2**exposure`` → clamp to [0, 1] → sRGB OETF → round(255·s).
A render clamps each sample before the pixel's average (``RenderResult.display``, made by the
kernel at the render's exposure), so a pixel a quarter covered by a lamp of radiance 14 shows a
quarter white, not white; an image without it (or written at another exposure) clamps the mean.
HDR outputs keep linear radiance (scaled by ``2**exposure``): ``.npy`` (float32 array
(H, W, 3)), ``.hdr`` (Radiance RGBE), or ``.exr`` when the optional ``OpenEXR`` package is present.
Every file is written to a temporary file beside the target and renamed over it, so an interrupted
run never leaves a broken image; the files of one result are renamed together (:class:`OutputBatch`).
"""
from __future__ import annotations

import contextlib
import contextvars
import json
import os
import signal
import tempfile
import threading
import uuid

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
    """Call ``write(tmp_path)`` then rename the temporary file onto ``path``; inside an
    :class:`OutputBatch` the rename waits for the batch's end."""
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    batch = _batch.get()
    tmp = None
    try:
        if batch is not None:
            tmp = batch.reserve(path)
        else:
            fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=os.path.splitext(path)[1], dir=folder)
            os.close(fd)
        write(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the file the usual mode
        if batch is None:
            os.replace(tmp, path)
    except BaseException:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)
        raise


#: the :class:`OutputBatch` in force in this context, None outside one
_batch: contextvars.ContextVar["OutputBatch | None"] = contextvars.ContextVar("warplight_output_batch", default=None)


class OutputBatch:
    """The files of one result (image, HDR, stats; bake, ``.npz``, preview, stats), all or none.

    Within ``with OutputBatch() as batch:``, :func:`atomic_write` (so every writer here) writes
    each file to a temporary file beside its target, ``.tmp-TOKEN-NAME`` (files of one stem keep
    one stem: a mesh and the ``.npz`` beside it), and renames nothing. Leaving the block normally
    renames every temporary file onto its target, once all are written; leaving it by an error
    (Ctrl-C included) deletes them, so a failure leaves no new file, no temporary file, and the
    previous files untouched. :meth:`path` (:func:`written_path`) says where a file of the batch is
    until then. A batch opened within another is the outer one.
    """

    def __init__(self):
        self.token = uuid.uuid4().hex[:12]
        self.staged: dict[str, str] = {}   # target → its temporary file

    def reserve(self, path: str) -> str:
        """The temporary file for ``path`` (created empty; a second write of ``path`` replaces it)."""
        path = os.path.abspath(os.fspath(path))
        tmp = os.path.join(os.path.dirname(path), f".tmp-{self.token}-{os.path.basename(path)}")
        self.staged[path] = tmp   # first: the batch removes it whatever happens next
        with open(tmp, "wb"):
            pass
        return tmp

    def path(self, path) -> str:
        """Where ``path`` is now: its temporary file if the batch wrote it, else ``path``."""
        return self.staged.get(os.path.abspath(os.fspath(path)), os.fspath(path))

    def __enter__(self):
        self.outer = _batch.get()
        if self.outer is not None:   # within another batch: its files are the outer batch's
            return self.outer
        self._reset = _batch.set(self)
        return self

    def __exit__(self, kind, error, tb):
        if self.outer is not None:
            return False
        _batch.reset(self._reset)
        try:
            if kind is None:
                with _signals_held():   # Ctrl-C waits for the renames: all of them or none
                    for path, tmp in self.staged.items():
                        os.replace(tmp, path)
        finally:
            for tmp in self.staged.values():
                if os.path.exists(tmp):
                    os.unlink(tmp)
        return False


@contextlib.contextmanager
def _signals_held():
    """SIGINT and SIGTERM held back within the block (on the main thread, where Python handles
    them); one that came meanwhile is delivered after it."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    held = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, held)


def written_path(path) -> str:
    """Where the file written to ``path`` is now: its temporary file within an :class:`OutputBatch`
    that wrote it, else ``path``."""
    batch = _batch.get()
    return os.fspath(path) if batch is None else batch.path(path)


def check_output_paths(*paths) -> None:
    """A ValueError, before any work, for an output that could not be written: a path given twice,
    a path that is a folder, a folder that cannot be made, or one that is not writable (tried with
    a file made and removed at once)."""
    seen = {}
    for target in filter(None, paths):
        target = os.fspath(target)
        full = os.path.abspath(target)
        if full in seen:
            raise ValueError(f"{target}: given as two outputs ({seen[full]} and {target})")
        seen[full] = target
        if os.path.isdir(full):
            raise ValueError(f"{target}: is a folder, not a file")
        folder = os.path.dirname(full)
        existing = folder
        while not os.path.exists(existing):
            existing = os.path.dirname(existing)
        if not os.path.isdir(existing):
            raise ValueError(f"{target}: cannot make its folder: {existing} is a file")
        try:
            if existing == folder:
                with _signals_held():   # a Ctrl-C between making and removing it would leave it
                    fd, probe = tempfile.mkstemp(prefix=".tmp-", dir=folder)
                    os.close(fd)
                    os.unlink(probe)
            elif not os.access(existing, os.W_OK | os.X_OK):
                raise PermissionError(f"{existing} is not writable")
        except OSError as e:
            raise ValueError(f"{target}: cannot write there ({e.strerror or e})") from None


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
