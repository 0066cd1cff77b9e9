"""Textures: image files (pillow) and a procedural checkerboard, looked up through mesh UVs.

Material keys (``docs/scene-format.md``)::

    kd_texture = "wood.png"            # or "checker"
    ks_texture = "gloss.png"
    kr_texture = "coat.png"            # reflectance: multiplies k_r
    texture_wrap = "repeat"            # or "clamp"
    texture_scale = [4, 4]             # UVs are multiplied by this before the lookup
    texture_rotation = 90              # degrees: the image turns counter-clockwise on the surface
    texture_offset = [0.5, 0]          # added last, in texture repeats: the image moves by −offset
    checker_squares = 8                # for "checker": squares along u and v
    checker_colors = [[0.9, 0.9, 0.9], [0.1, 0.1, 0.1]]
    texture_filter = "trilinear"       # nearest | bilinear | trilinear | anisotropic

An image's texels are sRGB-decoded to linear and multiply the material's k_d (or k_s, k_r), which
defaults to 1 when a texture is given; k_a, when not given, is the textured k_d at the hit (a given
k_a is not textured). Every primitive has generated UVs (raytrace/scene/primitives.py); mesh files
bring theirs, and a textured material on a mesh without them is an error at load. Images are
filtered bilinearly, the checkerboard by nearest texel (its squares stay sharp), unless the
material's ``texture_filter`` says otherwise: "trilinear" and "anisotropic" read mip-maps built
here at load (:func:`mip_levels`) over the footprint of the ray's cone at the hit
(``raytrace.render.texture_sampling``). UV (0, 0) is the image's bottom-left corner, as in OBJ and glTF's
flipped convention that trimesh loads.

The lookup coordinates are uv' = R(−rotation)·(scale ⊙ uv) + offset (:attr:`Texture.uv_affine`, the
one place the UV transform is made; the kernels and :func:`sample` apply it alike).
"""
from __future__ import annotations

import os
import warnings
from dataclasses import dataclass, field

import numpy as np
from PIL import Image

from raytrace import limits
from raytrace.numerics import srgb_decode
from raytrace.scene.image_files import read_image

WRAP_REPEAT = 0
WRAP_CLAMP = 1

#: ``texture_filter`` → the kernels' code (``FILTER_DEFAULT``: nearest for the checkerboard, else bilinear)
FILTERS = {"nearest": 0, "bilinear": 1, "trilinear": 2, "anisotropic": 3}
FILTER_NEAREST, FILTER_BILINEAR, FILTER_TRILINEAR, FILTER_ANISOTROPIC = 0, 1, 2, 3
FILTER_DEFAULT = -1


@dataclass
class Texture:
    texels: np.ndarray   # (H, W, 3) linear
    wrap: int
    nearest: bool
    scale: np.ndarray    # (2,) UV multiplier
    name: str
    offset: np.ndarray = field(default_factory=lambda: np.zeros(2))   # added after scale and rotation
    rotation: float = 0.0    # degrees, counter-clockwise as the image appears on the surface
    filter: int = FILTER_DEFAULT   # FILTERS code, set from the material's texture_filter
    mips: list | None = None       # levels 1, 2, … (each half the one before), for trilinear and anisotropic

    @property
    def filter_code(self) -> int:
        """The filter the kernels apply: the material's, else nearest (checkerboard) or bilinear."""
        if self.filter != FILTER_DEFAULT:
            return self.filter
        return FILTER_NEAREST if self.nearest else FILTER_BILINEAR

    @property
    def uv_affine(self) -> np.ndarray:
        """(2, 3) [A | b]: lookup coordinates A·uv + b."""
        c, s = np.cos(np.radians(self.rotation)), np.sin(np.radians(self.rotation))
        a = np.array([[c, s], [-s, c]]) @ np.diag(np.asarray(self.scale, np.float64))
        if self.rotation == 0.0:
            a = np.diag(np.asarray(self.scale, np.float64))   # exact: no rounding of cos 0
        return np.column_stack([a, np.asarray(self.offset, np.float64)])


def sample(tex: Texture, uv: np.ndarray) -> np.ndarray:
    """(N, 3) texels at (N, 2) uvs on the host, as the kernels sample them (``sample_texture`` in
    raytrace/render/texture_sampling.py): the UV transform, wrap, bilinear or nearest."""
    st = np.asarray(uv, np.float64) @ tex.uv_affine[:, :2].T + tex.uv_affine[:, 2]
    h, w = tex.texels.shape[:2]
    x, y = st[:, 0] * w, st[:, 1] * h

    def texel(ix, iy):
        if tex.wrap == WRAP_REPEAT:
            ix, iy = ix % w, iy % h
        else:
            ix, iy = np.clip(ix, 0, w - 1), np.clip(iy, 0, h - 1)
        return tex.texels[iy, ix]

    if tex.nearest:
        return texel(np.floor(x).astype(np.int64), np.floor(y).astype(np.int64))
    x, y = x - 0.5, y - 0.5
    x0, y0 = np.floor(x).astype(np.int64), np.floor(y).astype(np.int64)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    a = (1 - fx) * texel(x0, y0) + fx * texel(x0 + 1, y0)
    b = (1 - fx) * texel(x0, y0 + 1) + fx * texel(x0 + 1, y0 + 1)
    return (1 - fy) * a + fy * b


def mip_levels(texels: np.ndarray) -> list[np.ndarray]:
    """Levels 1 … down to 1 × 1 of a linear (H, W, 3) image: each Pillow's box filter (area
    average) of the one before to half its size (rounded down, at least 1)."""
    levels, img = [], np.asarray(texels, np.float32)
    while img.shape[0] > 1 or img.shape[1] > 1:
        h, w = max(img.shape[0] // 2, 1), max(img.shape[1] // 2, 1)
        img = np.stack([np.asarray(Image.fromarray(np.ascontiguousarray(img[..., c]), "F").resize((w, h), Image.BOX))
                        for c in range(3)], axis=-1)
        levels.append(img.astype(np.float64))
    return levels


def set_filter(texture: Texture, name: str) -> None:
    """Give ``texture`` the filter ``name`` (a ``FILTERS`` key), building its mip-maps when it needs them."""
    texture.filter = FILTERS[name]
    if texture.filter >= FILTER_TRILINEAR and texture.mips is None:
        texture.mips = mip_levels(texture.texels)


def load_texture(t, key: str, base_dir: str | None, srgb: bool = True) -> Texture:
    """Read the texture named by material table ``t``'s ``key`` (a file or "checker").

    Colour textures are sRGB-decoded; data textures (height and normal maps, ``srgb=False``) are
    read as stored, 0..1.
    """
    name = t.string(key)
    wrap = {"repeat": WRAP_REPEAT, "clamp": WRAP_CLAMP}[t.string("texture_wrap", "repeat", choices=("repeat", "clamp"))]
    scale = t.vector("texture_scale", 2, [1.0, 1.0])
    offset = t.vector("texture_offset", 2, [0.0, 0.0])
    rotation = t.number("texture_rotation", 0.0, lo=-360.0, hi=360.0)
    if name == "checker":
        n = int(t.number("checker_squares", 8, lo=1, hi=4096, integer=True))
        cols = t.raw("checker_colors", [[0.9, 0.9, 0.9], [0.1, 0.1, 0.1]])
        if not isinstance(cols, list) or len(cols) != 2:
            t.fail("expected two colours", "checker_colors")
        a, b = (t.check_vector(c, 3, "checker_colors", lo=0.0) for c in cols)
        ij = np.add.outer(np.arange(n), np.arange(n)) % 2
        return Texture(np.where(ij[..., None] == 0, a, b), wrap, True, scale, "checker", offset, rotation)
    path = name if os.path.isabs(name) or base_dir is None else os.path.join(base_dir, name)
    if not os.path.isfile(path):
        t.fail(f"no such file '{path}'", key)
    try:
        with warnings.catch_warnings():   # over Pillow's guard: our message below says so
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            im = Image.open(path)   # reads the header only: the size is checked before any decoding
        msg = limits.image_pixels_message(t.key(key), *im.size)
        if msg is None:
            c = read_image(path)  # 0..1 at the file's precision (16-bit PNGs keep 16 bits)
    except Exception as e:  # a broken image is one line for the user
        t.fail(f"cannot read '{path}': {e}".splitlines()[0], key)
    if msg:
        t.fail(msg.split(": ", 1)[1], key)
    lin = srgb_decode(c) if srgb else c
    return Texture(lin[::-1].copy(), wrap, False, scale, os.path.basename(path), offset, rotation)  # row 0 = v = 0
