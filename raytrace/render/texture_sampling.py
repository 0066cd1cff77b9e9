"""Texture lookups in kernels: the device table of every texture and its bilinear or nearest sample."""
from __future__ import annotations

import warp as wp

from raytrace.scene.textures import WRAP_REPEAT


@wp.struct
class TextureTable:
    texels: wp.array(dtype=wp.vec3)      # all textures, row-major, one after another
    offset: wp.array(dtype=wp.int32)
    width: wp.array(dtype=wp.int32)
    height: wp.array(dtype=wp.int32)
    wrap: wp.array(dtype=wp.int32)
    nearest: wp.array(dtype=wp.int32)
    uv_matrix: wp.array(dtype=wp.mat22)   # lookup uv' = uv_matrix·uv + uv_offset (Texture.uv_affine)
    uv_offset: wp.array(dtype=wp.vec2)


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
    """Texture k at uv (through its UV transform: scale, rotation, offset): bilinear, or nearest
    for the checkerboard."""
    st = tt.uv_matrix[k] * uv + tt.uv_offset[k]
    x = st[0] * float(tt.width[k])
    y = st[1] * float(tt.height[k])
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
    a = tt.uv_matrix[k]
    w = float(tt.width[k])
    h = float(tt.height[k])
    du = 1.0 / wp.length(wp.vec2(a[0, 0] * w, a[1, 0] * h))   # a step in u that moves one texel
    dv = 1.0 / wp.length(wp.vec2(a[0, 1] * w, a[1, 1] * h))
    hu = sample_texture(tt, k, uv + wp.vec2(du, 0.0))[0] - sample_texture(tt, k, uv - wp.vec2(du, 0.0))[0]
    hv = sample_texture(tt, k, uv + wp.vec2(0.0, dv))[0] - sample_texture(tt, k, uv - wp.vec2(0.0, dv))[0]
    return wp.vec2(hu / (2.0 * du), hv / (2.0 * dv))
