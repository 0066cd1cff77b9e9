"""Tests for the Warp form-factor helpers in radiosity.ff_funcs (device "cpu")."""

import numpy as np
import pytest
import warp as wp

from radiosity.analytic import point_to_polygon
from radiosity.ff_funcs import lambert_point_triangle
from radiosity.ff_visibility import pair_kernel


@wp.kernel
def _eval_kernel(
    p: wp.array(dtype=wp.vec3),
    n: wp.array(dtype=wp.vec3),
    tri: wp.array(dtype=wp.vec3),
    pj: wp.array(dtype=wp.vec3),
    nj: wp.array(dtype=wp.vec3),
    out_tri: wp.array(dtype=float),
    out_pp: wp.array(dtype=float),
):
    i = wp.tid()
    out_tri[i] = lambert_point_triangle(p[i], n[i], tri[0], tri[1], tri[2])
    out_pp[i] = pair_kernel(p[i], n[i], pj[i], nj[i])


def _run(p, n, tri, pj=None, nj=None):
    p = np.asarray(p, np.float32).reshape(-1, 3)
    n = np.asarray(n, np.float32).reshape(-1, 3)
    pj = p + 1.0 if pj is None else np.asarray(pj, np.float32).reshape(-1, 3)
    nj = n if nj is None else np.asarray(nj, np.float32).reshape(-1, 3)
    k = len(p)
    out_tri = wp.zeros(k, dtype=float, device="cpu")
    out_pp = wp.zeros(k, dtype=float, device="cpu")
    arrs = [wp.array(x, dtype=wp.vec3, device="cpu") for x in (p, n, np.asarray(tri, np.float32), pj, nj)]
    wp.launch(_eval_kernel, dim=k, inputs=arrs, outputs=[out_tri, out_pp], device="cpu")
    return out_tri.numpy().astype(np.float64), out_pp.numpy().astype(np.float64)


SQ = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], np.float64)
TRIS = (SQ[[0, 1, 2]], SQ[[0, 2, 3]])


def _square_ff(p, n):
    return sum(_run(p, n, t)[0] for t in TRIS)


@pytest.mark.parametrize("p, expected", [((0.0, 0.0, -1.0), 0.138532), ((0.5, 0.5, -1.0), 0.239456)])
def test_unit_square_oracles(p, expected):
    f = _square_ff([p], [(0, 0, 1)])[0]
    assert f == pytest.approx(expected, rel=2e-5)


def test_matches_float64_reference_for_random_points():
    rng = np.random.default_rng(1)
    p = np.column_stack([rng.uniform(-1, 2, 64), rng.uniform(-1, 2, 64), rng.uniform(-3, -0.1, 64)])
    n = np.tile([0.0, 0.0, 1.0], (64, 1))
    got = _square_ff(p, n)
    ref = np.array([point_to_polygon(q, (0, 0, 1), SQ) for q in p])
    np.testing.assert_allclose(got, ref, rtol=1e-4, atol=1e-6)


def test_finite_on_vertices_and_edges():
    # Receiver points on the square's vertices and edges, with normals in the
    # square's plane (coplanar touching) and perpendicular to it (folded).
    pts = np.array([[0, 0, 0], [1, 1, 0], [0.5, 0, 0], [0.5, 0.5, 0], [1, 0.3, 0], [0, 0.7, 0]], np.float64)
    for nrm in ([0, 0, 1], [0, 1, 0], [1, 0, 0], [0.6, 0.0, 0.8]):
        ns = np.tile(nrm, (len(pts), 1))
        for t in TRIS:
            f, _ = _run(pts, ns, t)
            assert np.all(np.isfinite(f)), (nrm, f)
            assert np.all((f >= 0.0) & (f <= 1.0 + 1e-6)), (nrm, f)


def test_pair_kernel_hand_value():
    # p at origin facing +z; q at (0, 3, 4) facing straight back at p: cos_p = 4/5, cos_q = 1, r² = 25
    d = np.array([0.0, 3.0, 4.0])
    _, f = _run([(0, 0, 0)], [(0, 0, 1)], TRIS[0], pj=[d], nj=[-d / 5.0])
    assert f[0] == pytest.approx(0.8 * 1.0 / 25.0, rel=1e-6)


def test_pair_kernel_back_facing_and_coincident_are_zero():
    p = [(0, 0, 0), (0, 0, 0), (0, 0, 0)]
    n = [(0, 0, 1)] * 3
    pj = [(0, 0, 1), (0, 0, -1), (0, 0, 0)]
    nj = [(0, 0, 1), (0, 0, 1), (0, 0, -1)]  # j faces away; i faces away; coincident
    _, f = _run(p, n, TRIS[0], pj=pj, nj=nj)
    assert np.array_equal(f, np.zeros(3))
