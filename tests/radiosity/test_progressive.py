"""Progressive refinement converges at high reflectance (radiosity.solver, method "progressive").

Plain shooting loses only the share 1 − ρ of the unshot power per bounce: on the 300-patch
inward box at ρ = 0.99 it was still at residual 0.87 (B 67 % low) after 20·P shots. With the
ambient correction it must reach tol 1e-4 within 20·P shots and report the true residual.
"""
import numpy as np
import pytest
import trimesh

import radiosity
from radiosity.analytic import furnace_radiosity
from radiosity.solver import solve
from radiosity_scenes import closed_reciprocal_F

CAM = {"position": [0, 0, 5], "look_at": [0, 0, 0]}


def inward_box(**mat):
    box = trimesh.creation.box()
    return {"camera": CAM, "materials": {"w": mat},
            "objects": [{"name": "box", "type": "mesh", "material": "w", "vertices": box.vertices.tolist(),
                         "faces": box.faces[:, ::-1].tolist()}]}


def true_residual(F, rho, E, B):
    return float(np.abs(E + rho * (F @ B) - B).max() / E.max())


@pytest.fixture(scope="module")
def box_F():
    pt, F, _ = radiosity.form_factors(inward_box(kd=0.5, emission=1.0), max_patch_area=0.02)
    assert pt.count == 300 and np.abs(F.sum(axis=1) - 1).max() < 1e-6
    return pt, F


@pytest.mark.parametrize("rho", [0.9, 0.99, 0.999])
def test_furnace_progressive_within_20P_shots(rho):
    L = 0.3
    sol = radiosity.solve(inward_box(kd=rho, emission=L), max_patch_area=0.02, solver="progressive",
                          tol=1e-4, max_iters=100000)
    s, P = sol.stats, sol.stats["patches"]
    assert s["converged"] and s["iterations"] <= 20 * P
    res = true_residual(sol.F, sol.rho, sol.E, sol.B)
    assert s["residual"] == pytest.approx(res, rel=1e-9) and res <= 1e-4
    exact = furnace_radiosity(rho, np.pi * L)
    rows = sol.F.sum(axis=1)
    delta, q = float(np.abs(rows - 1).max()), rho * float(rows.max())
    # residual bound plus the row-sum error's first-order effect (as tests/hard_cases)
    err = float(np.abs(sol.B / exact - 1).max())
    assert err <= res * (1 - rho) / (1 - q) + 2 * delta * rho / (1 - rho) + 1e-9


@pytest.mark.parametrize("rho_max", [0.9, 0.99])
def test_few_emitters_high_reflectance_match_direct(box_F, rho_max):
    """Four emitting patches, ρ random in [ρ_max/2, ρ_max] per patch and channel."""
    pt, F = box_F
    P = pt.count
    rng = np.random.default_rng(1)
    rho = rng.uniform(rho_max / 2, rho_max, (P, 3))
    E = np.zeros((P, 3))
    E[:4] = [10.0, 5.0, 1.0]
    tol = 1e-6
    sol = solve(F, rho, E, method="progressive", tol=tol, max_iters=20 * P, areas=pt.area)
    assert sol.converged and sol.iterations <= 20 * P
    assert sol.residual == pytest.approx(true_residual(F, rho, E, sol.B), rel=1e-9)
    direct = solve(F, rho, E, method="direct").B
    q = float((rho * F.sum(axis=1)[:, None]).max())
    assert np.abs(sol.B - direct).max() <= sol.residual * E.max() / (1 - q) * (1 + 1e-6)


def test_row_provider_high_reflectance():
    """Only rows at hand (O(n) memory): every patch shoots once first, so that the ambient
    correction reaches them all; then it converges like the dense case. (The box's F is not
    reciprocal enough for this: its rows give F_ji with row sums 0.87 to 1.10.)"""
    P = 300
    F, A = closed_reciprocal_F(P, seed=2)
    rho = np.full((P, 3), 0.99)
    E = np.zeros((P, 3))
    E[7] = [1.0, 2.0, 3.0]
    calls = []

    def rows(i):
        calls.append(i)
        return F[i].copy()

    sol = solve(None, rho, E, method="progressive", tol=1e-6, max_iters=20 * P, areas=A, row_provider=rows)
    assert sol.converged and sol.iterations <= 20 * P and len(calls) == sol.iterations
    assert calls[0] == 7 and sorted(set(calls[:P])) == list(range(P))
    direct = solve(F, rho, E, method="direct").B
    assert np.abs(sol.B - direct).max() <= 1e-6 * E.max() / (1 - 0.99) * 1.01
