"""Tests for the closed-form form factors in radiosity.analytic."""

import numpy as np
import pytest

from radiosity.analytic import (
    coaxial_disks,
    furnace_radiosity,
    parallel_rectangles,
    perpendicular_rectangles,
    point_to_polygon,
)


@pytest.mark.parametrize("a, b, c, F", [(1, 1, 1, 0.199825), (2, 2, 1, 0.415253), (2, 3, 1, 0.475576)])
def test_parallel_rectangles_known_values(a, b, c, F):
    assert parallel_rectangles(a, b, c) == pytest.approx(F, abs=1e-5)
    # only the ratios matter
    assert parallel_rectangles(3 * a, 3 * b, 3 * c) == pytest.approx(F, abs=1e-5)


@pytest.mark.parametrize("l, w, h, F", [(1, 1, 1, 0.200044), (1, 2, 2, 0.149300), (1, 0.5, 1, 0.292373)])
def test_perpendicular_rectangles_known_values(l, w, h, F):
    assert perpendicular_rectangles(l, w, h) == pytest.approx(F, abs=1e-5)


@pytest.mark.parametrize("l, w, h", [(1, 0.5, 1), (2, 1, 3), (0.3, 2, 0.7)])
def test_perpendicular_rectangles_reciprocity(l, w, h):
    A1, A2 = l * w, l * h
    assert A1 * perpendicular_rectangles(l, w, h) == pytest.approx(A2 * perpendicular_rectangles(l, h, w), rel=1e-12)


@pytest.mark.parametrize("ri, rj, L, F", [(1, 1, 1, 0.381966), (0.1, 0.2, 0.5, 0.133931)])
def test_coaxial_disks_known_values(ri, rj, L, F):
    assert coaxial_disks(ri, rj, L) == pytest.approx(F, abs=1e-5)


def test_coaxial_disks_reciprocity():
    ri, rj, L = 0.3, 0.8, 0.6
    assert ri**2 * coaxial_disks(ri, rj, L) == pytest.approx(rj**2 * coaxial_disks(rj, ri, L), rel=1e-12)


SQ = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)


@pytest.mark.parametrize("p, F", [((0, 0, 1), 0.138532), ((0.5, 0.5, 1), 0.239456)])
def test_point_to_polygon_known_values(p, F):
    # receiver facing the square from above (normal -z), and from below (+z)
    assert point_to_polygon(p, (0, 0, -1), SQ) == pytest.approx(F, abs=1e-5)
    q = (p[0], p[1], -p[2])
    assert point_to_polygon(q, (0, 0, 1), SQ[::-1]) == pytest.approx(F, abs=1e-5)


def test_point_to_polygon_integrates_to_parallel_rectangles():
    # F_12 = (1/A_1) * integral over rectangle 1 of F_dA->rect2, midpoint rule.
    a, b, c, m = 1.0, 2.0, 1.0, 40
    rect2 = np.array([[0, 0, c], [a, 0, c], [a, b, c], [0, b, c]])
    xs = (np.arange(m) + 0.5) * a / m
    ys = (np.arange(2 * m) + 0.5) * b / (2 * m)
    vals = [point_to_polygon((x, y, 0.0), (0, 0, 1), rect2) for x in xs for y in ys]
    assert np.mean(vals) == pytest.approx(parallel_rectangles(a, b, c), abs=1e-3)


def test_point_to_polygon_degenerate_is_finite():
    for p in [(0, 0, 0), (0.5, 0, 0), (1, 1, 0), (2, 0, 0)]:  # vertex, edge, vertex, edge line
        for n in [(0, 0, 1), (0, 1, 0), (1, 0, 0)]:
            f = point_to_polygon(p, n, SQ)
            assert np.isfinite(f) and 0.0 <= f <= 1.0


def test_furnace_radiosity():
    assert furnace_radiosity(0.5, 2.0) == pytest.approx(4.0)
    np.testing.assert_allclose(furnace_radiosity(np.array([0.0, 0.9]), 1.0), [1.0, 10.0])
