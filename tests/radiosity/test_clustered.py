"""Clustered form factors: nesting, pair lists, exactness when everything is near, closed forms,
and agreement with the dense matrix on the Cornell box."""
import numpy as np
import pytest

import radiosity
from radiosity import analytic
from radiosity import clustered
from radiosity import solver
from radiosity.form_factors import compute_form_factors, sample_points, scene_patches
from radiosity.patches import subdivide, subdivide_nested
from raytrace.accel.accel import Accel
from raytrace.scene.model import shipped_scene
from raytrace.scene.loading import load_scene

CAM = {"position": [0, 0, 5], "look_at": [0, 0, 0]}
FACING = [{"rotate": [1, 0, 0], "degrees": 180}, {"translate": [0, 0, 1]}]   # faces −z, 1 above


def plates(size=1.0, gap=1.0):
    facing = [{"rotate": [1, 0, 0], "degrees": 180}, {"translate": [0, 0, gap]}]
    quad = lambda name, tr: {"name": name, "type": "quad", "material": "m", "size": [size, size],  # noqa: E731
                             "transforms": tr}
    return load_scene({"camera": CAM, "materials": {"m": {"kd": 0.5}},
                       "objects": [quad("a", []), quad("b", facing)]})


def test_nested_patches_tile_their_clusters():
    rng = np.random.default_rng(3)
    V = rng.normal(size=(5, 3)) * [3, 2, 1]
    F = np.array([[0, 1, 2], [1, 3, 2], [0, 4, 1]])
    fine, cl, of = subdivide_nested(V, F, max_area=0.05, group=9)
    assert np.all(np.diff(of) >= 0), "patches of a cluster are contiguous and in cluster order"
    # areas: the patches of each cluster add up to the cluster, the clusters to the triangles
    np.testing.assert_allclose(np.bincount(of, weights=fine.area), cl.area, rtol=1e-12)
    tri = V[F]
    total = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum()
    np.testing.assert_allclose(fine.area.sum(), total, rtol=1e-12)
    assert fine.area.max() <= 0.05 * (1 + 1e-9)
    # at least as fine as the plain subdivision, and never much finer
    plain = subdivide(V, F, max_area=0.05).count
    assert plain <= fine.count <= 2 * plain
    # every patch centroid lies inside its cluster's triangle (barycentric coordinates ≥ 0)
    a, b, c = (cl.corners[of, k] for k in range(3))
    p = fine.centroid
    n = np.cross(b - a, c - a)
    for u, v in ((a, b), (b, c), (c, a)):
        assert np.all((np.cross(v - u, p - u) * n).sum(1) > 0)
    np.testing.assert_allclose(fine.normal, cl.normal[of], atol=1e-9)


def test_near_pairs_match_brute_force():
    rng = np.random.default_rng(0)
    counts = rng.integers(1, 5, size=7)
    cluster = np.repeat(np.arange(7), counts)
    near = rng.random((7, 7)) < 0.4
    np.fill_diagonal(near, False)
    src, dst, blocks = clustered.near_pairs(cluster, near)
    want = sorted((i, j) for i in range(len(cluster)) for j in range(len(cluster)) if near[cluster[i], cluster[j]])
    assert sorted(zip(src.tolist(), dst.tolist())) == want
    # the block matrix product equals the dense product of the same pairs
    n = len(cluster)
    values = rng.random(len(src))
    dense = np.zeros((n, n))
    dense[src, dst] = values
    B = rng.random((n, 3))
    np.testing.assert_allclose(clustered.near_blocks(blocks, values, n) @ B, dense @ B, rtol=1e-12)


def _both(scene, area, group, far_ratio):
    accel = Accel(scene)
    pt = scene_patches(scene, area, group=group)
    pts = sample_points(pt, 4, 0)
    C = clustered.compute(pt, pts, sample_points(pt.clusters, 4, 1), accel, far_ratio=far_ratio)
    F = compute_form_factors(scene, pt, accel=accel)   # same patches, sample points (seed 0)
    return pt, C, F


def test_all_near_equals_the_dense_matrix():
    """With an infinite far ratio every pair is near: the operator is the dense matrix (to float32
    rounding: the two kernels compile the same function separately)."""
    pt, C, F = _both(plates(), 0.02, 4, np.inf)
    assert not C.far.any()
    B = np.random.default_rng(1).random((pt.count, 3))
    np.testing.assert_allclose(C @ B, F @ B, rtol=2e-6, atol=1e-12)


def test_far_field_meets_the_parallel_plates_closed_form():
    """Two unit squares one apart: the far field alone (every pair far) and the default split both
    give the closed-form F = 0.1998 to within 1 %."""
    scene = plates()
    exact = analytic.parallel_rectangles(1, 1, 1)
    for far_ratio in (0.0, 2.0):
        pt, C, F = _both(scene, 0.005, 16, far_ratio)
        a = pt.object == 0
        ones_b = (pt.object == 1).astype(float)
        f_ab = (pt.area[a] * (C @ ones_b)[a]).sum() / pt.area[a].sum()
        assert abs(f_ab / exact - 1) < 0.01, (far_ratio, f_ab, exact)
        if far_ratio == 0.0:
            assert C.near.nonzero == 0


@pytest.fixture(scope="module")
def cornell():
    scene = load_scene(shipped_scene("cornell_box_classic.toml"))
    return (scene, radiosity.solve(scene, max_patch_area=3000.0, matrix="dense"),
            radiosity.solve(scene, max_patch_area=3000.0, matrix="clustered"))


def test_cornell_box_clustered_agrees_with_dense(cornell):
    scene, dense, clus = cornell
    assert dense.stats["matrix"] == "dense" and clus.stats["matrix"] == "clustered"
    assert clus.stats["converged"] and clus.stats["solver"] == "jacobi"
    assert "gauss-seidel needs the dense matrix" in clus.stats["notes"][0]
    assert clus.stats["clusters"] < clus.stats["patches"]
    # per-object mean radiosity (over the visible part, radiosity.openness) within 3 % (measured:
    # ≤ 2.2 %, the floor; the dense solution itself moves by 2.2 % on the floor between 884 and
    # 2,188 patches)
    for name, o in dense.stats["objects"].items():
        got = np.array(clus.stats["objects"][name]["mean_B"])
        want = np.array(o["mean_B"])
        np.testing.assert_allclose(got, want, rtol=0.03, atol=1e-3 * want.max(), err_msg=name)
    # and the rendered bakes agree to 1 % relative RMSE of linear radiance
    from radiosity.tools.bench import _render_bake
    a, b = _render_bake(scene, dense, 48, None), _render_bake(scene, clus, 48, None)
    assert np.sqrt(np.mean((a - b) ** 2) / np.mean(a ** 2)) < 0.01
    # energy: emitted = absorbed + escaped, through the operator
    assert clus.stats["energy_relative_error"] < 0.015   # measured 1.08 % (0.99 % before radiosity.openness)
    assert clus.stats["reciprocity_error"] is None


def test_operator_is_solved_by_jacobi_only(cornell):
    _, _, clus = cornell
    with pytest.raises(ValueError, match="needs the dense"):
        solver.solve(clus.F, clus.rho, clus.E, method="gauss-seidel")


def test_montecarlo_is_not_clustered():
    with pytest.raises(ValueError, match="analytically only"):
        radiosity.form_factors(plates(), 0.05, method="montecarlo", matrix="clustered")


def _occluder_scene():
    """Two facing plates with a convex box (one plane set), a many-faced sphere (box test) and a
    tilted sheet between them: every kind of blocker of radiosity.shafts."""
    quad = lambda name, size, tr: {"name": name, "type": "quad", "material": "m", "size": size,  # noqa: E731
                                   "transforms": tr}
    return load_scene({"camera": CAM, "materials": {"m": {"kd": 0.5}}, "objects": [
        quad("floor", [2, 2], []),
        quad("ceiling", [2, 2], [{"rotate": [1, 0, 0], "degrees": 180}, {"translate": [0, 0, 2]}]),
        {"name": "box", "type": "box", "material": "m", "size": [0.4, 0.4, 0.4],
         "transforms": [{"translate": [0.5, 0.5, 0.6]}]},
        {"name": "ball", "type": "icosphere", "material": "m", "radius": 0.25, "subdivisions": 2,
         "transforms": [{"translate": [-0.5, -0.4, 1.0]}]},
        quad("sheet", [0.5, 0.5], [{"rotate": [1, 1, 0], "degrees": 50}, {"translate": [-0.4, 0.5, 1.4]}]),
    ]})


@pytest.mark.parametrize("which", ["classic", "occluders"])
def test_shaft_culling_skips_only_rays_that_would_pass(which):
    """Cluster pairs that shaft culling frees of visibility rays get the form factors the rays
    would have given: the operator is the same with and without culling."""
    if which == "classic":
        scene, area = load_scene(shipped_scene("cornell_box_classic.toml")), 3000.0
    else:
        scene, area = _occluder_scene(), 0.01
    accel = Accel(scene)
    pt = scene_patches(scene, area, group=6)
    pts, cpts = sample_points(pt, 4, 0), sample_points(pt.clusters, 4, 1)
    culled = clustered.compute(pt, pts, cpts, accel, scene=scene)
    traced = clustered.compute(pt, pts, cpts, accel)
    skipped = culled.stats["cluster_pairs_without_rays"]
    assert 0 < skipped < culled.stats["cluster_pairs"], culled.stats
    B = np.random.default_rng(2).random((pt.count, 3))
    np.testing.assert_allclose(culled @ B, traced @ B, rtol=1e-12, atol=1e-15)


def _ball_and_lamp():
    return load_scene({"camera": CAM, "materials": {"m": {"kd": 0.5}, "lamp": {"kd": 0.0, "emission": 1.0}},
                       "objects": [{"name": "ball", "type": "icosphere", "material": "m", "radius": 1.0,
                                    "subdivisions": 2},
                                   {"name": "lamp", "type": "quad", "material": "lamp", "size": [1, 1],
                                    "transforms": [{"rotate": [1, 0, 0], "degrees": 180}, {"translate": [0, 0, 3]}]}]})


def test_auto_keeps_dense_where_triangles_are_too_small_to_cluster(monkeypatch):
    from radiosity import pipeline
    monkeypatch.setattr(pipeline, "DENSE_MAX_PATCHES", 10)
    ball = radiosity.solve(_ball_and_lamp(), max_patch_area=10.0)   # one patch per sphere triangle
    assert ball.stats["matrix"] == "dense" and "too small to cluster" in " ".join(ball.stats["notes"])
    box = radiosity.solve(load_scene(shipped_scene("cornell_box_classic.toml")), max_patch_area=3000.0)
    assert box.stats["matrix"] == "clustered"


def test_a_dense_matrix_that_cannot_fit_is_a_clear_error(monkeypatch):
    from radiosity import pipeline
    monkeypatch.setattr(pipeline, "physical_memory", lambda: 1 << 20)
    # 360 patches: the lamp cut in 32, the ball's 328 triangles (320 faces, 8 of them cut in two at
    # the u = 1 seam) a patch each (none is small enough to merge at 0.05)
    with pytest.raises(ValueError, match="360 patches need about 2.47 MiB for the dense form-factor matrix"):
        radiosity.solve(_ball_and_lamp(), max_patch_area=0.05)
