"""Warp ``@wp.func`` helpers for form-factor kernels (float32; no kernels here).

Positions are in the scene's length unit, normals are unit vectors, areas are
in length unit squared; every returned form factor is dimensionless.
Occlusion is not handled here: callers multiply by their own visibility.

* ``lambert_point_triangle`` -- differential area (point ``p``, normal ``n``)
  to triangle, by Lambert's contour formula; returns ``|F|``.
"""

import warp as wp

from raytrace import numerics

# Relative threshold on sin(angle between R_k and R_{k+1}): below it an edge's
# plane through p is not numerically defined in float32 (p lies on the line of
# the edge, or on a vertex, as for touching patches), and the edge's term is
# taken as 0. This keeps results finite; see lambert_point_triangle.
FF_EPS = wp.constant(numerics.FF_EPS)

# Squared distances below this [length unit^2] count as coincident points.
FF_R2_MIN = wp.constant(numerics.FF_R2_MIN)


@wp.func
def _lambert_edge(n: wp.vec3d, ra: wp.vec3d, rb: wp.vec3d) -> wp.float64:
    """gamma * n . (ra x rb)/|ra x rb| for one edge, 0 when degenerate (float64)."""
    c = wp.cross(ra, rb)
    cl = wp.length(c)
    scale = wp.length(ra) * wp.length(rb)
    t = wp.float64(0.0)
    if cl > wp.float64(FF_EPS) * scale:
        gamma = wp.atan2(cl, wp.dot(ra, rb))
        t = gamma * wp.dot(n, c) / cl
    return t


@wp.func
def lambert_point_triangle(p: wp.vec3, n: wp.vec3, a: wp.vec3, b: wp.vec3, c: wp.vec3) -> float:
    """Point-to-triangle form factor ``|F_dA->tri|`` (Lambert's formula).

    ``n`` must be unit length. The absolute value is returned, so the winding
    of (a, b, c) does not matter; the caller must handle triangles that lie
    behind the plane of (p, n), or straddle it (no clipping is done here).
    Terms of edges whose line passes through ``p`` (``p`` on an edge or a
    vertex) are taken as 0: finite, but a convention, not the one-sided limit.

    The three edge terms are O(γ) while their sum is O(γ²) for a receiver that
    subtends a small angle γ, so they are summed in float64 (in float32 a
    1e-4-wide receiver one unit away came out 7 % high).
    """
    nd = wp.vec3d(n)
    pd = wp.vec3d(p)
    ra = wp.vec3d(a) - pd
    rb = wp.vec3d(b) - pd
    rc = wp.vec3d(c) - pd
    s = _lambert_edge(nd, ra, rb) + _lambert_edge(nd, rb, rc) + _lambert_edge(nd, rc, ra)
    return float(wp.abs(s) * wp.float64(0.15915494309189535))
