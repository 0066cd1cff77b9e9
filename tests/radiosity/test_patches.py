import numpy as np
import pytest

from radiosity.patches import Patches, default_max_area, subdivide

# two triangles: a unit right triangle in z=0 and a tilted larger one
V = np.array(
    [[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 1], [5, 0, 1], [2, 3, 3]], dtype=float
)
F = np.array([[0, 1, 2], [3, 4, 5]])


def _tri_area(t):
    return 0.5 * np.linalg.norm(np.cross(t[..., 1, :] - t[..., 0, :], t[..., 2, :] - t[..., 0, :]), axis=-1)


def test_area_conserved_and_limits():
    p = subdivide(V, F, max_area=0.01, max_edge=0.2)
    assert isinstance(p, Patches) and p.count == len(p.corners)
    assert np.isclose(p.area.sum(), _tri_area(V[F]).sum(), rtol=1e-12)
    assert np.allclose(p.area, _tri_area(p.corners), rtol=1e-9)
    assert np.all(p.area <= 0.01 * (1 + 1e-9))
    edges = np.linalg.norm(p.corners - np.roll(p.corners, -1, axis=1), axis=2)
    assert np.all(edges <= 0.2 * (1 + 1e-9))
    assert np.allclose(p.centroid, p.corners.mean(axis=1))


def test_k_squared_per_triangle_hand_computed():
    # unit right triangle: area 0.5, longest edge sqrt(2)
    # max_area=0.02 -> sqrt(0.5/0.02)=5 -> k=5 (exact integer must not bump to 6)
    p = subdivide(V[:3], F[:1], max_area=0.02)
    assert p.count == 25
    # edge limit dominates: sqrt(2)/0.1 = 14.14 -> k=15
    p = subdivide(V[:3], F[:1], max_area=0.02, max_edge=0.1)
    assert p.count == 225
    # no limits -> k=1, patch identical to parent
    p = subdivide(V, F)
    assert p.count == 2 and np.allclose(p.corners, V[F])


def test_parent_face_and_normals():
    p = subdivide(V, F, max_area=0.05)
    assert p.parent_face.dtype == np.int64
    k0 = int(np.ceil(np.sqrt(0.5 / 0.05)))
    k1 = int(np.ceil(np.sqrt(_tri_area(V[F[1]]) / 0.05)))
    assert np.bincount(p.parent_face).tolist() == [k0**2, k1**2]
    tri = V[F]
    n_parent = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n_parent /= np.linalg.norm(n_parent, axis=1, keepdims=True)
    assert np.allclose(p.normal, n_parent[p.parent_face])
    # winding of every sub-triangle agrees with the stored (parent) normal
    c = p.corners
    n_sub = np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0])
    n_sub /= np.linalg.norm(n_sub, axis=1, keepdims=True)
    assert np.allclose(n_sub, p.normal)
    # every patch lies inside its parent's plane
    d = np.einsum("ij,ikj->ik", p.normal, c - tri[p.parent_face][:, :1])
    assert np.allclose(d, 0.0, atol=1e-12)


def test_degenerate_dropped():
    v = np.vstack([V, [[0, 0, 0], [1, 1, 1], [2, 2, 2]]])
    f = np.vstack([F, [[0, 0, 1], [6, 7, 8]]])  # repeated vertex, collinear
    p = subdivide(v, f, max_area=0.1)
    assert p.dropped_faces == 2
    assert set(np.unique(p.parent_face)) == {0, 1}
    assert np.all(np.isfinite(p.normal))


def test_sample_points_inside_and_centered():
    p = subdivide(V, F, max_area=0.2)
    pts = p.sample_points(64, np.random.default_rng(1))
    assert pts.shape == (p.count, 64, 3)
    a, b, c = p.corners[:, 0], p.corners[:, 1], p.corners[:, 2]
    # barycentric coordinates of every point w.r.t. its patch
    e1, e2 = (b - a)[:, None], (c - a)[:, None]
    d = pts - a[:, None]
    d11, d12, d22 = (e1 * e1).sum(-1), (e1 * e2).sum(-1), (e2 * e2).sum(-1)
    d1, d2 = (d * e1).sum(-1), (d * e2).sum(-1)
    den = d11 * d22 - d12**2
    beta = (d22 * d1 - d12 * d2) / den
    gamma = (d11 * d2 - d12 * d1) / den
    assert np.all(beta >= -1e-9) and np.all(gamma >= -1e-9)
    assert np.all(beta + gamma <= 1 + 1e-9)
    assert np.allclose(np.einsum("ij,ikj->ik", p.normal, d), 0.0, atol=1e-9)
    size = np.sqrt(p.area)[:, None]
    err = np.linalg.norm(pts.mean(axis=1) - p.centroid, axis=1) / size[:, 0]
    assert np.all(err < 0.05)
    # reproducible given the seed
    assert np.array_equal(pts, p.sample_points(64, np.random.default_rng(1)))


def test_default_max_area():
    box = np.array([[0, 0, 0], [3, 4, 12]], float)  # diagonal 13
    assert default_max_area(box) == pytest.approx((13 / 16) ** 2 / 2)
    p = subdivide(V, F, max_area=default_max_area(V))
    assert np.all(p.area <= default_max_area(V) * (1 + 1e-9))
