"""The scene's textures uploaded as device structs for the render kernel."""
from __future__ import annotations

import numpy as np
import warp as wp

from raytrace.render.texture_sampling import TextureTable
from raytrace.scene.textures import WRAP_REPEAT, Texture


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
