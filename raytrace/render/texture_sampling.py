"""Texture lookups in kernels: the device table of every texture and its nearest, bilinear,
trilinear (mip-mapped) or anisotropic sample.

Trilinear and anisotropic lookups need the footprint of the ray at the hit: a ray cone (Akenine-Möller
et al., *Texture level of detail strategies for real-time ray tracing*) starts at the camera with
the width of a sample's share of a pixel and spreads by a fixed angle; at a hit of distance t its
width is W = w + γ·t, and reflected and refracted rays carry on from there, their spread turned
by the surface's curvature κ (+2κ·W reflected, +(η − 1)κ·W refracted: ``stages.push_secondary``). The cone's circle of diameter W meets the
surface in an ellipse: half-axes W/2 across the ray's direction and W/(2|cos θ|) along it
(:func:`uv_footprint`), mapped to texture space by the triangle's UV Jacobian. Trilinear filtering
reads the mip level of the ellipse's longer axis (log2 of its length in texels), blending two
levels; anisotropic reads the level of its shorter axis at up to ``MAX_ANISOTROPY`` points spread
along the longer one. Height and normal maps with these filters are read over the same footprint
(:func:`height_gradient`: central differences of footprint-filtered heights).
"""
from __future__ import annotations

import warp as wp

from raytrace.scene.textures import FILTER_ANISOTROPIC, FILTER_TRILINEAR, WRAP_REPEAT

#: the most trilinear lookups along an anisotropic footprint's long axis (beyond, it is blurred)
MAX_ANISOTROPY = 8
#: the flattest incidence a footprint is stretched for (|cos θ| below is taken as this)
MIN_FOOTPRINT_COS = 1.0e-3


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
    filter: wp.array(dtype=wp.int32)        # raytrace.scene.textures.FILTERS code
    levels: wp.array(dtype=wp.int32)        # mip levels including level 0
    level_start: wp.array(dtype=wp.int32)   # the texture's level 1 in the level_* arrays
    level_offset: wp.array(dtype=wp.int32)  # per mip level (1, 2, … of every texture): its first texel
    level_width: wp.array(dtype=wp.int32)
    level_height: wp.array(dtype=wp.int32)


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
def _level_bilinear(tt: TextureTable, k: int, level: int, uv: wp.vec2) -> wp.vec3:
    """Bilinear sample of mip level ``level`` of texture k (0: the texture itself)."""
    off = tt.offset[k]
    w = tt.width[k]
    h = tt.height[k]
    if level > 0:
        j = tt.level_start[k] + level - 1
        off = tt.level_offset[j]
        w = tt.level_width[j]
        h = tt.level_height[j]
    st = tt.uv_matrix[k] * uv + tt.uv_offset[k]
    x = st[0] * float(w) - 0.5
    y = st[1] * float(h) - 0.5
    x0 = int(wp.floor(x))
    y0 = int(wp.floor(y))
    fx = x - float(x0)
    fy = y - float(y0)
    x1 = x0 + 1
    y1 = y0 + 1
    if tt.wrap[k] == WRAP_REPEAT:
        x0 = ((x0 % w) + w) % w
        x1 = ((x1 % w) + w) % w
        y0 = ((y0 % h) + h) % h
        y1 = ((y1 % h) + h) % h
    else:
        x0 = wp.clamp(x0, 0, w - 1)
        x1 = wp.clamp(x1, 0, w - 1)
        y0 = wp.clamp(y0, 0, h - 1)
        y1 = wp.clamp(y1, 0, h - 1)
    a = (1.0 - fx) * tt.texels[off + y0 * w + x0] + fx * tt.texels[off + y0 * w + x1]
    b = (1.0 - fx) * tt.texels[off + y1 * w + x0] + fx * tt.texels[off + y1 * w + x1]
    return (1.0 - fy) * a + fy * b


@wp.func
def _trilinear(tt: TextureTable, k: int, uv: wp.vec2, lod: float) -> wp.vec3:
    """Mip level ``lod`` (clamped to the pyramid) of texture k: two bilinear levels blended."""
    top = tt.levels[k] - 1
    lod = wp.clamp(lod, 0.0, float(top))
    l0 = int(wp.floor(lod))
    f = lod - float(l0)
    c = _level_bilinear(tt, k, l0, uv)
    if f > 0.0 and l0 < top:
        c = (1.0 - f) * c + f * _level_bilinear(tt, k, l0 + 1, uv)
    return c


@wp.func
def sample_footprint(tt: TextureTable, k: int, uv: wp.vec2, axis_a: wp.vec2, axis_b: wp.vec2) -> wp.vec3:
    """Texture k over the footprint with half-axes ``axis_a``, ``axis_b`` (UV units, before
    the UV transform) centred on uv, by the texture's filter; nearest and bilinear ignore the
    footprint (exactly :func:`sample_texture`)."""
    f = tt.filter[k]
    if f < FILTER_TRILINEAR:
        return sample_texture(tt, k, uv)
    m = tt.uv_matrix[k]
    size = wp.vec2(float(tt.width[k]), float(tt.height[k]))
    la = wp.length(wp.cw_mul(m * axis_a, size))   # half-axes in texels of level 0
    lb = wp.length(wp.cw_mul(m * axis_b, size))
    major = wp.max(la, lb)
    minor = wp.min(la, lb)
    if f != FILTER_ANISOTROPIC:
        return _trilinear(tt, k, uv, wp.log2(wp.max(2.0 * major, 1.0e-12)))
    n = int(wp.ceil(major / wp.max(minor, 1.0e-12)))
    n = wp.clamp(n, 1, MAX_ANISOTROPY)
    minor = wp.max(minor, major / float(MAX_ANISOTROPY))
    lod = wp.log2(wp.max(2.0 * minor, 1.0e-12))
    axis = wp.where(la >= lb, axis_a, axis_b)
    acc = wp.vec3(0.0)
    for i in range(n):
        t = (2.0 * (float(i) + 0.5) / float(n) - 1.0)
        acc += _trilinear(tt, k, uv + t * axis, lod)
    return acc / float(n)


@wp.func
def height_gradient(tt: TextureTable, k: int, uv: wp.vec2, axis_a: wp.vec2, axis_b: wp.vec2) -> wp.vec2:
    """(∂h/∂u, ∂h/∂v) of height map k (its red channel) by central differences: of one texel
    (nearest, bilinear), or, mip-mapped, of the footprint (half-axes ``axis_a``, ``axis_b``) read
    through :func:`sample_footprint` at steps of the level's texel, so bumps finer than the
    footprint average out."""
    a = tt.uv_matrix[k]
    w = float(tt.width[k])
    h = float(tt.height[k])
    du = 1.0 / wp.length(wp.vec2(a[0, 0] * w, a[1, 0] * h))   # a step in u that moves one texel
    dv = 1.0 / wp.length(wp.vec2(a[0, 1] * w, a[1, 1] * h))
    if tt.filter[k] >= FILTER_TRILINEAR:
        size = wp.vec2(w, h)
        major = wp.max(wp.length(wp.cw_mul(a * axis_a, size)), wp.length(wp.cw_mul(a * axis_b, size)))
        texel = wp.max(2.0 * major, 1.0)                       # the footprint's level, in texels of level 0
        du = du * texel
        dv = dv * texel
    hu = sample_footprint(tt, k, uv + wp.vec2(du, 0.0), axis_a, axis_b)[0] - sample_footprint(
        tt, k, uv - wp.vec2(du, 0.0), axis_a, axis_b)[0]
    hv = sample_footprint(tt, k, uv + wp.vec2(0.0, dv), axis_a, axis_b)[0] - sample_footprint(
        tt, k, uv - wp.vec2(0.0, dv), axis_a, axis_b)[0]
    return wp.vec2(hu / (2.0 * du), hv / (2.0 * dv))


@wp.func
def uv_footprint(p0: wp.vec3, p1: wp.vec3, p2: wp.vec3, t0: wp.vec2, t1: wp.vec2, t2: wp.vec2, d: wp.vec3,
                 n: wp.vec3, width: float):
    """The half-axes in UV of the ellipse where a cone of diameter ``width`` along unit d meets
    the triangle (p0, p1, p2) of UVs (t0, t1, t2) and unit normal n: across the ray (width/2) and
    along it (width / (2|cos θ|)), each mapped through the triangle's UV Jacobian."""
    a = wp.cross(d, n)
    if wp.length(a) < 1.0e-6:   # head-on: any direction in the plane
        a = wp.cross(n, wp.where(wp.abs(n[0]) < 0.9, wp.vec3(1.0, 0.0, 0.0), wp.vec3(0.0, 1.0, 0.0)))
    a = wp.normalize(a)
    b = wp.normalize(wp.cross(n, a))
    cos_t = wp.max(wp.abs(wp.dot(d, n)), MIN_FOOTPRINT_COS)
    qa = a * (0.5 * width)
    qb = b * (0.5 * width / cos_t)
    e1 = p1 - p0
    e2 = p2 - p0
    g11 = wp.dot(e1, e1)
    g12 = wp.dot(e1, e2)
    g22 = wp.dot(e2, e2)
    det = wp.max(g11 * g22 - g12 * g12, 1.0e-30)
    da = (g22 * wp.dot(qa, e1) - g12 * wp.dot(qa, e2)) / det
    ea = (g11 * wp.dot(qa, e2) - g12 * wp.dot(qa, e1)) / det
    db = (g22 * wp.dot(qb, e1) - g12 * wp.dot(qb, e2)) / det
    eb = (g11 * wp.dot(qb, e2) - g12 * wp.dot(qb, e1)) / det
    return da * (t1 - t0) + ea * (t2 - t0), db * (t1 - t0) + eb * (t2 - t0)
