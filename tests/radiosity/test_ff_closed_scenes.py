"""Form factors that are right in the near field, in closed scenes with objects in them, and across
thin gaps (the team's issue "radiosity that is right on every scene", items 4, 5 and 7).

Measured before these changes (commit 4343748) and after, with the scenes below:

* Monte Carlo furnace (closed box, ρ = 0.9): B 63 % low → exact to 1e-8; a 0.01² square 0.001 above
  a unit square: F 0.0072 → 1.0 (exact 0.999997); perpendicular plates at 16 samples 7–8 % low →
  −0.04 %.
* A unit cube in a closed 4 × 4 × 3 room (ρ = 0.9 furnace, 944 patches, 4 samples), Monte Carlo:
  floating, rows 0.649 … 1.007 → 1 exactly, B 31 % low on average → exact; standing on the floor,
  closed=False, row_sum_error None, 38 % of the power "escaped" → closed, rows 1, escaped 0,
  B within 0.3 %. Analytic: floating rows 0.989 … 1.005 → 0.994 … 1.005; standing closed=False and
  B 90 % off on the cube's bottom, 4.3 % of the power "escaped" → closed, rows 0.993 … 1.004
  (0.995 … 1.002 at 16 samples), B −0.9 % mean, 1.4 % worst, nothing escapes (a closed scene's row
  deficit is an error of F, which the energy balance now shows: 1.0 %). Then, with visibility
  weighted by the kernel and every point against every target on partly hidden pairs: standing
  0.9954 … 1.0022 at 4 samples, 0.9975 … 1.0014 at 16. Then, with agreed pairs beside a
  disagreeing one looked at again, distinct targets per sample point and partly buried patches
  found on 9·s points: at 16 samples floating 0.99916 … 1.00065, standing 0.99936 … 1.00052
  (docs/accuracy.md, "Rows in closed scenes").
* The 0.1 mm gap behind a lamp panel in a 6.9 m room: rays from the housing's face behind the panel
  reached the room through the panel (F 0.999 analytic, 0.996 Monte Carlo) → below 1e-3. Its rows
  at 16 samples, 0.833 … 1.017 from the reciprocal completion of ceiling patches beside the
  housing → 0.999 … 1.002 → 0.99987 … 1.00020.
"""
import numpy as np
import pytest
import trimesh

import radiosity
import raytrace
from radiosity import analytic
from radiosity.form_factors import compute_form_factors, scene_patches
from radiosity_scenes import CAM, gap_room, mesh, object_ff, plates, quad, room_with_cube


# -- item 4: Monte Carlo form factors in the near field ---------------------------------------------

def test_montecarlo_furnace_is_exact():
    box = trimesh.creation.box()
    scene = {"camera": CAM, "materials": {"w": {"kd": 0.9, "emission": 0.3}}, "objects": [mesh("box", box, "w", True)]}
    sol = radiosity.solve(scene, form_factors="montecarlo", max_patch_area=0.05, solver="gauss-seidel", tol=1e-8)
    assert sol.stats["closed"] and sol.stats["row_sum_error"] < 1e-6
    np.testing.assert_allclose(sol.B, np.pi * 0.3 / (1 - 0.9), rtol=1e-3)


def test_montecarlo_near_field_square():
    small = quad("s", [{"rotate": [1, 0, 0], "degrees": 180}, {"translate": [0.1, 0.2, 0.001]}], size=(0.01, 0.01))
    pt, F, _ = radiosity.form_factors(plates(quad("a", []), small), method="montecarlo", samples=16)
    assert object_ff(pt, F, 1, 0) == pytest.approx(0.999997, rel=1e-2)


def test_montecarlo_perpendicular_plates_at_16_samples():
    b = quad("b", [{"rotate": [1, 0, 0], "degrees": -90}, {"translate": [0, -0.5, 0.5]}])
    pt, F, _ = radiosity.form_factors(plates(quad("a", []), b), max_patch_area=0.005, method="montecarlo", samples=16)
    exact = analytic.perpendicular_rectangles(1, 1, 1)
    assert object_ff(pt, F, 0, 1) == pytest.approx(exact, rel=1e-2)
    assert object_ff(pt, F, 1, 0) == pytest.approx(exact, rel=1e-2)


# -- item 5: a cube in a closed room ----------------------------------------------------------------

@pytest.mark.parametrize("z", [0.7, 0.0], ids=["floating", "standing"])
def test_cube_in_a_closed_room_stays_closed(z):
    sol = radiosity.solve(room_with_cube(z), form_factors="montecarlo", max_patch_area=0.1, samples=4,
                          solver="gauss-seidel", tol=1e-8)
    s, live = sol.stats, sol.openness > 0
    assert s["closed"] and s["row_sum_error"] is not None and s["row_sum_error"] < 1e-3
    assert np.abs(sol.row_sums[live] - 1).max() < 1e-3
    assert np.asarray(s["power_escaped"]).max() <= 1e-4 * np.asarray(s["power_emitted"]).max()
    exact = np.pi * 0.3 / (1 - 0.9)
    assert abs(sol.B[live, 0].mean() / exact - 1) < 1e-3
    assert np.abs(sol.B[live, 0] / exact - 1).max() < 1e-2
    assert s["energy_relative_error"] < 1e-3
    if z == 0.0:   # the cube's bottom lies on the floor: buried
        pt = sol.patches
        bottom = (pt.object == 1) & (pt.normal[:, 2] < -0.5)
        assert (sol.openness[bottom] == 0).all()


@pytest.mark.parametrize("z", [0.7, 0.0], ids=["floating", "standing"])
def test_cube_in_a_closed_room_analytic_rows(z):
    """At the default 4 samples every row within 1e-3 of 1 (measured at seed 0: floating
    0.99914 … 1.00068, standing 0.99921 … 1.00061; over seeds 0–2 the worst rows are 8.6e-4 and
    7.9e-4). They were 0.9972 … 1.0026 and 0.9970 … 1.0023: agreed pairs beside a disagreeing one
    were looked at again by 2s rays only, which a partly hidden pair passes with probability
    v^2s + (1 − v)^2s, and each sample point of a partly hidden pair cast s rays (now K·F, 4 … 32).
    At 16 samples they were 0.9985 … 1.0015 and 0.9975 … 1.0014 before the second look, distinct
    targets per sample point and floor patches the cube covers in part found partly buried."""
    sol = radiosity.solve(room_with_cube(z), max_patch_area=0.1, solver="gauss-seidel", tol=1e-8)
    s, live = sol.stats, sol.openness > 0
    assert s["closed"] and s["row_sum_error"] < 1e-3
    assert np.abs(sol.row_sums[live] - 1).max() < 1e-3
    assert np.asarray(s["power_escaped"]).max() <= 1e-4 * np.asarray(s["power_emitted"]).max()
    assert s["energy_relative_error"] < 1e-3


def test_cube_standing_in_a_closed_room_analytic():
    sol = radiosity.solve(room_with_cube(0.0), max_patch_area=0.1, samples=4, solver="gauss-seidel", tol=1e-8)
    s, live = sol.stats, sol.openness > 0
    assert s["closed"] and s["row_sum_error"] is not None
    assert np.asarray(s["power_escaped"]).max() <= 1e-4 * np.asarray(s["power_emitted"]).max()
    # 4 samples: rows within 1e-3 (they fell to 0 on the cube's bottom; 0.9970 … 1.0023, then
    # 0.9992 … 1.0006 measured: test_cube_in_a_closed_room_analytic_rows)
    assert np.abs(sol.row_sums[live] - 1).max() < 1e-3
    exact = np.pi * 0.3 / (1 - 0.9)
    assert abs(sol.B[live, 0].mean() / exact - 1) < 2e-2 and np.abs(sol.B[live, 0] / exact - 1).max() < 3e-2


def test_patch_sealed_inside_an_object_does_not_escape():
    room = trimesh.creation.box(extents=(4, 4, 3))
    inner = trimesh.creation.box(extents=(0.2, 0.2, 0.2))
    inner.apply_translation((0.3, 0.3, 0.3))
    shell = trimesh.creation.box(extents=(1, 1, 1))
    scene = {"camera": CAM, "materials": {"w": {"kd": 0.5, "emission": 0.3}},
             "objects": [mesh("room", room, "w", True), mesh("shell", shell, "w"), mesh("inner", inner, "w")]}
    sol = radiosity.solve(scene, form_factors="montecarlo", max_patch_area=0.2, samples=4, tol=1e-8)
    s = sol.stats
    assert (sol.openness[sol.patches.object == 2] == 0).all()
    assert s["closed"] and s["row_sum_error"] < 1e-3
    assert np.asarray(s["power_escaped"]).max() <= 1e-4 * np.asarray(s["power_emitted"]).max()


# -- item 7: a 0.1 mm gap in a 6.9 m room -----------------------------------------------------------

@pytest.mark.parametrize("method", ["analytic", "montecarlo"])
def test_a_thin_gap_blocks_form_factor_rays(method):
    from raytrace.scene.loading import load_scene
    scene = load_scene(gap_room())
    pt = scene_patches(scene)
    F = compute_form_factors(scene, pt, method=method, samples=4)
    behind = (pt.object == 1) & (pt.normal[:, 2] < -0.5)     # the housing's face behind the panel
    room = pt.object == 0
    assert behind.any() and F[np.ix_(behind, room)].sum(axis=1).max() < 1e-3


@pytest.mark.parametrize("samples", [4, 16])
def test_thin_gap_room_balances(samples):
    sol = radiosity.solve(gap_room(), samples=samples, solver="gauss-seidel", tol=1e-8)
    s, live = sol.stats, sol.openness > 0
    wide = radiosity.solve(gap_room(2e-2), samples=samples, solver="gauss-seidel", tol=1e-8).stats
    assert s["closed"]
    # rows 0.833 … 1.017 before: reciprocal completion of the ceiling patches beside the housing
    # (with their whole area where part is buried; without giving back what the rest took); then
    # 0.9990 … 1.0016, now 0.9999 … 1.0002 at 16 samples, 0.9994 … 1.0005 at 4 (seeds 0–2: within
    # 7e-4; a housing point that sees the room only through the slit, row 0.01, is buried now)
    assert np.abs(sol.row_sums[live] - 1).max() < 1e-3
    # the energy balance: 6.7e-4 at 16 samples, 2.2e-3 at 4 (2.3e-3 before; its rows are within 1e-3)
    assert s["energy_relative_error"] < (1e-3 if samples == 16 else 3e-3)
    # the 0.1 mm gap lights the room as a wide one does (it was 1.4–2.8 % too bright)
    assert s["objects"]["room"]["mean_B"][0] == pytest.approx(wide["objects"]["room"]["mean_B"][0], rel=3e-3)


def test_reciprocal_completion_keeps_each_row_sum():
    from radiosity.form_factors import reciprocal_completion
    rng = np.random.default_rng(3)
    n = 30
    A = np.where(np.arange(n) < 5, 0.01, 1.0) * (1 + rng.random(n))
    F = rng.random((n, n))
    np.fill_diagonal(F, 0)
    F /= F.sum(axis=1, keepdims=True)                  # a closed scene's rows: each sums to 1
    G = reciprocal_completion(F.copy(), A)
    big, small = A[:, None] >= 4 * A[None, :], np.arange(n) < 5
    np.testing.assert_allclose(G.sum(axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(G[big], (F.T * A[None, :] / A[:, None])[big])   # the small patches' estimates
    assert big[:, small].any() and not np.allclose(G, F)


def test_classic_box_rows_do_not_exceed_one():
    """The classic Cornell box is open (its front): no row may exceed 1 by more than 1e-3 at the
    default 4 samples. The largest was 1.0045 (1.0015 at 16 samples), then 1.0020 (1.0004), now
    1.0005 (1.0002)."""
    sol = radiosity.solve(raytrace.scenes.path("cornell_box_classic"))
    assert sol.row_sums[sol.openness > 0].max() < 1 + 1e-3


# -- the analytic kernel's visibility: rounds of targets, pairs looked at again ---------------------

def box_patches():
    from raytrace.scene.loading import load_scene
    box = trimesh.creation.box(extents=(1, 2, 3))
    return scene_patches(load_scene({"camera": CAM, "materials": {"w": {"kd": 0.5}},
                                     "objects": [mesh("box", box, "w")]}), 0.05)


def test_target_rounds_continue_the_sample_points():
    from radiosity.form_factors import sample_points, target_rounds
    pt = box_patches()
    for s, count in [(4, 128), (16, 256), (32, 256)]:   # s · PER_POINT_HI, at most 256
        first = sample_points(pt, s, seed=3)
        t = target_rounds(pt, first, seed=3)
        assert t.shape == (pt.count, count, 3)
        np.testing.assert_array_equal(t[:, :s], first)
        # every target on its own patch's plane, and no two alike
        off = np.einsum("pkd,pd->pk", t - pt.corners[:, :1], pt.normal)
        assert np.abs(off).max() < 1e-9
        assert all(len(np.unique(t[i].round(12), axis=0)) == count for i in range(0, pt.count, 37))


def test_patch_neighbours_are_the_patches_sharing_a_corner():
    from radiosity.ff_refine import patch_neighbours
    pt = box_patches()
    nb = patch_neighbours(pt)
    c = pt.corners
    same = (np.linalg.norm(c[:, None, :, None] - c[None, :, None, :], axis=-1) < 1e-9).any(axis=(2, 3))
    np.fill_diagonal(same, False)
    got = np.zeros_like(same)
    rows = np.repeat(np.arange(pt.count), nb.shape[1])
    ok = nb.reshape(-1) >= 0
    got[rows[ok], nb.reshape(-1)[ok]] = True
    np.testing.assert_array_equal(got, same)
    # inside a face a corner touches 6 patches, so a patch has 12 neighbours at most
    assert 3 <= same.sum(axis=1).min() and same.sum(axis=1).max() <= 12


def test_suspect_pairs_are_the_agreed_pairs_beside_a_disagreement():
    from radiosity.ff_kernels import PAIR_MIXED, PAIR_SEEN, PAIR_UNTESTED
    from radiosity.ff_refine import patch_neighbours, suspect_pairs
    pt = box_patches()
    n, a, b = pt.count, 5, 200
    cls = np.full((n, n), PAIR_SEEN, np.int8)
    np.fill_diagonal(cls, PAIR_UNTESTED)
    cls[a, b] = cls[b, a] = PAIR_MIXED
    nb = patch_neighbours(pt)
    want = {tuple(sorted((a, int(m)))) for m in nb[b] if m >= 0} | {tuple(sorted((b, int(m)))) for m in nb[a] if m >= 0}
    want -= {(a, b)} | {(m, m) for m in range(n)}
    assert {tuple(p) for p in suspect_pairs(pt, cls).tolist()} == want
    # pairs with no rays cast (back to back) make nobody suspect
    cls[a, b] = cls[b, a] = PAIR_UNTESTED
    assert len(suspect_pairs(pt, cls)) == 0
