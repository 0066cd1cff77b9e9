"""Every epsilon, offset and tolerance the ray tracer uses, in one place.

All kernel arithmetic is float32 (unit round-off u = 2**-24 ≈ 6e-8). The values below are sized
for that, and are *relative*: each one scales with the scene or with the point it applies to, so
the same scene at scale 1e-4, 1 or 1e4 renders the same image.

Before anything reaches a kernel the scene is re-centred on its bounding-box centre (in float64,
see :mod:`raytrace.accel`), so a scene translated far from the origin loses no precision either.
"""

#: Relative padding of every triangle's bounding box before the BVH is built. The BVH's ray/box
#: slab test is not conservative in float32; padding by this fraction of the triangle's extent (plus
#: ``BOX_PAD_ABS_REL`` of the scene's extent) keeps rays aimed exactly at vertices and edges from
#: being culled before the watertight triangle test sees them.
BOX_PAD_REL = 1e-6

#: Absolute box padding as a fraction of the scene's bounding-box diagonal (flat triangles have a
#: zero-thickness box along their normal).
BOX_PAD_ABS_REL = 1e-7

#: Secondary rays (shadow, reflection, refraction) start this far off the surface along the
#: geometric normal, as a fraction of max(|p|_inf, scene diagonal). A few hundred ulps of the
#: larger of the two: enough to clear the rounding error of the hit point, small enough not to
#: leak light through surfaces that touch.
RAY_OFFSET_REL = 2e-5

#: Shadow rays toward a point or spot light stop this fraction short of the light, so geometry
#: the light sits on (a lamp against a ceiling) does not shadow it.
SHADOW_END_REL = 1e-4

#: Default cut-off on a ray's contribution: a secondary ray whose throughput (max RGB weight)
#: falls below this is not traced.
DEFAULT_CUTOFF = 1e-3

#: Degenerate-triangle threshold for the shading normal: |n| below this fraction of the squared
#: longest edge means "no normal" (zero-area or sliver triangle).
DEGENERATE_REL = 1e-12

#: Relative distance tolerance used when comparing our hits with Embree's.
VERIFY_T_REL = 1e-4

#: A disagreement with Embree is "ambiguous at float32 precision" (counted apart, not a failure)
#: when the ray passes within this fraction of the scene extent of an edge of a triangle that one
#: of the two engines reported: there the answer depends on the last bit of the ray's rounding.
VERIFY_EDGE_REL = 1e-5
