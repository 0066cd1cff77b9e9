"""Node layout and traversal helpers of our BVH, as Warp types and functions (no host code).

The tree is built by :mod:`raytrace.accel.bvh_build` as a binary tree, in which each inner node holds
the boxes of both its children (``BvhNode``, 56 bytes). Ray queries run on the same tree
collapsed to ``BVH_WIDTH``-wide nodes (8; ``bvh_build.WideBvh`` on the host), which the kernels
read as separate arrays, ``intersect.Bvh.wide_planes``, ``wide_child`` and ``wide_order``. One node
visit tests all its children's boxes at once (the compiler turns the lane loop into vector
instructions), so a ray visits fewer nodes than in the binary tree or a 4-wide one. Measured on
the bench's rays (one thread, same process): closest hit 1.2–1.3× faster than the binary tree,
any hit 1.0–1.25× faster than 4 wide (docs/performance.md). Traversal picks each box's near and
far planes by the ray's signs (``near_far``, ``slab_entry``) and takes a node's children in a
fixed order per ray octant (``bvh_build.WideBvh.order``: leaves before subtrees, nearest first). The
binary nodes stay for ``surfaces.coincident_dielectric``'s short walk.
A child reference ``>= 0`` is an inner node; ``< 0`` is a leaf, ``-(start·8 + count − 1) − 1``,
over the triangle slots ``start … start + count − 1`` (stored contiguously, in leaf order); 0 in
a wide node marks an empty slot (the root is nobody's child).

The slab test is made conservative (Ize, "Robust BVH ray traversal", JCGT 2013): the exit
distance is scaled up by ``numerics.BOX_TFAR_SCALE`` before it is compared with the entry distance,
so float32 rounding of the slab distances cannot cull a box the ray touches. Zero direction
components use a finite reciprocal, so no 0·∞ = NaN arises for an origin on a box plane.
"""
import warp as wp

from raytrace import numerics

#: Slots of the binary tree's traversal stack. The builder keeps the depth below this (it checks),
#: and a walk of the binary tree pushes at most one entry per level.
TRAVERSAL_STACK = 64

vec_stack_i = wp.types.vector(length=TRAVERSAL_STACK, dtype=wp.int32)

#: Children per node of the tree the ray queries traverse.
BVH_WIDTH = 8
#: Bits of one slot index in a ``Bvh.wide_order`` word (BVH_WIDTH slots fit one int32).
ORDER_BITS = 3

#: Slots of the wide traversal stack. A visit leaves at most (its children − 1) entries pending
#: for later, so a path needs at most the sum of that over its nodes, plus one; the collapse
#: checks the tree fits (``bvh_build.collapse_wide``). The bench meshes need 44 and 53.
WIDE_STACK = 192
vec_wide_stack_i = wp.types.vector(length=WIDE_STACK, dtype=wp.int32)
vec_wide_stack_f = wp.types.vector(length=WIDE_STACK, dtype=wp.float32)

#: Entry distance meaning "the ray misses the box" (``numerics.INF_DISTANCE``).
MISS = numerics.INF_DISTANCE


@wp.struct
class BvhNode:
    """An inner node: the boxes and references of its two children."""
    lo0: wp.vec3
    c0: wp.int32
    hi0: wp.vec3
    c1: wp.int32
    lo1: wp.vec3
    hi1: wp.vec3


vec_wide = wp.types.vector(length=BVH_WIDTH, dtype=wp.float32)
vec_wide_i = wp.types.vector(length=BVH_WIDTH, dtype=wp.int32)


@wp.struct
class LeafTri:
    """One triangle slot of a leaf: its vertices (float32, as in ``Mesh.vertices``) and id."""
    p0: wp.vec3
    p1: wp.vec3
    p2: wp.vec3
    tri: wp.int32


@wp.func
def safe_inv(d: wp.vec3) -> wp.vec3:
    """Component-wise 1/d, with zero (and denormal) components replaced by ±1e30 (finite)."""
    tiny = wp.static(numerics.RAY_INV_DIR_MIN)
    x = wp.where(wp.abs(d[0]) < tiny, wp.where(d[0] < 0.0, -tiny, tiny), d[0])
    y = wp.where(wp.abs(d[1]) < tiny, wp.where(d[1] < 0.0, -tiny, tiny), d[1])
    z = wp.where(wp.abs(d[2]) < tiny, wp.where(d[2] < 0.0, -tiny, tiny), d[2])
    return wp.vec3(1.0 / x, 1.0 / y, 1.0 / z)


@wp.func
def fmin(a: float, b: float) -> float:
    """min as one instruction (minss): no NaN can reach the slab test (see ``safe_inv``), so the
    NaN-aware ``wp.min`` is not needed there."""
    return wp.where(a < b, a, b)


@wp.func
def fmax(a: float, b: float) -> float:
    return wp.where(a > b, a, b)


@wp.func
def box_entry(lo: wp.vec3, hi: wp.vec3, o: wp.vec3, inv: wp.vec3, tcur: float) -> float:
    """Distance where the ray o + t·d (inv = 1/d) enters the box, clamped to ≥ 0; ``MISS`` when it
    misses it or enters beyond tcur (both compared after the conservative scaling)."""
    ax = (lo[0] - o[0]) * inv[0]
    bx = (hi[0] - o[0]) * inv[0]
    ay = (lo[1] - o[1]) * inv[1]
    by = (hi[1] - o[1]) * inv[1]
    az = (lo[2] - o[2]) * inv[2]
    bz = (hi[2] - o[2]) * inv[2]
    tn = fmax(fmax(fmin(ax, bx), fmin(ay, by)), fmax(fmin(az, bz), 0.0))
    tf = fmin(fmin(fmax(ax, bx), fmax(ay, by)), fmin(fmax(az, bz), tcur))
    return wp.where(tn <= tf * wp.static(numerics.BOX_TFAR_SCALE), tn, MISS)


@wp.struct
class NearFar:
    """Per-ray plane offsets into a node's box planes (``Bvh.wide_planes``, ``bvh_build.wide_planes``):
    for each axis, the plane the ray enters a box through (lower when the direction component is
    positive, upper otherwise) and the one it leaves through."""
    nx: int
    ny: int
    nz: int
    fx: int
    fy: int
    fz: int


@wp.func
def near_far(inv: wp.vec3) -> NearFar:
    """Offsets of the near and far planes among a node's six (lox, loy, loz, hix, hiy, hiz)."""
    r = NearFar()
    r.nx = wp.where(inv[0] >= 0.0, 0, 3)
    r.ny = wp.where(inv[1] >= 0.0, 1, 4)
    r.nz = wp.where(inv[2] >= 0.0, 2, 5)
    r.fx = 3 - r.nx
    r.fy = 5 - r.ny
    r.fz = 7 - r.nz
    return r


@wp.func
def slab_entry(tnx: float, tny: float, tnz: float, tfx: float, tfy: float, tfz: float, tcur: float) -> float:
    """``box_entry`` from the six slab distances, near planes chosen by the ray's signs: since
    lo ≤ hi and rounding is monotonic, (near − o)·inv is exactly min((lo − o)·inv, (hi − o)·inv),
    so this gives ``box_entry``'s answer bit for bit, with a third of its min/max operations."""
    tn = fmax(fmax(tnx, tny), fmax(tnz, 0.0))
    tf = fmin(fmin(tfx, tfy), fmin(tfz, tcur))
    return wp.where(tn <= tf * wp.static(numerics.BOX_TFAR_SCALE), tn, MISS)


@wp.func
def order_slot(word: int, q: int) -> int:
    """The q-th slot (0 first) listed in an order word of ``Bvh.wide_order``."""
    return (word >> (ORDER_BITS * q)) & (BVH_WIDTH - 1)


@wp.func
def leaf_start(ref: int) -> int:
    return (-ref - 1) >> 3


@wp.func
def leaf_count(ref: int) -> int:
    return ((-ref - 1) & 7) + 1
