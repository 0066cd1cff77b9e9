"""Reading image files: Radiance RGBE (``.hdr``) environment maps, and texture images at their full
bit depth.

:func:`read_rgbe` reads Radiance pictures as Radiance, OpenCV, stb_image and most tools write them:
run-length encoded scanlines (the 1991 "new" RLE), flat scanlines, and the older repeat-pixel
run lengths, in any of the standard orientations (``-Y H +X W`` is the usual one). It follows the
RGBE conversion of OpenCV and stb_image, ``value = mantissa · 2^(exponent − 136)`` (no half-step),
which is also the inverse :func:`raytrace.render.film.write_rgbe` truncates to; the ``EXPOSURE``
header is ignored, as they ignore it. XYZE pictures are refused.

:func:`read_image` returns a texture's texels as floats in [0, 1] keeping its precision: 16-bit PNGs
(which Pillow reduces to 8 bits for colour images) are read with ``pypng``; everything else with
Pillow.
"""
from __future__ import annotations

import os

import numpy as np

RGBE_FORMATS = (b"32-bit_rle_rgbe",)


def read_rgbe(path: str) -> np.ndarray:
    """The (H, W, 3) float32 linear radiance of the Radiance picture at ``path`` (row 0 = top)."""
    with open(path, "rb") as fh:
        data = fh.read()
    return decode_rgbe(data, os.fspath(path))


def decode_rgbe(data: bytes, name: str = "<bytes>") -> np.ndarray:
    """:func:`read_rgbe` of a file's bytes; a ValueError naming ``name`` for a malformed one."""
    try:
        (first_axis, n1), (second_axis, n2), pos = _rgbe_header(data)
        scan = _rgbe_scanlines(data, pos, n1, n2)
    except (IndexError, ValueError) as e:
        msg = str(e) if isinstance(e, ValueError) else "the pixel data is truncated"
        raise ValueError(f"{name}: not a readable Radiance .hdr picture: {msg}") from None
    if first_axis[1:] == b"Y":                  # scanlines are rows (the usual "-Y H +X W")
        img = scan
        flip_rows, flip_cols = first_axis == b"+Y", second_axis == b"-X"
    else:                                       # scanlines are columns ("+X W -Y H" and the like)
        img = scan.transpose(1, 0, 2)
        flip_rows, flip_cols = second_axis == b"+Y", first_axis == b"-X"
    if flip_rows:
        img = img[::-1]
    if flip_cols:
        img = img[:, ::-1]
    rgbe = img.astype(np.float64)
    f = np.where(img[..., 3] > 0, np.ldexp(1.0, img[..., 3].astype(np.int64) - 136), 0.0)
    return np.ascontiguousarray(rgbe[..., :3] * f[..., None], dtype=np.float32)


def _rgbe_header(data: bytes):
    """((axis, count) of the scanline axis, (axis, count) along a scanline, offset of the pixels)."""
    if not data.startswith(b"#?"):
        raise ValueError("no '#?RADIANCE' signature")
    end = data.find(b"\n\n")
    if end < 0:
        raise ValueError("no end of header")
    for line in data[:end].split(b"\n")[1:]:
        if line.startswith(b"FORMAT="):
            fmt = line[len(b"FORMAT="):].strip()
            if fmt not in RGBE_FORMATS:
                raise ValueError(f"FORMAT={fmt.decode(errors='replace')} (only 32-bit_rle_rgbe is read)")
    nl = data.find(b"\n", end + 2)
    if nl < 0:
        raise ValueError("no resolution line")
    tokens = data[end + 2:nl].split()
    axes = {b"-Y", b"+Y", b"-X", b"+X"}
    if len(tokens) != 4 or tokens[0] not in axes or tokens[2] not in axes or tokens[0][1:] == tokens[2][1:] \
            or not tokens[1].isdigit() or not tokens[3].isdigit():
        raise ValueError(f"bad resolution line {data[end + 2:nl][:40]!r}")
    n1, n2 = int(tokens[1]), int(tokens[3])
    if n1 < 1 or n2 < 1:
        raise ValueError("empty picture")
    return (tokens[0], n1), (tokens[2], n2), nl + 1


def _rgbe_scanlines(data: bytes, pos: int, lines: int, length: int) -> np.ndarray:
    """(lines, length, 4) uint8 RGBE from ``pos``: each scanline RLE or flat, as its first bytes say."""
    out = np.empty((lines, length, 4), np.uint8)
    buf = np.frombuffer(data, np.uint8)
    for y in range(lines):
        if 8 <= length <= 0x7FFF and pos + 4 <= len(data) and data[pos] == 2 and data[pos + 1] == 2 \
                and (data[pos + 2] << 8 | data[pos + 3]) == length:
            pos = _rle_scanline(data, buf, pos + 4, out[y], length)
        else:
            pos = _flat_scanline(buf, pos, out[y], length)
    return out


def _rle_scanline(data: bytes, buf: np.ndarray, pos: int, row: np.ndarray, length: int) -> int:
    """One "new" RLE scanline: each of R, G, B, E in turn as runs (count > 128: one byte repeated
    count − 128 times) and literals (count ≤ 128 bytes as they are)."""
    for c in range(4):
        x = 0
        while x < length:
            count = data[pos]
            if count > 128:
                count -= 128
                if x + count > length:
                    raise ValueError("a run overflows its scanline")
                row[x:x + count, c] = data[pos + 1]
                pos += 2
            else:
                if count == 0 or x + count > length:
                    raise ValueError("a bad literal count in a scanline")
                if pos + 1 + count > len(data):
                    raise IndexError
                row[x:x + count, c] = buf[pos + 1:pos + 1 + count]
                pos += 1 + count
            x += count
    return pos


def _flat_scanline(buf: np.ndarray, pos: int, row: np.ndarray, length: int) -> int:
    """One scanline of 4-byte pixels, where a pixel (1, 1, 1, n) repeats the one before it
    n·256^k times (k: how many such pixels came right before: the old run-length encoding)."""
    if pos + 4 * length > len(buf):
        raise IndexError
    px = buf[pos:pos + 4 * length].reshape(length, 4)
    if not ((px[:, 0] == 1) & (px[:, 1] == 1) & (px[:, 2] == 1)).any():
        row[:] = px
        return pos + 4 * length
    x, shift = 0, 0
    while x < length:
        if pos + 4 > len(buf):
            raise IndexError
        p = buf[pos:pos + 4]
        pos += 4
        if p[0] == 1 and p[1] == 1 and p[2] == 1:
            if x == 0:
                raise ValueError("a repeat before the first pixel of a scanline")
            count = int(p[3]) << shift
            if x + count > length:
                raise ValueError("a run overflows its scanline")
            row[x:x + count] = row[x - 1]
            x += count
            shift += 8
        else:
            row[x] = p
            x += 1
            shift = 0
    return pos


def png_bit_depth(path: str) -> int | None:
    """The bit depth in a PNG's header (1, 2, 4, 8 or 16), or None when ``path`` is not a PNG."""
    with open(path, "rb") as fh:
        head = fh.read(26)
    if len(head) < 26 or head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        return None
    return head[24]


def read_image(path: str) -> np.ndarray:
    """An image file's colour as (H, W, 3) float64 in [0, 1] (row 0 = top; grey spread to RGB;
    alpha dropped), at the file's own precision: 16-bit PNGs keep their 16 bits."""
    if png_bit_depth(path) == 16:
        import png  # pypng: Pillow reduces 16-bit colour PNGs to 8 bits
        width, height, rows, info = png.Reader(filename=path).asDirect()
        planes = info["planes"]
        a = np.vstack([np.asarray(r, np.uint16) for r in rows]).reshape(height, width, planes)
        colour = a[..., :3] if planes >= 3 else np.repeat(a[..., :1], 3, axis=2)
        return colour.astype(np.float64) / float(2 ** info["bitdepth"] - 1)  # sBIT may rescale
    from PIL import Image
    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"), np.float64) / 255.0
