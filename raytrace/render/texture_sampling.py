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
    scale: wp.array(dtype=wp.vec2)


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
