"""Our BVH (raytrace.accel.bvh_build): tree invariants, and any-hit queries against Embree's occluded."""
import numpy as np
import pytest
import trimesh

import raytrace
from raytrace.accel import bvh_build
from raytrace.accel.accel import Accel, padded_boxes
from raytrace.accel.bvh_traverse import BVH_WIDTH, ORDER_BITS, TRAVERSAL_STACK, WIDE_STACK
from raytrace.parallel import using_threads
from raytrace.tools.embree_ref import EmbreeReference
from raytrace.scene.model import shipped_scene
from raytrace.tools.verify import camera_and_random_rays
from conftest import mesh_scene


def _leaf(ref):
    k = -ref - 1
    return k >> 3, (k & 7) + 1


def walk_binary(b: bvh_build.BuiltBvh, lo, hi):
    """Every item in exactly one leaf, every child box inside its parent's, leaves hold their items."""
    seen = np.zeros(len(lo), int)
    stack, depth = [(0, None, 0)], 0
    while stack:
        ref, box, dep = stack.pop()
        depth = max(depth, dep)
        if ref >= 0:
            nd = b.nodes[ref]
            for side in "01":
                cl, ch = nd["lo" + side], nd["hi" + side]
                if box is not None:
                    assert np.all(cl >= box[0]) and np.all(ch <= box[1])
                stack.append((int(nd["c" + side]), (cl, ch), dep + 1))
        else:
            s, c = _leaf(ref)
            assert 1 <= c <= bvh_build.LEAF_MAX or len(lo) == 1
            items = b.order[s:s + c]
            seen[items] += 1
            assert np.all(lo[items] >= box[0]) and np.all(hi[items] <= box[1])
    assert len(lo) == 1 or np.all(seen == 1)
    return depth


def walk_wide(wide, order, lo, hi):
    """As walk_binary, over the wide tree; returns the most stack slots a visit can need (the sum
    of children − 1 over the ancestors, plus the node's children)."""
    box = wide.planes.reshape(-1, 6, BVH_WIDTH)
    seen = np.zeros(len(lo), int)
    stack, need = [(0, None, 0)], 0
    while stack:
        ref, parent, pending = stack.pop()
        if ref >= 0:
            kids = [q for q in range(BVH_WIDTH) if wide.child[ref, q] != 0]
            assert len(kids) >= 2 and kids == list(range(len(kids)))  # filled from slot 0
            need = max(need, pending + len(kids))
            for q in kids:
                cl, ch = box[ref, :3, q], box[ref, 3:, q]
                if parent is not None:
                    assert np.all(cl >= parent[0]) and np.all(ch <= parent[1])
                stack.append((int(wide.child[ref, q]), (cl, ch), pending + len(kids) - 1))
        else:
            s, c = _leaf(ref)
            items = order[s:s + c]
            seen[items] += 1
            assert np.all(lo[items] >= parent[0]) and np.all(hi[items] <= parent[1])
    assert len(lo) == 1 or np.all(seen == 1)
    return need


def wide_order_reference(wide):
    """``WideBvh.order`` in numpy: per octant, slots by group (empty, inner, leaf), then
    farthest first by the corner the octant's rays reach first, ties by slot."""
    box = wide.planes.reshape(-1, 6, BVH_WIDTH).astype(np.float64)
    group = np.where(wide.child == 0, 0, np.where(wide.child > 0, 1, 2))
    words = np.zeros((len(wide.child), 8), dtype=np.int64)
    for octant in range(8):
        corner = [-box[:, 3 + a] if octant >> a & 1 else box[:, a] for a in range(3)]
        key = corner[0] + corner[1] + corner[2]
        order = np.lexsort((-key, group), axis=1)
        for q in range(BVH_WIDTH):
            words[:, octant] |= order[:, q].astype(np.int64) << (ORDER_BITS * q)
    return words.astype(np.int32)


def triangle_sets():
    ico = trimesh.creation.icosphere(5)
    yield "icosphere5", ico.vertices[ico.faces]
    rng = np.random.default_rng(2)
    yield "soup", rng.random((3000, 3, 3)) * 2 - 1
    one = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0]]], float)
    yield "one", one
    yield "two", np.concatenate([one, one + 2])
    yield "1000 copies (equal centroids)", np.repeat(one, 1000, axis=0)
    k = np.arange(30)
    s = 2.0 ** -k
    line = np.stack([np.stack([s, -s, -s], 1), np.stack([s, s, -s], 1), np.stack([s, 0 * s, s], 1)], 1)
    yield "exponential line", np.concatenate([line, -line])


@pytest.mark.parametrize("name,tri", list(triangle_sets()), ids=[n for n, _ in triangle_sets()])
def test_tree_invariants(name, tri):
    lo, hi = padded_boxes(tri, float(np.linalg.norm(tri.max((0, 1)) - tri.min((0, 1)))) or 1.0)
    b = bvh_build.build(lo, hi)
    assert sorted(b.order.tolist()) == list(range(len(tri)))
    depth = walk_binary(b, lo, hi)
    assert depth <= b.depth < TRAVERSAL_STACK - 1
    wide = bvh_build.collapse_wide(b.nodes)
    assert wide.stack_need == walk_wide(wide, b.order, lo, hi) and wide.stack_need <= WIDE_STACK
    # the order words: one permutation of the slots per node and octant, as the numpy reference
    words = wide.order.reshape(-1, 8)
    assert np.array_equal(words, wide_order_reference(wide))
    for octant in range(8):
        perm = np.stack([(words[:, octant] >> (ORDER_BITS * q)) & (BVH_WIDTH - 1) for q in range(BVH_WIDTH)], axis=1)
        assert np.array_equal(np.sort(perm, axis=1), np.tile(np.arange(BVH_WIDTH), (len(perm), 1)))


def _scenes():
    rng = np.random.default_rng(5)
    v = rng.random((1500, 3)) * 2 - 1
    yield "soup", mesh_scene(v, np.arange(1500).reshape(500, 3))
    ico = trimesh.creation.icosphere(4)
    yield "icosphere", mesh_scene(ico.vertices, ico.faces)
    yield "cornell", raytrace.load_scene(shipped_scene("cornell_box.toml"))


@pytest.mark.parametrize("name,scene", list(_scenes()), ids=[n for n, _ in _scenes()])
def test_any_hit_agrees_with_embree_occluded(name, scene, report):
    scene = raytrace.load_scene(scene)
    accel = Accel(scene, "cpu")
    o, d = camera_and_random_rays(scene, accel, 20000, seed=3)
    rng = np.random.default_rng(7)
    tmax = rng.random(len(o)) * accel.extent
    ours = raytrace.occluded(scene, o, d, tmax, accel=accel)
    emb = EmbreeReference((scene.triangles - accel.center).astype(np.float32))
    ol, dl = accel.to_local(o), d.astype(np.float32)
    ref = emb.scene.run(ol, dl, dists=tmax.astype(np.float32), query="OCCLUDED") != -1
    # where they differ, the closest hit must lie within float32 reach of tmax (a boundary case)
    hits = raytrace.trace(scene, o, d, accel=accel)
    near_end = np.abs(hits["t"] - tmax) <= 1e-4 * accel.extent
    bad = (ours != ref) & ~near_end
    report(f"any-hit {name}: {len(o)} rays, ours occluded {ours.sum()}, Embree {ref.sum()}, "
           f"differ {(ours != ref).sum()} (all within reach of tmax: {not bad.any()})")
    assert not bad.any()
    # and any-hit agrees with our own closest hit
    assert np.array_equal(ours[~near_end], (hits["t"] < tmax)[~near_end])


def test_rays_with_zero_or_non_finite_components_are_rejected():
    scene = mesh_scene(*(lambda m: (m.vertices, m.faces))(trimesh.creation.box()))
    accel = Accel(raytrace.load_scene(scene), "cpu")
    o = np.zeros((3, 3))
    for d in (np.array([[1.0, 0, 0], [0, 0, 0], [0, 1.0, 0]]), np.array([[1.0, 0, 0], [np.nan, 0, 0], [0, 1.0, 0]])):
        for fn in (raytrace.trace, raytrace.occluded):
            with pytest.raises(ValueError):
                fn(scene, o, d, accel=accel)
    with pytest.raises(ValueError):
        raytrace.trace(scene, np.array([[np.inf, 0, 0]]), np.array([[1.0, 0, 0]]), accel=accel)


def test_a_shared_origin_or_direction_gives_the_same_hits_as_repeated_rows():
    """One origin (camera rays) or one direction (parallel rays), as (3,), (1, 3) or a
    ``np.broadcast_to`` view, is read as one row by the kernels: same answers as n copies."""
    scene = raytrace.load_scene(shipped_scene("cornell_box.toml"))
    accel = Accel(scene, "cpu")
    rng = np.random.default_rng(11)
    n = 3000
    lo, hi = scene.bounds
    p = lo + rng.random(3) * (hi - lo)
    d = rng.normal(size=(n, 3))
    full = raytrace.trace(scene, np.tile(p, (n, 1)), d, accel=accel)
    for shared in (p, p[None], np.broadcast_to(p, (n, 3))):
        got = raytrace.trace(scene, shared, d, accel=accel)
        for k in full:
            assert np.array_equal(got[k], full[k]), k
        assert np.array_equal(raytrace.occluded(scene, shared, d, accel=accel), full["t"] < np.inf)
    o = lo + rng.random((n, 3)) * (hi - lo)
    one = rng.normal(size=3)
    full = raytrace.trace(scene, o, np.tile(one, (n, 1)), accel=accel)
    got = raytrace.trace(scene, o, np.broadcast_to(one, (n, 3)), accel=accel)
    assert all(np.array_equal(got[k], full[k]) for k in full)
    with pytest.raises(ValueError):
        raytrace.trace(scene, o[:2], d[:3], accel=accel)
    for bad in (o[:, :2], np.zeros(4), np.broadcast_to(np.zeros(2), (n, 2))):
        with pytest.raises(ValueError, match="origins must be"):
            raytrace.trace(scene, bad, d, accel=accel)


def test_depth_cap_halves_ranges(monkeypatch):
    """Past SAH_DEPTH_MAX the builder halves ranges, so the depth stays within cap + log2(n)."""
    ico = trimesh.creation.icosphere(4)
    tri = ico.vertices[ico.faces]
    lo, hi = padded_boxes(tri, 2.0)
    monkeypatch.setattr(bvh_build, "SAH_DEPTH_MAX", 2)
    b = bvh_build.build(lo, hi)
    assert walk_binary(b, lo, hi) <= 2 + int(np.ceil(np.log2(len(tri))))
    wide = bvh_build.collapse_wide(b.nodes)
    assert walk_wide(wide, b.order, lo, hi) == wide.stack_need


def test_collapse_on_every_core_makes_the_serial_tree(monkeypatch):
    """The collapse's subtrees made depth first on two cores give, node for node from the root, the
    wide nodes (boxes, leaves, inner slots) of the one-thread breadth-first collapse, with the same
    stack need and order words; the numbers its blocks left unused are empty nodes nobody refers to."""
    ico = trimesh.creation.icosphere(5)
    tri = ico.vertices[ico.faces]
    lo, hi = padded_boxes(tri, 2.0)
    b = bvh_build.build(lo, hi)
    with using_threads(1):
        serial = bvh_build.collapse_wide(b.nodes)
    monkeypatch.setattr(bvh_build, "COLLAPSE_PARALLEL_MIN", 0)
    monkeypatch.setattr(bvh_build, "COLLAPSE_WAITING", 4)
    with using_threads(2):
        par = bvh_build.collapse_wide(b.nodes)
    assert par.stack_need == serial.stack_need == walk_wide(par, b.order, lo, hi)
    sp, pp = serial.planes.reshape(-1, 6, BVH_WIDTH), par.planes.reshape(-1, 6, BVH_WIDTH)
    reached = np.zeros(len(par.child), bool)
    pairs = [(0, 0)]
    while pairs:
        s, p = pairs.pop()
        reached[p] = True
        assert np.array_equal(sp[s], pp[p])
        cs, cp = serial.child[s], par.child[p]
        assert np.array_equal(cs > 0, cp > 0) and np.array_equal(cs[cs <= 0], cp[cp <= 0])
        pairs += [(int(x), int(y)) for x, y in zip(cs[cs > 0], cp[cp > 0])]
    assert reached.sum() == len(serial.child) < len(par.child)
    assert not par.child[~reached].any()
    assert np.array_equal(par.order.reshape(-1, 8)[reached], wide_order_reference(par)[reached])
    assert len(np.unique(par.child[par.child > 0])) == len(serial.child) - 1
