"""Tests for the radiosity linear solvers in radiosity.solver."""

import numpy as np
import pytest

from radiosity.analytic import furnace_radiosity, parallel_rectangles, perpendicular_rectangles
from radiosity.solver import energy_balance, reciprocity_error, row_sum_error, solve
from radiosity_scenes import closed_reciprocal_F

METHODS = ["direct", "jacobi", "gauss-seidel", "progressive"]


def cube_F(normalise=True):
    """Unit cube, one patch per face; faces 2k and 2k+1 are opposite."""
    F = np.full((6, 6), perpendicular_rectangles(1, 1, 1))
    np.fill_diagonal(F, 0.0)
    for k in range(3):
        F[2 * k, 2 * k + 1] = F[2 * k + 1, 2 * k] = parallel_rectangles(1, 1, 1)
    if normalise:
        F /= F.sum(axis=1, keepdims=True)
    return F


def test_cube_form_factors_are_nearly_closed():
    assert row_sum_error(cube_F(normalise=False)) < 1e-5
    assert row_sum_error(cube_F()) < 1e-14
    assert reciprocity_error(cube_F(), np.ones(6)) < 1e-14


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("r", [0.5, 0.9, 0.99])
def test_white_furnace(method, r):
    F = cube_F()
    rho = np.full((6, 3), r)
    E = np.tile([1.0, 0.5, 2.0], (6, 1))
    tol = 1e-7
    sol = solve(F, rho, E, method=method, tol=tol, max_iters=200000)
    assert sol.converged and sol.residual <= tol
    assert sol.method == method
    # error bound: |B - B*| <= residual * max(E) / (1 - rho), i.e. relative <= tol * max(E)/E
    exact = furnace_radiosity(rho, E)
    bound = tol * E.max() / (1.0 - r) + 1e-12 * exact
    assert np.all(np.abs(sol.B - exact) <= bound)
    assert len(sol.residual_history) >= 1 and sol.residual_history[-1] == sol.residual


@pytest.mark.parametrize("method", ["jacobi", "gauss-seidel", "progressive"])
def test_not_converged_is_reported(method):
    # 120 patches, one emitter: progressive needs more than 50 shots even with its ambient correction
    # (on the 6-face cube it converges to 1e-8 in 9)
    F, A = closed_reciprocal_F(120, seed=1)
    rho = np.full((120, 3), 0.999)
    E = np.zeros((120, 3))
    E[0] = 1.0
    sol = solve(F, rho, E, method=method, tol=1e-8, max_iters=50, areas=A)
    assert not sol.converged
    assert sol.iterations == 50
    assert sol.residual > 1e-8
    assert len(sol.residual_history) == 50


@pytest.mark.parametrize("method", ["jacobi", "gauss-seidel", "progressive"])
def test_iterative_equals_direct_and_energy_balances(method):
    F, A = closed_reciprocal_F(120, seed=3)
    rng = np.random.default_rng(4)
    rho = rng.uniform(0.2, 0.9, (120, 3))
    E = np.zeros((120, 3))
    E[:5] = rng.uniform(1.0, 10.0, (5, 3))  # a few emitters
    direct = solve(F, rho, E, method="direct")
    assert direct.iterations == 1 and direct.converged and direct.residual < 1e-12
    sol = solve(F, rho, E, method=method, tol=1e-10, max_iters=100000, areas=A)
    assert sol.converged
    np.testing.assert_allclose(sol.B, direct.B, rtol=1e-6, atol=1e-6 * E.max())
    bal = energy_balance(F, rho, E, sol.B, A)
    assert bal["relative_error"] < 1e-6
    np.testing.assert_allclose(bal["power_emitted"], (A[:, None] * E).sum(axis=0))


def test_energy_balance_detects_wrong_solution():
    F, A = closed_reciprocal_F(40, seed=5)
    rho = np.full((40, 3), 0.5)
    E = np.zeros((40, 3))
    E[0] = 1.0
    B = solve(F, rho, E, method="direct").B
    assert energy_balance(F, rho, E, 1.1 * B, A)["relative_error"] > 1e-2


def test_progressive_with_row_provider_and_no_F():
    F, A = closed_reciprocal_F(80, seed=7)
    rho = np.full((80, 3), 0.7)
    E = np.zeros((80, 3))
    E[3] = [5.0, 4.0, 3.0]
    calls = []

    def rows(i):
        calls.append(i)
        return F[i].copy()

    sol = solve(None, rho, E, method="progressive", tol=1e-9, max_iters=100000, areas=A, row_provider=rows)
    assert sol.converged and len(calls) == sol.iterations
    assert calls[0] == 3  # the only emitter shoots first
    np.testing.assert_allclose(sol.B, solve(F, rho, E, method="direct").B, rtol=1e-6, atol=1e-8)
    assert sol.ambient is not None and sol.ambient.shape == (3,)


def test_progressive_shoots_cohens_ambient_into_B():
    F = cube_F()
    rho = np.full((6, 3), 0.8)
    E = np.zeros((6, 3))
    E[0] = 1.0
    sol = solve(F, rho, E, method="progressive", max_iters=1, areas=np.ones(6))
    assert sol.iterations == 1 and not sol.converged
    # one shot from face 0 leaves rho * F_0j on the others and E on face 0; the ambient
    # correction then shoots Cohen's ambient, mean unshot / (1 - mean rho) = 0.8 / 6 / 0.2, from
    # every face, which adds rho times it to every B (the rows sum to 1)
    expected = rho * F[0][:, None] + 0.8 * (0.8 / 6 / 0.2)
    expected[0] += 1.0
    np.testing.assert_allclose(sol.B, expected, rtol=1e-12)
    # what is left unshot then has no mean: Cohen's estimate of what is missing is 0
    np.testing.assert_allclose(sol.ambient, 0.0, atol=1e-12)


def test_progress_callback_and_bad_arguments():
    seen = []
    solve(cube_F(), np.full((6, 3), 0.9), np.ones((6, 3)), method="jacobi", tol=1e-12,
          max_iters=1000, progress=lambda it, r: seen.append((it, r)))
    assert len(seen) >= 2 and all(np.isfinite(r) for _, r in seen)
    assert [it for it, _ in seen] == sorted(it for it, _ in seen)
    with pytest.raises(ValueError):
        solve(cube_F(), 0.5 * np.ones((6, 3)), np.ones((6, 3)), method="nope")
    with pytest.raises(ValueError):
        solve(None, 0.5 * np.ones((6, 3)), np.ones((6, 3)), method="jacobi")
