"""Kernel view of the scene's triangles for shading, as a Warp struct (no host code): what a hit
needs beyond the BVH (``intersect.Bvh``) to be shaded — vertices and faces, shading normals,
texture coordinates, each triangle's material, shading mode and bake, and the bakes' values.
:class:`raytrace.accel.accel.Accel` fills it beside the BVH, in the same re-centred frame.
"""
import warp as wp


@wp.struct
class Mesh:
    """The scene's triangles (re-centred world space, float32) and their per-vertex and
    per-triangle shading data."""
    vertices: wp.array(dtype=wp.vec3)
    faces: wp.array(dtype=wp.vec3i)
    normals: wp.array(dtype=wp.vec3)      # per-vertex shading normals
    tri_material: wp.array(dtype=wp.int32)
    tri_shading: wp.array(dtype=wp.int32)  # the object's shading mode: 0 flat, 1 phong, 2 gouraud
    tri_cull: wp.array(dtype=wp.int32)    # 1: the object's back faces are invisible (cull_backfaces)
    tri_baked: wp.array(dtype=wp.int32)   # scene.model.BAKE_*: 1 all light, 2 emission + indirect, 3 reflected
    vertex_emission: wp.array(dtype=wp.vec3)  # per-vertex radiance of baked objects
    tri_grid: wp.array(dtype=wp.int32)        # in-memory bakes: the face's patch grid k (0: none), and
    tri_grid_start: wp.array(dtype=wp.int32)  # its first grid point in grid_values / grid_direct
    grid_values: wp.array(dtype=wp.vec3)      # (Scene.bake_grids, raytrace.render.bake_lookup)
    grid_direct: wp.array(dtype=wp.vec3)
    uvs: wp.array(dtype=wp.vec2)          # per-vertex texture coordinates (zeros where none)
    colors: wp.array(dtype=wp.vec3)       # per-vertex colours multiplying k_d (ones where none; one row without any)
