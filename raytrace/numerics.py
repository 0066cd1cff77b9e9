"""Every epsilon, offset and tolerance the ray tracer uses, in one place.

All kernel arithmetic is float32 (unit round-off u = 2**-24 ≈ 6e-8). The values below are sized
for that, and are *relative*: each one scales with the scene or with the point it applies to, so
the same scene at scale 1e-4, 1 or 1e4 renders the same image.

Before anything reaches a kernel the scene is re-centred on its bounding-box centre (in float64,
see :mod:`raytrace.accel.accel`), so a scene translated far from the origin loses no precision either.

Beside them: the few mathematical constants and colour conversions more than one layer needs,
so that each has one definition.
"""
import numpy as np

#: The "unbounded" ray distance (camera and gather rays' tmax, a directional light's distance, the
#: clamp of a caller's tmax) and the entry distance that means "the ray misses the box": the
#: largest finite float32. Finite, so it is passed and compared like any other distance (scaled by
#: ``BOX_TFAR_SCALE`` it rounds to +inf, which the slab test still compares correctly); as large as
#: float32 allows, so no hit within the re-centred scene is ever beyond it.
INF_DISTANCE = 3.4028234663852886e38

#: 1/π, to double precision (the kernels round it to float32): a Lambertian reflector's BRDF is
#: k_d/π, and a point-to-polygon form factor carries a 1/π as well.
INV_PI = 0.3183098861837907

#: Relative padding of every triangle's bounding box before the BVH is built. The BVH's ray/box
#: slab test is not conservative in float32; padding by this fraction of the triangle's extent (plus
#: ``BOX_PAD_ABS_REL`` of the scene's extent) keeps rays aimed exactly at vertices and edges from
#: being culled before the watertight triangle test sees them.
BOX_PAD_REL = 1e-6

#: Absolute box padding as a fraction of the scene's bounding-box diagonal (flat triangles have a
#: zero-thickness box along their normal).
BOX_PAD_ABS_REL = 1e-7

#: The BVH's slab test scales each box's exit distance by this before comparing it with the entry
#: distance: 1 + 8·u in float32 (u = 2**-24), above the 1 + 2·γ₃ (γₙ = n·u/(1 − n·u)) that bounds
#: the rounding of (lo − o)·(1/d) (Ize, "Robust BVH ray traversal", JCGT 2013). With the padded
#: boxes above, a box the ray touches is never culled.
BOX_TFAR_SCALE = 1.0000005

#: Ray direction components smaller than this in magnitude are replaced by ±this before the BVH
#: slab test takes 1/d, so the reciprocal stays finite and an origin on a box plane gives
#: 0·1e30 = 0, not 0·∞ = NaN. The tilt this introduces (1e-30 per unit length) is far below the
#: box padding.
RAY_INV_DIR_MIN = 1e-30

#: Secondary rays (shadow, reflection, refraction) start this far off the surface along the
#: geometric normal, as a fraction of max(|p|_inf, scene diagonal). A few hundred ulps of the
#: larger of the two: enough to clear the rounding error of the hit point, small enough not to
#: leak light through surfaces that touch.
RAY_OFFSET_REL = 2e-5


def offset_points(p, n, scale: float):
    """Host-side twin of ``raytrace.render.surfaces.offset_origin`` (numpy, float64): points p
    (k, 3) in the kernels' re-centred frame, moved along n (k, 3) by RAY_OFFSET_REL ×
    max(|p|_inf, scale)."""
    m = np.maximum(np.abs(p).max(axis=1), scale)
    return p + (RAY_OFFSET_REL * m)[:, None] * n


#: Radiosity rays (form-factor visibility, Monte Carlo form-factor rays, the buried test) start
#: this far off their patch, as a fraction of max(|p|_inf, patch size) where |p| is in the
#: re-centred frame and the patch size is its longest edge. About 34 float32 ulps of the larger of
#: the two, so the sample point's own rounding (≤ 1 ulp of |p|) and that of the triangle test are
#: cleared; but *local*: a 0.1 mm gap behind a lamp panel in a 7 m room (|p| ≤ 3.5 m, patches of
#: 0.2 m) is 14× the offset, where the renderer's rule (``RAY_OFFSET_REL`` × the scene extent,
#: 0.14 mm) stepped through it. The renderer keeps its own rule (its images are pinned).
RADIOSITY_OFFSET_REL = 2e-6


#: A hierarchical bake's vertex gather (``radiosity.hierarchy.vertex_gather``) evaluates each mesh
#: vertex's light this share of its leaf's longest edge inside the leaf (toward its centroid): a
#: vertex on a concave edge lies in the other surface's plane, where the point form factor to it is
#: 0 though its limit from inside the leaf is not.
VERTEX_GATHER_INSET_REL = 1e-3


def radiosity_offset_points(p, n, size):
    """Host-side twin of ``radiosity.ff_visibility.radiosity_origin`` (numpy, float64): points p (k, 3)
    in the kernels' re-centred frame, moved along n (k, 3) by ``RADIOSITY_OFFSET_REL`` ×
    max(|p|_inf, size) (size: scalar or (k,), the patch's longest edge)."""
    m = np.maximum(np.abs(p).max(axis=1), size)
    return p + (RADIOSITY_OFFSET_REL * m)[:, None] * n


#: Shadow rays toward a point or spot light stop this fraction short of the light, so geometry
#: the light sits on (a lamp against a ceiling) does not shadow it.
SHADOW_END_REL = 1e-4

#: Default cut-off on a ray's contribution: a secondary ray whose throughput (max RGB weight)
#: falls below this is not traced.
DEFAULT_CUTOFF = 1e-3

#: Final gather (``radiosity.two_pass``): a gather ray that lands nearer than this many
#: patch sizes (√ of the bake's median triangle area) samples the area lights where it lands;
#: farther, it takes the bake's direct light, whose patch-sized steps no longer show at that
#: distance. Measured on the classic Cornell box (docs/performance.md).
GATHER_NEAR_PATCHES = 3.0

#: Zero-area threshold: a triangle whose |(v1 − v0) × (v2 − v0)| is at most this fraction of its
#: squared longest edge (in float64) has no area and is left out of the BVH. Slivers of aspect 1e6
#: (ratio 1e-6) stay in; repeated and collinear vertices (ratio ~1e-16) go.
DEGENERATE_REL = 1e-12

#: Relative distance tolerance used when comparing our hits with Embree's.
VERIFY_T_REL = 1e-4

#: Plus this many float32 round-offs of the scene extent divided by |cos θ| (θ between the ray and
#: the triangle's normal): a grazing ray's distance is ill-conditioned, and Embree computes it in
#: float32 (ours comes from a float64 plane equation).
VERIFY_T_GRAZING = 16 * 2.0 ** -24

#: A disagreement with Embree is "ambiguous at float32 precision" (counted apart, not a failure)
#: when the ray passes within this fraction of the scene extent of an edge of a triangle that one
#: of the two engines reported: there the answer depends on the last bit of the ray's rounding.
VERIFY_EDGE_REL = 1e-5


# -- radiosity --------------------------------------------------------------------------------------

#: Lambert point-to-polygon: an edge whose sine of subtended angle at the point is below this
#: (the point lies on the edge's line, as on touching patches) contributes 0.
FF_EPS = 1e-6

#: Squared distances below this (scene units²) count as coincident points in the point-to-point
#: Monte Carlo estimator.
FF_R2_MIN = 1e-30

#: Reciprocal completion: when patch i is at least this many times larger than patch j, the
#: exchange A_i·F_ij is taken from the small patch's estimate A_j·F_ji. Point-sampling the large
#: emitter misses where its integrand concentrates (a tiny patch touching it), while sampling the
#: small one is accurate; equal-sized patches keep their own estimates (rows then sum to 1 exactly
#: in a closed scene).
FF_RECIPROCAL_AREA_RATIO = 4.0

#: Patch corners closer than this fraction of the scene's extent are the same corner (the
#: neighbours of ``radiosity.form_factors.patch_neighbours``).
PATCH_CORNER_REL = 1e-7

#: Clustered form factors: clusters I and J interact patch-to-patch (the near field) when their
#: centroids are closer than this many times the sum of their radii (centroid to farthest corner);
#: farther apart, each patch exchanges with the whole cluster J at once and sees J's mean
#: radiosity. Larger values are more accurate and cost more near-field pairs (see
#: docs/performance.md, "Radiosity").
CLUSTER_FAR_RATIO = 2.0

#: A cluster counts as behind another's plane (so the two cannot exchange light) when none of its
#: corners lies farther than this fraction of the scene's diagonal in front of that plane.
CLUSTER_PLANE_REL = 1e-6


# -- colour -----------------------------------------------------------------------------------------

#: The sRGB transfer function (IEC 61966-2-1): linear below the knee, a 2.4 power above it. The
#: encode knee is in linear values, the decode knee the same point in encoded values.
SRGB_KNEE_LINEAR = 0.0031308
SRGB_KNEE_ENCODED = 0.04045


def srgb_encode(x):
    """The sRGB OETF, element-wise in float64, on values clipped to [0, 1]."""
    x = np.clip(x, 0.0, 1.0)
    return np.where(x <= SRGB_KNEE_LINEAR, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)


def srgb_decode(c):
    """The inverse, sRGB-encoded values in [0, 1] → linear (textures, images, '#rrggbb' colours)."""
    return np.where(c <= SRGB_KNEE_ENCODED, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
