"""Hard case 5, radiosity: touching and tiny patches, areas differing by 1e6, a furnace at
ρ = 0.999, and light leaking under a block standing on the floor.

Form factors here are the default ``analytic`` method: for each of ``samples`` points p on the
emitting patch i, Lambert's point-to-polygon form factor to patch j (clipped to i's front
half-space), times one visibility ray; averaged over the points. The Lambert term is exact for
the receiver, so everything that is estimated is the integral over the *emitter*.
"""
import numpy as np
import pytest
import trimesh

import radiosity
from radiosity import analytic
from radiosity.form_factors import sample_points
from radiosity.balance import reciprocity_total
from raytrace.scene.model import shipped_scene
from raytrace.scene.loading import load_scene
from radiosity_scenes import CAM, object_ff, plates, quad


def exchange(pt, F, a, b):
    """(A_a·F_ab, A_b·F_ba) summed over the two objects' patches: equal by reciprocity."""
    ia, ib = pt.object == a, pt.object == b
    return ((pt.area[ia, None] * F[np.ix_(ia, ib)]).sum(), (pt.area[ib, None] * F[np.ix_(ib, ia)]).sum())


# -- touching and tiny patches -----------------------------------------------------------------------

EDGE_PLATE = quad("b", [{"rotate": [1, 0, 0], "degrees": -90}, {"translate": [0, -0.5, 0.5]}])


def small_square_on_edge(h):
    """An h × h square standing on the unit plate's edge (y = −0.5), facing +y, touching along h."""
    return quad("s", [{"rotate": [1, 0, 0], "degrees": -90}, {"translate": [0.1, -0.5, h / 2]}], size=(h, h))


def test_touching_patches_are_finite_and_reciprocal(report):
    """Two unit plates at right angles sharing an edge: patches along the edge touch, where the
    point-to-point kernel cos·cos/(π r²) is singular. Measured (max_patch_area 0.005, 4 samples):
    F_ab − exact = 1.6e-4, object-level reciprocity 3.7e-4, Σ|A_i F_ij − A_j F_ji| / Σ A_i F_ij
    = 0.073 (per-pair sampling noise of 4 points; it falls with more samples, see
    tests/radiosity/test_radiosity_pipeline.py). Asserted: 1e-3, 1e-3 and 0.1."""
    pt, F, _ = radiosity.form_factors(plates(quad("a", []), EDGE_PLATE), max_patch_area=0.005, samples=4)
    assert np.isfinite(F).all() and F.min() >= 0 and F.sum(axis=1).max() <= 1 + 1e-4
    f_ab, f_ba = object_ff(pt, F, 0, 1), object_ff(pt, F, 1, 0)
    exact = analytic.perpendicular_rectangles(1, 1, 1)
    recip = abs(f_ab - f_ba) / exact            # equal areas: A_a F_ab = A_b F_ba ⇔ F_ab = F_ba
    total = reciprocity_total(F, pt.area)
    report(f"touching plates: {pt.count} patches, F_ab {f_ab:.6f} F_ba {f_ba:.6f} exact {exact:.6f}, "
           f"object reciprocity {recip:.1e}, total reciprocity {total:.3f}, max F {F.max():.3f}")
    assert abs(f_ab - exact) < 1e-3 and abs(f_ba - exact) < 1e-3
    assert recip < 1e-3 and total < 0.1

    # tiny patches touching a large one: finite and bounded too
    for h in (1e-2, 1e-3):
        pt, F, _ = radiosity.form_factors(plates(quad("a", []), small_square_on_edge(h)), samples=4)
        assert np.isfinite(F).all() and F.min() >= 0 and F.sum(axis=1).max() <= 1 + 1e-4


def test_tiny_patch_touching_a_large_one_is_reciprocal(report):
    h = 1e-2
    pt, F, _ = radiosity.form_factors(plates(quad("a", []), small_square_on_edge(h)), samples=4)
    g_ab, g_ba = exchange(pt, F, 0, 1)
    report(f"tiny square touching plate: A_a F_ab {g_ab:.4g}, A_b F_ba {g_ba:.4g}, "
           f"reciprocity {abs(g_ab - g_ba) / g_ba:.2f}")
    assert abs(g_ab - g_ba) / g_ba < 0.05


def tiny_above_plate(side):
    """A side × side square 1 above the unit plate, facing it, off-centre."""
    return quad("t", [{"rotate": [1, 0, 0], "degrees": 180}, {"translate": [0.2, 0.1, 1]}], size=(side, side))


def lambert64(p, n, tri):
    """Lambert's point-to-triangle form factor in float64 (the reference for the kernel's float32)."""
    s = 0.0
    for k in range(3):
        ra, rb = tri[k] - p, tri[(k + 1) % 3] - p
        c = np.cross(ra, rb)
        cl = np.linalg.norm(c)
        s += np.arctan2(cl, ra @ rb) * (n @ c) / cl
    return abs(s) / (2 * np.pi)


def test_patch_areas_differing_by_1e6_are_reciprocal(report):
    """The unit plate as two patches of area 0.5 and a 1e-3 square (patches of 5e-7) one unit above
    it. F_square→plate is exact per point; F_plate→square averages the smooth cos·cos/r² over the big
    patch, here with 256 points: measured reciprocity 1.9e-3 (≤ 1.9e-3 over 5 seeds; with 16
    points 3e-3–2.4e-2, with the default 4 up to 6 %: the sampling of the big patch, which falls
    as the points increase). Asserted < 1e-2."""
    pt, F, _ = radiosity.form_factors(plates(quad("a", []), tiny_above_plate(1e-3)), max_patch_area=1.0, samples=256)
    ratio = pt.area[pt.object == 0].min() / pt.area[pt.object == 1].max()
    g_at, g_ta = exchange(pt, F, 0, 1)
    report(f"areas ×{ratio:.3g}: A_a F_at {g_at:.5g}, A_t F_ta {g_ta:.5g}, reciprocity {abs(g_at - g_ta) / g_ta:.1e}")
    assert ratio >= 1e6 * (1 - 1e-9)
    assert np.isfinite(F).all()
    assert abs(g_at - g_ta) / g_ta < 1e-2


def test_small_far_patch_is_reciprocal(report):
    pt, F, _ = radiosity.form_factors(plates(quad("a", []), tiny_above_plate(1e-4)), max_patch_area=0.01, samples=16)
    ia, it = np.flatnonzero(pt.object == 0), np.flatnonzero(pt.object == 1)
    ratio = pt.area[ia].min() / pt.area[it].max()
    g_at, g_ta = exchange(pt, F, 0, 1)
    pts = sample_points(pt, 16, 0)   # the kernel's sample points (form_factors' default seed)
    g64 = sum(pt.area[i] * np.mean([lambert64(pts[i, k], pt.normal[i], pt.corners[j]) for k in range(16)])
              for i in ia for j in it)
    report(f"small far patch, areas ×{ratio:.3g}: A_a F_at {g_at:.5g} (float64 Lambert on the same points "
           f"{g64:.5g}), A_t F_ta {g_ta:.5g}: reciprocity {abs(g_at - g_ta) / g_ta:.1e}, "
           f"float64 {abs(g64 - g_ta) / g_ta:.1e}")
    assert ratio > 1e6
    assert abs(g_at - g_ta) / g_ta < 1e-2


# -- the furnace at ρ = 0.999 -----------------------------------------------------------------------

RHO, L_EMIT, TOL = 0.999, 0.3, 1e-6


def inward_box(**mat):
    box = trimesh.creation.box()
    return {"camera": CAM, "materials": {"w": mat},
            "objects": [{"name": "box", "type": "mesh", "material": "w", "vertices": box.vertices.tolist(),
                         "faces": box.faces[:, ::-1].tolist()}]}


def furnace(solver, max_iters):
    return radiosity.solve(inward_box(kd=RHO, emission=L_EMIT), max_patch_area=0.5, solver=solver,
                           tol=TOL, max_iters=max_iters)


def true_residual(sol):
    """max |E + ρ·F·B − B| / max E: the residual of the system the solution claims to solve."""
    return float(np.abs(sol.E + sol.rho * (sol.F @ sol.B) - sol.B).max() / sol.E.max())


SOLVERS = ["direct", "jacobi", "gauss-seidel", "progressive"]


@pytest.mark.parametrize("solver", SOLVERS)
def test_furnace_rho_0999_converges_or_says_so(solver, report):
    """Closed inward-facing cube, ρ = 0.999, emission L: B = πL/(1 − ρ) everywhere. Either the
    solver says converged and then (a) the true residual is within its tolerance and (b) B is
    within residual·(1−ρ)/(1−q) + 2δρ/(1−ρ) of the exact value, δ the largest |row sum − 1| of F
    (its first-order effect, ×2), q = ρ·max row sum; or it stops at the cap and says
    converged=False with residual > tol."""
    sol = furnace(solver, max_iters=100000)
    s = sol.stats
    exact = np.pi * L_EMIT / (1 - RHO)
    rows = sol.F.sum(axis=1)
    delta, q = float(np.abs(rows - 1).max()), RHO * float(rows.max())
    err = float(np.abs(sol.B / exact - 1).max())
    res = true_residual(sol)
    report(f"furnace ρ={RHO} {solver:12s}: converged {s['converged']} after {s['iterations']} "
           f"iterations, reported residual {s['residual']:.2e}, true {res:.2e}, |B/exact − 1| {err:.1e}")
    assert s["closed"]
    if s["converged"]:
        assert res <= TOL * (1 + 1e-6)
        assert err <= s["residual"] * (1 - RHO) / (1 - q) + 2 * delta * RHO / (1 - RHO) + 1e-9
    else:
        assert s["iterations"] == 100000 and s["residual"] > TOL


@pytest.mark.parametrize("solver", ["jacobi", "gauss-seidel", "progressive"])
def test_furnace_at_the_iteration_cap_says_not_converged(solver):
    cap = 5 if solver == "progressive" else 50   # progressive converges in 20 shots here
    sol = furnace(solver, max_iters=cap)
    s = sol.stats
    assert not s["converged"] and s["iterations"] == cap and s["residual"] > TOL
    assert s["residual"] == pytest.approx(true_residual(sol), rel=1e-9)   # the true residual, for all


# -- light leaking under the blocks ----------------------------------------------------------------

@pytest.fixture(scope="module")
def cornell_solution():
    return radiosity.solve(shipped_scene("cornell_box_classic.toml"))


def footprint_contains(block_vertices, points_xz):
    """Points (n, 2) strictly inside the convex footprint (y = 0 vertices) of a block."""
    fp = np.unique(block_vertices[np.abs(block_vertices[:, 1]) < 1e-9][:, [0, 2]], axis=0)
    c = fp.mean(axis=0)
    fp = fp[np.argsort(np.arctan2(fp[:, 1] - c[1], fp[:, 0] - c[0]))]
    side = []
    for a, b in zip(fp, np.roll(fp, -1, axis=0)):
        side.append((b[0] - a[0]) * (points_xz[:, 1] - a[1]) - (b[1] - a[1]) * (points_xz[:, 0] - a[0]))
    side = np.array(side)
    return np.all(side > 0, axis=0) | np.all(side < 0, axis=0)


@pytest.mark.parametrize("block", ["short_block", "tall_block"])
def test_no_light_leaks_under_the_blocks(cornell_solution, block, report):
    """Floor patches entirely under a block (all three corners inside its footprint) see only the
    inside of the block, whose faces point away: B must be ≈ 0. A leak (a visibility ray slipping
    through the seam where the block's walls meet the floor, or back faces counted) lights them."""
    sol = cornell_solution
    pt = sol.patches
    scene = load_scene(shipped_scene("cornell_box_classic.toml"))
    names = [o.name for o in scene.objects]
    floor = pt.object == names.index("floor")
    verts = scene.objects[names.index(block)].vertices
    covered = floor & np.all([footprint_contains(verts, pt.corners[:, k][:, [0, 2]]) for k in range(3)], axis=0)
    mean_floor = (sol.B[floor] * pt.area[floor, None]).sum(0) / pt.area[floor].sum()
    report(f"under the {block}: {int(covered.sum())} floor patches, max B {sol.B[covered].max(axis=0)}, "
           f"mean floor B {mean_floor}")
    assert covered.sum() >= 3
    assert np.all(sol.B[covered] <= 1e-3 * mean_floor)
