"""glTF ``KHR_texture_transform`` as warplight's texture transform (``texture_scale``,
``texture_rotation``, ``texture_offset``: :attr:`raytrace.scene.textures.Texture.uv_affine`).

glTF transforms its UVs, origin top-left and v down, by T(offset)·R(rotation)·S(scale), with
R(r) = [[cos r, sin r], [−sin r, cos r]]. Here UVs and images are both flipped in v (v_w = 1 − v_g),
so the same lookup is F·M_g·F with F(u, v) = (u, 1 − v): the scale is the same, the rotation is
the opposite angle (the flip mirrors its sense), and the offset gathers the flips,
(o_u + s_v·sin r, 1 − o_v − s_v·cos r).
"""
from __future__ import annotations

import math

import numpy as np

EXTENSION = "KHR_texture_transform"


def flipped_v(offset, rotation: float, scale) -> tuple[np.ndarray, float, np.ndarray]:
    """(scale, rotation in degrees, offset) of warplight's texture transform for glTF's ``offset``
    (2,), ``rotation`` (radians) and ``scale`` (2,)."""
    s = np.asarray(scale, np.float64)
    o = np.asarray(offset, np.float64)
    c, n = math.cos(rotation), math.sin(rotation)
    degrees = math.degrees(-rotation)
    if abs(degrees) > 360.0:
        degrees = math.fmod(degrees, 360.0)
    return s.copy(), degrees, np.array([o[0] + s[1] * n, 1.0 - o[1] - s[1] * c])
