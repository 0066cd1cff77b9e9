"""``raytrace merge PART... -o OUT``: put crops (``raytrace render --crop``) back together.

Each part is an image a cropped render wrote and, next to it, its ``PART.crop.json`` sidecar
(:func:`raytrace.render.split.sidecar_path`: the crop's bounds x0, y0, x1, y1, the whole image's
width and height and the exposure). The parts must share the whole size and together cover every
pixel once. The pixels are put together as they are stored, so the merge is bit-identical to the
whole render written to the same format: .npy parts (float32, exposure applied) to .npy, and PNG
parts (8-bit sRGB, tone-mapped per pixel) to .png. .npy parts may also be written to .hdr or .exr
(their values as they are). OUT is written atomically.
"""
from __future__ import annotations

import json
import os

import numpy as np
from PIL import Image

from raytrace.render.film import LDR_SUFFIXES, atomic_write, save_image
from raytrace.render.host import check_image_paths
from raytrace.render.split import sidecar_path


def read_part(path) -> tuple[np.ndarray, dict]:
    """(pixels as stored, sidecar) of a part."""
    path = os.fspath(path)
    side = sidecar_path(path)
    if not os.path.exists(side):
        raise ValueError(f"{path}: no {os.path.basename(side)} next to it (a part is what `raytrace render --crop` "
                         "writes: the image and its sidecar)")
    with open(side) as fh:
        meta = json.load(fh)
    ext = os.path.splitext(path)[1].lower()
    if ext == ".npy":
        pixels = np.load(path)
    elif ext in LDR_SUFFIXES:
        pixels = np.asarray(Image.open(path).convert("RGB"))
    else:
        raise ValueError(f"{path}: merge reads .npy and .png parts (write the crops with -o PART.npy or PART.png)")
    x0, y0, x1, y1 = meta["crop"]
    if pixels.shape[:2] != (y1 - y0, x1 - x0):
        raise ValueError(f"{path}: {pixels.shape[1]}x{pixels.shape[0]} pixels, but its sidecar says the crop "
                         f"{x0},{y0},{x1},{y1}")
    return pixels, meta


def merge(parts, out) -> dict:
    """Assemble ``parts`` into ``out``; returns a summary (size, parts, output)."""
    if not parts:
        raise ValueError("merge: no parts given")
    check_image_paths(out)
    loaded = [(p, *read_part(p)) for p in parts]
    sizes = {(m["width"], m["height"]) for _, _, m in loaded}
    kinds = {px.dtype.kind for _, px, _ in loaded}
    if len(sizes) > 1:
        raise ValueError(f"merge: the parts come from images of different sizes: {sorted(sizes)}")
    if len(kinds) > 1:
        raise ValueError("merge: mixed part formats (all .npy or all .png)")
    (w, h), = sizes
    first = loaded[0][1]
    whole = np.zeros((h, w, 3), first.dtype)
    covered = np.zeros((h, w), np.int32)
    for path, px, m in loaded:
        x0, y0, x1, y1 = m["crop"]
        whole[y0:y1, x0:x1] = px[..., :3]
        covered[y0:y1, x0:x1] += 1
    if (covered != 1).any():
        gaps, twice = int((covered == 0).sum()), int((covered > 1).sum())
        raise ValueError(f"merge: the parts do not tile the {w}x{h} image: {gaps} pixels missing, "
                         f"{twice} covered more than once")
    ext = os.path.splitext(os.fspath(out))[1].lower()
    if whole.dtype == np.uint8:
        if ext not in LDR_SUFFIXES:
            raise ValueError(f"{out}: PNG parts merge to a .png (8-bit values cannot make a linear image)")
        atomic_write(out, lambda p: Image.fromarray(whole, "RGB").save(p, format="PNG"))
    elif ext == ".npy":
        atomic_write(out, lambda p: np.save(p, whole.astype(np.float32)))
    else:
        save_image(out, whole, 0.0)  # the parts' values already carry their exposure
    return {"output": os.fspath(out), "width": w, "height": h, "parts": len(loaded)}
