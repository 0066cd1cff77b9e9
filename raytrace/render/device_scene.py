"""The scene's materials, lights and textures uploaded as device structs for the render kernel."""
from __future__ import annotations

import numpy as np
import warp as wp

from raytrace.render.shading import LIGHT_AREA, LIGHT_DIRECTIONAL, LIGHT_POINT, LIGHT_SPOT, Lights, Materials
from raytrace.render.texture_sampling import TextureTable
from raytrace.scene.textures import FILTER_NEAREST, WRAP_REPEAT, Texture


def texture_table(textures: list[Texture], device) -> TextureTable:
    """Every texture's texels one after another, then the mip-map levels of those that have them
    (level 0 is the texture itself; ``level_start[k]`` indexes its levels 1, 2, … in the
    ``level_*`` arrays)."""
    tt = TextureTable()
    if not textures:
        textures = [Texture(np.ones((1, 1, 3)), WRAP_REPEAT, True, np.ones(2), "none")]
    sizes = [x.texels.shape[0] * x.texels.shape[1] for x in textures]
    offs = np.cumsum([0] + sizes)[:-1]
    mips = [lv for x in textures for lv in (x.mips or [])]
    base = int(sum(sizes))
    level_off = base + np.cumsum([0] + [lv.shape[0] * lv.shape[1] for lv in mips])[:-1]
    tt.texels = wp.array(np.concatenate([x.texels.reshape(-1, 3) for x in textures]
                                        + [lv.reshape(-1, 3) for lv in mips]).astype(np.float32),
                         dtype=wp.vec3, device=device)
    counts = [len(x.mips or []) for x in textures]
    tt.filter = wp.array(np.array([x.filter_code for x in textures], np.int32), dtype=wp.int32, device=device)
    tt.levels = wp.array(np.array(counts, np.int32) + 1, dtype=wp.int32, device=device)
    tt.level_start = wp.array(np.cumsum([0] + counts)[:-1].astype(np.int32), dtype=wp.int32, device=device)
    one = lambda a: a if len(a) else np.zeros(1)  # noqa: E731  (Warp arrays may not be empty)
    tt.level_offset = wp.array(one(np.asarray(level_off, np.int64)).astype(np.int32), dtype=wp.int32, device=device)
    tt.level_width = wp.array(one(np.array([lv.shape[1] for lv in mips])).astype(np.int32), dtype=wp.int32,
                              device=device)
    tt.level_height = wp.array(one(np.array([lv.shape[0] for lv in mips])).astype(np.int32), dtype=wp.int32,
                               device=device)
    tt.offset = wp.array(offs.astype(np.int32), dtype=wp.int32, device=device)
    tt.width = wp.array(np.array([x.texels.shape[1] for x in textures], np.int32), dtype=wp.int32, device=device)
    tt.height = wp.array(np.array([x.texels.shape[0] for x in textures], np.int32), dtype=wp.int32, device=device)
    tt.wrap = wp.array(np.array([x.wrap for x in textures], np.int32), dtype=wp.int32, device=device)
    tt.nearest = wp.array(np.array([int(x.filter_code == FILTER_NEAREST) for x in textures], np.int32), dtype=wp.int32,
                          device=device)
    affine = np.array([x.uv_affine for x in textures], np.float32)
    tt.uv_matrix = wp.array(np.ascontiguousarray(affine[:, :, :2]), dtype=wp.mat22, device=device)
    tt.uv_offset = wp.array(np.ascontiguousarray(affine[:, :, 2]), dtype=wp.vec2, device=device)
    return tt


def materials_table(scene, device) -> Materials:
    """The scene's materials as the kernels' struct of per-material arrays."""
    n_tex = len(scene.textures)
    for i, x in enumerate(scene.materials):
        for k in ("kd_tex", "ks_tex", "kr_tex", "bump_tex", "normal_tex"):
            # the kernels index the texture table unchecked: an index past it reads garbage widths
            if not -1 <= getattr(x, k) < n_tex:
                raise ValueError(f"material '{x.name}': {k} = {getattr(x, k)} is not an index into the "
                                 f"scene's {n_tex} textures")
    m = Materials()
    for k in ("ka", "kd", "ks", "kr", "kt", "emission"):
        setattr(m, k, wp.array(np.array([getattr(x, k) for x in scene.materials], np.float32), dtype=wp.vec3, device=device))
    m.shininess = wp.array(np.array([x.shininess for x in scene.materials], np.float32), dtype=float, device=device)
    m.ior = wp.array(np.array([x.ior for x in scene.materials], np.float32), dtype=float, device=device)
    m.kd_tex = wp.array(np.array([x.kd_tex for x in scene.materials], np.int32), dtype=wp.int32, device=device)
    m.ks_tex = wp.array(np.array([x.ks_tex for x in scene.materials], np.int32), dtype=wp.int32, device=device)
    m.kr_tex = wp.array(np.array([x.kr_tex for x in scene.materials], np.int32), dtype=wp.int32, device=device)
    m.ka_kd = wp.array(np.array([int(x.ka_follows_kd) for x in scene.materials], np.int32), dtype=wp.int32,
                       device=device)
    m.bump_tex = wp.array(np.array([x.bump_tex for x in scene.materials], np.int32), dtype=wp.int32, device=device)
    m.normal_tex = wp.array(np.array([x.normal_tex for x in scene.materials], np.int32), dtype=wp.int32, device=device)
    m.bump_scale = wp.array(np.array([x.bump_scale for x in scene.materials], np.float32), dtype=float, device=device)
    return m


def lights_table(scene, center, device, occludable) -> Lights:
    """The scene's lights as the kernels' struct, positions re-centred on ``center``; ``occludable``
    says per light whether shadow rays are traced to it; area lights get their emitter triangles
    with a cumulative-area table."""
    kinds = {"point": LIGHT_POINT, "spot": LIGHT_SPOT, "directional": LIGHT_DIRECTIONAL, "area": LIGHT_AREA}
    ls = scene.lights
    n = max(len(ls), 1)  # Warp arrays may not be empty on every device; count gates the loop

    def arr(vals, dtype, np_dtype, fill):
        a = np.array(vals if vals else [fill], dtype=np_dtype)
        return wp.array(a, dtype=dtype, device=device)

    L = Lights()
    L.count = len(ls)
    L.kind = arr([kinds[x.kind] for x in ls], wp.int32, np.int32, 0)
    L.position = arr([x.position - center for x in ls], wp.vec3, np.float32, [0, 0, 0])
    L.direction = arr([x.direction for x in ls], wp.vec3, np.float32, [0, -1, 0])
    L.intensity = arr([x.intensity for x in ls], wp.vec3, np.float32, [0, 0, 0])
    L.inverse_square = arr([int(x.falloff == "inverse_square") for x in ls], wp.int32, np.int32, 0)
    L.cos_inner = arr([np.cos(np.radians(x.inner_deg)) for x in ls], float, np.float32, -1)
    L.cos_outer = arr([np.cos(np.radians(x.outer_deg)) for x in ls], float, np.float32, -1)
    L.occludable = arr([int(o) for o in occludable], wp.int32, np.int32, 0)
    # area lights: their emitter triangles, with a cumulative-area table for sampling by area
    tri_ids, cdf, start, count, total = [], [], [], [], []
    base = np.cumsum([0] + [len(o.faces) for o in scene.objects])
    tris = scene.triangles
    for x in ls:
        start.append(len(tri_ids))
        if x.kind != "area":
            count.append(0)
            total.append(0.0)
            continue
        ids = np.arange(base[x.object_index], base[x.object_index + 1])
        t = tris[ids]
        a = 0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1)
        keep = a > 0
        ids, a = ids[keep], a[keep]
        tri_ids += ids.tolist()
        cdf += (np.cumsum(a) / a.sum()).tolist()
        count.append(len(ids))
        total.append(float(a.sum()))
    L.area_start = arr(start, wp.int32, np.int32, 0)
    L.area_count = arr(count, wp.int32, np.int32, 0)
    L.area_total = arr(total, float, np.float32, 0)
    L.samples = arr([x.samples for x in ls], wp.int32, np.int32, 1)
    L.area_tris = arr(tri_ids, wp.int32, np.int32, 0)
    L.area_cdf = arr(cdf, float, np.float32, 1)
    assert n >= 1
    return L
