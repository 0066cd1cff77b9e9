"""The radiosity bake where a ray lands, as Warp functions (no host code).

Two kinds of bake reach the kernels (``accel.mesh.Mesh``):

* a baked mesh file (``baked = true``): radiance per vertex, ``vertex_emission``, interpolated
  over each triangle (Gouraud);
* an in-memory bake (``radiosity.two_pass``) on the scene's own triangles: each face cut
  into k² patches on the barycentric grid of ``radiosity.patches``, values at the grid points
  (``tri_grid``, ``tri_grid_start``, ``grid_values``, ``grid_direct``; layout in
  ``Object.bake_grid``), interpolated over the grid's sub-triangle that holds the hit. The rays
  are then traced against the scene's triangles, not the far more numerous patches.
"""
import warp as wp

from raytrace.accel.mesh import Mesh


@wp.func
def grid_point(k: int, i: int, j: int) -> int:
    """Index of grid point (i, j), i + j ≤ k, among the (k+1)(k+2)/2 of a face."""
    return i * (k + 1) - (i * (i - 1)) / 2 + j


@wp.func
def grid_lookup(g: Mesh, values: wp.array(dtype=wp.vec3), tri: int, u: float, v: float) -> wp.vec3:
    """The grid bake ``values`` of face ``tri`` at barycentrics (u, v) (weights of its second and
    third vertex), linear over the sub-triangle of the k × k grid that holds the point."""
    k = g.tri_grid[tri]
    base = g.tri_grid_start[tri]
    x = wp.clamp(u, 0.0, 1.0) * float(k)
    y = wp.clamp(v, 0.0, 1.0) * float(k)
    i = wp.clamp(int(wp.floor(x)), 0, k - 1)
    j = wp.clamp(int(wp.floor(y)), 0, k - 1 - i)
    fx = x - float(i)
    fy = y - float(j)
    if fx + fy <= 1.0 or i + j == k - 1:
        # the "up" sub-triangle (i, j), (i+1, j), (i, j+1)
        return ((1.0 - fx - fy) * values[base + grid_point(k, i, j)] + fx * values[base + grid_point(k, i + 1, j)]
                + fy * values[base + grid_point(k, i, j + 1)])
    # the "down" one (i+1, j), (i+1, j+1), (i, j+1)
    return ((1.0 - fy) * values[base + grid_point(k, i + 1, j)] + (fx + fy - 1.0) * values[base + grid_point(k, i + 1, j + 1)]
            + (1.0 - fx) * values[base + grid_point(k, i, j + 1)])


@wp.func
def baked_radiance(g: Mesh, tri: int, u: float, v: float) -> wp.vec3:
    """What the bake holds at the hit (u, v) on face ``tri`` (see ``Object.bake``)."""
    if g.tri_grid[tri] > 0:
        return grid_lookup(g, g.grid_values, tri, u, v)
    f = g.faces[tri]
    return (1.0 - u - v) * g.vertex_emission[f[0]] + u * g.vertex_emission[f[1]] + v * g.vertex_emission[f[2]]


@wp.func
def baked_direct(g: Mesh, tri: int, u: float, v: float) -> wp.vec3:
    """The direct part ρ·F·E/π a "reflected" bake keeps beside it (0 where there is none)."""
    if g.tri_grid[tri] > 0:
        return grid_lookup(g, g.grid_direct, tri, u, v)
    return wp.vec3(0.0)
