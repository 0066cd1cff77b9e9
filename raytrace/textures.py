"""Textures: image files (pillow) and a procedural checkerboard, looked up through mesh UVs.

Material keys (``docs/scene-format.md``)::

    kd_texture = "wood.png"            # or "checker"
    ks_texture = "gloss.png"
    texture_wrap = "repeat"            # or "clamp"
    texture_scale = [4, 4]             # UVs are multiplied by this before the lookup
    checker_squares = 8                # for "checker": squares along u and v
    checker_colors = [[0.9, 0.9, 0.9], [0.1, 0.1, 0.1]]

An image's texels are sRGB-decoded to linear and multiply the material's k_d (or k_s), which
defaults to 1 when a texture is given; k_a is not textured. Quads (0..1) and UV spheres
(longitude, latitude) have generated UVs; mesh files bring theirs; other primitives have none, and
a textured material on them is an error at load. Images are filtered bilinearly, the checkerboard by nearest
texel (its squares stay sharp). UV (0, 0) is the image's bottom-left corner, as in OBJ and glTF's
flipped convention that trimesh loads.
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import warp as wp

WRAP_REPEAT = 0
WRAP_CLAMP = 1


@dataclass
class Texture:
    texels: np.ndarray   # (H, W, 3) linear
    wrap: int
    nearest: bool
    scale: np.ndarray    # (2,) UV multiplier
    name: str


def load_texture(t, key: str, base_dir: str | None, srgb: bool = True) -> Texture:
    """Read the texture named by material table ``t``'s ``key`` (a file or "checker").

    Colour textures are sRGB-decoded; data textures (height and normal maps, ``srgb=False``) are
    read as stored, 0..1.
    """
    name = t.string(key)
    wrap = {"repeat": WRAP_REPEAT, "clamp": WRAP_CLAMP}[t.string("texture_wrap", "repeat", choices=("repeat", "clamp"))]
    scale = t.vector("texture_scale", 2, [1.0, 1.0])
    if name == "checker":
        n = int(t.number("checker_squares", 8, lo=1, hi=4096, integer=True))
        cols = t.raw("checker_colors", [[0.9, 0.9, 0.9], [0.1, 0.1, 0.1]])
        if not isinstance(cols, list) or len(cols) != 2:
            t.fail("expected two colours", "checker_colors")
        a, b = (t.check_vector(c, 3, "checker_colors", lo=0.0) for c in cols)
        ij = np.add.outer(np.arange(n), np.arange(n)) % 2
        return Texture(np.where(ij[..., None] == 0, a, b), wrap, True, scale, "checker")
    path = name if os.path.isabs(name) or base_dir is None else os.path.join(base_dir, name)
    if not os.path.isfile(path):
        t.fail(f"no such file '{path}'", key)
    try:
        from PIL import Image
        c = np.asarray(Image.open(path).convert("RGB"), np.float64) / 255.0
    except Exception as e:  # a broken image is one line for the user
        t.fail(f"cannot read '{path}': {e}".splitlines()[0], key)
    lin = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4) if srgb else c
    return Texture(lin[::-1].copy(), wrap, False, scale, os.path.basename(path))  # row 0 = v = 0


@wp.struct
class TextureTable:
    texels: wp.array(dtype=wp.vec3)      # all textures, row-major, one after another
    offset: wp.array(dtype=wp.int32)
    width: wp.array(dtype=wp.int32)
    height: wp.array(dtype=wp.int32)
    wrap: wp.array(dtype=wp.int32)
    nearest: wp.array(dtype=wp.int32)
    scale: wp.array(dtype=wp.vec2)


def texture_table(textures: list[Texture], device) -> TextureTable:
    tt = TextureTable()
    if not textures:
        textures = [Texture(np.ones((1, 1, 3)), WRAP_REPEAT, True, np.ones(2), "none")]
    offs = np.cumsum([0] + [x.texels.shape[0] * x.texels.shape[1] for x in textures])[:-1]
    tt.texels = wp.array(np.concatenate([x.texels.reshape(-1, 3) for x in textures]).astype(np.float32),
                         dtype=wp.vec3, device=device)
    tt.offset = wp.array(offs.astype(np.int32), dtype=wp.int32, device=device)
    tt.width = wp.array(np.array([x.texels.shape[1] for x in textures], np.int32), dtype=wp.int32, device=device)
    tt.height = wp.array(np.array([x.texels.shape[0] for x in textures], np.int32), dtype=wp.int32, device=device)
    tt.wrap = wp.array(np.array([x.wrap for x in textures], np.int32), dtype=wp.int32, device=device)
    tt.nearest = wp.array(np.array([int(x.nearest) for x in textures], np.int32), dtype=wp.int32, device=device)
    tt.scale = wp.array(np.array([x.scale for x in textures], np.float32), dtype=wp.vec2, device=device)
    return tt


@wp.func
def _texel(tt: TextureTable, k: int, x: int, y: int) -> wp.vec3:
    w = tt.width[k]
    h = tt.height[k]
    if tt.wrap[k] == WRAP_REPEAT:
        x = ((x % w) + w) % w
        y = ((y % h) + h) % h
    else:
        x = wp.clamp(x, 0, w - 1)
        y = wp.clamp(y, 0, h - 1)
    return tt.texels[tt.offset[k] + y * w + x]


@wp.func
def sample_texture(tt: TextureTable, k: int, uv: wp.vec2) -> wp.vec3:
    """Texture k at uv (scaled by its texture_scale): bilinear, or nearest for the checkerboard."""
    s = tt.scale[k]
    x = uv[0] * s[0] * float(tt.width[k])
    y = uv[1] * s[1] * float(tt.height[k])
    if tt.nearest[k] != 0:
        return _texel(tt, k, int(wp.floor(x)), int(wp.floor(y)))
    x = x - 0.5
    y = y - 0.5
    x0 = int(wp.floor(x))
    y0 = int(wp.floor(y))
    fx = x - float(x0)
    fy = y - float(y0)
    a = (1.0 - fx) * _texel(tt, k, x0, y0) + fx * _texel(tt, k, x0 + 1, y0)
    b = (1.0 - fx) * _texel(tt, k, x0, y0 + 1) + fx * _texel(tt, k, x0 + 1, y0 + 1)
    return (1.0 - fy) * a + fy * b


@wp.func
def height_gradient(tt: TextureTable, k: int, uv: wp.vec2) -> wp.vec2:
    """(∂h/∂u, ∂h/∂v) of height map k (its red channel) by central differences of one texel."""
    s = tt.scale[k]
    du = 1.0 / (float(tt.width[k]) * s[0])
    dv = 1.0 / (float(tt.height[k]) * s[1])
    hu = sample_texture(tt, k, uv + wp.vec2(du, 0.0))[0] - sample_texture(tt, k, uv - wp.vec2(du, 0.0))[0]
    hv = sample_texture(tt, k, uv + wp.vec2(0.0, dv))[0] - sample_texture(tt, k, uv - wp.vec2(0.0, dv))[0]
    return wp.vec2(hu / (2.0 * du), hv / (2.0 * dv))
