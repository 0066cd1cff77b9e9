"""Hard case 3, awkward rays and awkward geometry.

* axis-parallel rays (directions exactly ±x, ±y, ±z: the BVH slab test computes 0·∞ there) and
  grazing rays (direction almost or exactly in a face's plane), against a cube and the Cornell box,
  compared with Embree;
* zero-area triangles (a repeated vertex, three collinear vertices, a point), duplicate triangles,
  slivers of aspect ~1e6: no crash, no NaN, rays aimed at sliver interiors hit, hits lie on the
  surface;
* NaN/Inf coordinates: a SceneError at load, never a silent black image;
* deep BVHs (Warp's traversal stack holds 32 entries): adversarial meshes against Embree.
"""
import math

import numpy as np
import pytest
import trimesh

import raytrace
from raytrace.accel.accel import Accel
from raytrace.scene.model import shipped_scene
from raytrace.tools.verify import verify
from conftest import mesh_scene
from hc_tools import U32, conditioned_disagreements, embree_hits, ray_margin, summary


def scenes():
    box = trimesh.creation.box()
    return {"cube": mesh_scene(box.vertices, box.faces), "cornell": shipped_scene("cornell_box_classic.toml")}


# -- axis-parallel rays ------------------------------------------------------------------------------

def axis_rays(scene, n_side=40, seed=0):
    """±x, ±y, ±z rays: from outside on a grid that includes every vertex coordinate (rays along
    edges and in face planes), and from random points inside the bounds."""
    lo, hi = scene.bounds
    ext = hi - lo
    verts = scene.flat()[0]
    origins, dirs = [], []
    for ax in range(3):
        u, v = [a for a in range(3) if a != ax]
        gu = np.unique(np.concatenate([np.linspace(lo[u], hi[u], n_side), verts[:, u]]))
        gv = np.unique(np.concatenate([np.linspace(lo[v], hi[v], n_side), verts[:, v]]))
        U, V = np.meshgrid(gu, gv)
        for sign in (1.0, -1.0):
            o = np.zeros((U.size, 3))
            o[:, u], o[:, v] = U.ravel(), V.ravel()
            o[:, ax] = lo[ax] - 0.5 * ext[ax] if sign > 0 else hi[ax] + 0.5 * ext[ax]
            d = np.zeros(3)
            d[ax] = sign
            origins.append(o)
            dirs.append(np.broadcast_to(d, o.shape))
    rng = np.random.default_rng(seed)
    inside = lo + rng.random((4000, 3)) * ext
    d = np.zeros((4000, 3))
    d[np.arange(4000), rng.integers(0, 3, 4000)] = rng.choice([-1.0, 1.0], 4000)
    return np.concatenate(origins + [inside]), np.concatenate(dirs + [d])


@pytest.mark.parametrize("name", ["cube", "cornell"])
def test_axis_parallel_rays_agree_with_embree(name, report):
    sc = raytrace.load_scene(scenes()[name])
    accel = Accel(sc, "cpu")
    o, d = axis_rays(sc)
    a = verify(sc, o, d, accel)
    report(f"axis-parallel {name:8s} {a.summary()}")
    assert a.ok, a.summary()
    if name == "cube":
        assert a.hits_ours == a.rays  # every grid ray from outside meets the cube, at a face or an edge


# -- grazing rays ------------------------------------------------------------------------------------

def grazing_rays(scene, n, angle, seed):
    """Rays aimed at random points of random triangles, at `angle` (radians) to the triangle's plane."""
    rng = np.random.default_rng(seed)
    tri = scene.triangles[rng.integers(0, scene.triangle_count, n)]
    nrm = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    target = np.einsum("ni,nij->nj", rng.dirichlet([1, 1, 1], n), tri)
    a = rng.normal(size=(n, 3))
    a -= nrm * (a * nrm).sum(1, keepdims=True)
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    d = math.cos(angle) * a + math.sin(angle) * nrm * rng.choice([-1.0, 1.0], (n, 1))
    size = float(np.linalg.norm(np.ptp(scene.bounds, axis=0)))
    return target - d * size * rng.uniform(0.2, 1.0, (n, 1)), d


@pytest.mark.parametrize("name", ["cube", "cornell"])
@pytest.mark.parametrize("angle", [1e-2, 1e-4, 1e-6])
def test_grazing_rays_agree_with_embree(name, angle, report):
    """Grazing rays are ill-conditioned: a float32 ray meeting a plane at angle α has a distance
    error of about u·|p|/sin α, which verify's fixed distance rule does not know: in the Cornell box
    (|p| ~ 300 mm) 2e-4 mm at α = 1e-2, 0.2 mm at 1e-4, and 20 mm at 1e-6, where the test checks
    little more than agreement on gross hits. Disagreements within 4× that reach (hc_tools'
    estimate, which uses |o|∞ + max|v| + t for |p|) are excused; none may remain."""
    sc = raytrace.load_scene(scenes()[name])
    accel = Accel(sc, "cpu")
    o, d = grazing_rays(sc, 4000, angle, seed=int(-math.log10(angle)))
    ours = raytrace.trace(sc, o, d, accel=accel)
    ref = embree_hits(sc, accel, o, d)
    c = conditioned_disagreements(sc, accel, o, d, ours, ref, factor=4.0)
    report(f"grazing {name:8s} α={angle:g}: {summary(c)} | verify: {verify(sc, o, d, accel).summary()}")
    assert np.isfinite(ours["t"][ours["triangle"] >= 0]).all()
    assert c["unexcused"] == 0, summary(c)


@pytest.mark.parametrize("name", ["cube", "cornell"])
def test_rays_exactly_in_a_face_plane(name, report):
    """α = 0: the ray lies in the plane of the triangle it was aimed at, which it sees edge-on;
    which surface it meets first is decided by rounding, for both engines. Reported; asserted only
    for the cube, whose axis-aligned faces are exact in float32 (the ray then meets the face's
    edge or the perpendicular face, and both engines agree)."""
    sc = raytrace.load_scene(scenes()[name])
    accel = Accel(sc, "cpu")
    o, d = grazing_rays(sc, 4000, 0.0, seed=9)
    ours = raytrace.trace(sc, o, d, accel=accel)
    c = conditioned_disagreements(sc, accel, o, d, ours, embree_hits(sc, accel, o, d))
    report(f"in-plane {name:8s}: {summary(c)}")
    assert not np.isnan(ours["t"]).any() and not np.isnan(ours["barycentric"]).any()
    if name == "cube":
        assert c["unexcused"] == 0, summary(c)


# -- degenerate triangles -----------------------------------------------------------------------------

DEGENERATE_V = [[0, 0, 0], [1, 0, 0], [0, 1, 0],      # 0: a good triangle
                [2, 0, 0], [2, 0, 0], [3, 1, 0],      # 1: repeated vertex
                [4, 0, 0], [5, 1, 0], [6, 2, 0],      # 2: three collinear vertices
                [7, 7, 7], [7, 7, 7], [7, 7, 7]]      # 3: a point
DEGENERATE_F = [[0, 1, 2], [3, 4, 5], [6, 7, 8], [9, 10, 11],
                [0, 1, 2],                            # 4: exact duplicate of 0
                [2, 1, 0]]                            # 5: duplicate of 0 with the opposite winding
ZERO_AREA = (1, 2, 3)


def aimed_at(tri, per, seed):
    """Rays from random directions at random (barycentric) points of each triangle in `tri`."""
    rng = np.random.default_rng(seed)
    k = np.repeat(np.arange(len(tri)), per)
    target = np.einsum("ni,nij->nj", rng.dirichlet([1, 1, 1], len(k)), tri[k])
    o = target + rng.normal(size=(len(k), 3)) * 3
    return o, target - o, k


def test_degenerate_triangles_no_crash_no_nan(report):
    sc = raytrace.load_scene(mesh_scene(DEGENERATE_V, DEGENERATE_F))
    accel = Accel(sc, "cpu")
    o, d, k = aimed_at(sc.triangles, 500, seed=1)
    res = raytrace.trace(sc, o, d, accel=accel)
    assert not np.isnan(res["t"]).any() and not np.isnan(res["barycentric"]).any()
    hit = res["triangle"] >= 0
    assert np.isfinite(res["t"][hit]).all() and np.isinf(res["t"][~hit]).all()
    assert (res["triangle"][~hit] == -1).all() and (res["object"][~hit] == -1).all()
    # rays aimed at the good triangle or its duplicates hit one of the three copies
    good = np.isin(k, (0, 4, 5))
    assert np.isin(res["triangle"][good], (0, 4, 5)).all(), np.unique(res["triangle"][good])
    a = verify(sc, o, d, accel)
    counts = np.bincount(res["triangle"] + 1, minlength=len(DEGENERATE_F) + 1)
    report(f"degenerate: hits per triangle (miss, 0..5) {counts.tolist()}; {a.summary()}")
    assert a.ok, a.summary()
    # and a render over them is finite and does not crash
    r = raytrace.render(dict(mesh_scene(DEGENERATE_V, DEGENERATE_F),
                             lights=[{"type": "point", "position": [0, 0, 5], "intensity": 10}]),
                        width=32, height=32, spp=1, device="cpu")
    assert np.isfinite(r.image).all()


def test_exact_duplicates_resolve_to_the_lower_triangle_id(report):
    sc = raytrace.load_scene(mesh_scene(DEGENERATE_V, DEGENERATE_F))
    o, d, _ = aimed_at(sc.triangles[[0]], 500, seed=1)
    res = raytrace.trace(sc, o, d)
    ids, counts = np.unique(res["triangle"], return_counts=True)
    report(f"exact duplicates 0 and 4 (and 5, reversed): winners {dict(zip(ids.tolist(), counts.tolist()))}")
    assert 4 not in ids.tolist()


def test_hits_on_zero_area_triangles_lie_on_them(report):
    sc = raytrace.load_scene(mesh_scene(DEGENERATE_V, DEGENERATE_F))
    accel = Accel(sc, "cpu")
    o, d, k = aimed_at(sc.triangles[list(ZERO_AREA)], 20000, seed=2)
    k = np.asarray(ZERO_AREA)[k]
    res = raytrace.trace(sc, o, d, accel=accel)
    true_t = np.linalg.norm(d, axis=1)
    on_zero = np.isin(res["triangle"], ZERO_AREA)
    err = np.abs(res["t"] - true_t) / true_t
    bad = on_zero & (err > 1e-4)
    ref = embree_hits(sc, accel, o, d)
    e_on = np.isin(ref["triangle"], ZERO_AREA)
    e_err = np.abs(ref["t"] - true_t) / true_t
    report(f"zero-area triangles: ours {int(on_zero.sum())} hits, {int(bad.sum())} off the surface by > 1e-4·t "
           f"(max {err[on_zero].max() if on_zero.any() else 0:.2g}); Embree {int(e_on.sum())} hits, max error "
           f"{e_err[e_on].max() if e_on.any() else 0:.2g}")
    assert int(bad.sum()) == 0


# -- slivers ------------------------------------------------------------------------------------------

SLIVER_H = 2.0 ** -20   # height of each sliver over its unit base: aspect ~1.05e6


def slivers(n=32, seed=0):
    """Axis-aligned slivers with dyadic coordinates (exact in float32), in point-symmetric pairs so
    the scene's centre is exactly the origin: the kernels see exactly these triangles."""
    rng = np.random.default_rng(seed)
    v = []
    for k in range(n):
        y = (k - n / 2) * 2.0 ** -5
        z = ((k * 13) % n - n / 2) * 2.0 ** -6
        xa = np.round(rng.uniform(-0.3, 0.3) * 2 ** 16) / 2 ** 16
        t = np.array([[-0.5, y, z], [0.5, y, z], [xa, y + SLIVER_H, z]])
        v += [t, -t]
    v = np.concatenate(v)
    return v, np.arange(len(v)).reshape(-1, 3)


def sliver_rays(tri, per=150, seed=1):
    """Rays at interior points of each sliver, within 60° of its normal, from 0.05–0.5 away."""
    rng = np.random.default_rng(seed)
    k = np.repeat(np.arange(len(tri)), per)
    s, h = rng.uniform(0.02, 0.98, len(k)), rng.uniform(0.0, 1.0, len(k))
    w = np.stack([(1 - s) * (1 - h), s * (1 - h), h], 1)
    target = np.einsum("ni,nij->nj", w, tri[k])
    th, ph = np.arccos(rng.uniform(0.5, 1.0, len(k))), rng.uniform(0, 2 * np.pi, len(k))
    d = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), rng.choice([-1.0, 1.0], len(k)) * np.cos(th)], 1)
    r = rng.uniform(0.05, 0.5, len(k))
    return target - d * r[:, None], d * r[:, None], k, r


def test_sliver_interiors_are_hit(report):
    """A ray aimed inside a 1e6-aspect sliver may miss only within float32 reach of an edge: where
    the ray *as traced* (float32 origin and direction) passes within 2·u·(|o|∞ + t) of the nearest
    edge (the Woop test's rounding, in units of the coordinates it works with; verify's
    edge-ambiguity rule, at 1e-5 of the scene, would excuse every point of a 1e-6-wide sliver)."""
    v, f = slivers()
    sc = raytrace.load_scene(mesh_scene(v, f))
    accel = Accel(sc, "cpu")
    assert np.all(accel.center == 0)
    o, d, k, r = sliver_rays(sc.triangles)
    res = raytrace.trace(sc, o, d, accel=accel)
    assert not np.isnan(res["t"]).any() and not np.isnan(res["barycentric"]).any()
    margin = ray_margin(accel, sc, o, d, k)
    reach = U32 * (np.abs(accel.to_local(o)).max(1) + r)
    missed = res["triangle"] != k
    unexcused = missed & (margin > 2 * reach)
    testable = float((margin > 2 * reach).mean())
    ref = embree_hits(sc, accel, o, d)
    report(f"slivers (aspect {1 / SLIVER_H:.3g}): {len(k)} aimed rays, ours missed {int(missed.sum())} "
           f"(unexcused {int(unexcused.sum())}), Embree missed {int((ref['triangle'] != k).sum())}; "
           f"{testable:.0%} of the rays pass farther than 2 reach from an edge")
    assert testable > 0.3      # the rule leaves most of each sliver testable
    assert int(unexcused.sum()) == 0


def test_sliver_hit_distances(report):
    v, f = slivers()
    sc = raytrace.load_scene(mesh_scene(v, f))
    accel = Accel(sc, "cpu")
    o, d, k, r = sliver_rays(sc.triangles)
    res = raytrace.trace(sc, o, d, accel=accel)
    ref = embree_hits(sc, accel, o, d)
    hit, e_hit = res["triangle"] == k, ref["triangle"] == k
    err = np.abs(res["t"][hit] - r[hit]) / r[hit]
    e_err = np.abs(ref["t"][e_hit] - r[e_hit]) / r[e_hit]
    report(f"sliver distances: ours {int((err > 1e-4).sum())} of {int(hit.sum())} hits off by > 1e-4·t "
           f"(max {err.max():.2g}); Embree max {e_err.max():.2g}")
    assert int((err > 1e-4).sum()) == 0


# -- non-finite input ---------------------------------------------------------------------------------

TRI = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]


def non_finite_cases(tmp_path):
    cam = {"position": [0, 0, 5], "look_at": [0, 0, 0]}
    mats = {"m": {"kd": 0.5}}
    obj = lambda **o: {"camera": cam, "materials": mats, "objects": [{"type": "mesh", "material": "m", **o}]}  # noqa: E731
    (tmp_path / "nan.obj").write_text("v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n")
    (tmp_path / "inf.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 inf 0\nf 1 2 3\n")
    (tmp_path / "nan.toml").write_text(
        '[camera]\nposition = [0, 0, 5]\nlook_at = [0, 0, 0]\n[materials.m]\nkd = 0.5\n'
        '[[objects]]\ntype = "mesh"\nmaterial = "m"\nvertices = [[0, 0, 0], [1, 0, 0], [0, nan, 0]]\n'
        'faces = [[0, 1, 2]]\n')
    (tmp_path / "inf.toml").write_text(
        '[camera]\nposition = [0, 0, 5]\nlook_at = [0, 0, 0]\n[materials.m]\nkd = 0.5\n'
        '[[objects]]\ntype = "polygons"\nmaterial = "m"\npolygons = [[[0, 0, 0], [inf, 0, 0], [0, 1, 0]]]\n')
    return {
        "inline_nan": obj(vertices=[[0, 0, 0], [1, 0, 0], [float("nan"), 1, 0]], faces=[[0, 1, 2]]),
        "inline_inf": obj(vertices=[[0, 0, 0], [float("-inf"), 0, 0], [0, 1, 0]], faces=[[0, 1, 2]]),
        "polygon_nan": {"camera": cam, "materials": mats,
                        "objects": [{"type": "polygons", "material": "m", "polygons": [[[0, 0, 0], [1, float("nan"), 0], [0, 1, 0]]]}]},
        "transform_overflow": obj(vertices=[[0, 0, 0], [1e300, 0, 0], [0, 1, 0]], faces=[[0, 1, 2]],
                                  transforms=[{"scale": 1e300}]),
        "transform_nan": obj(vertices=TRI, faces=[[0, 1, 2]], transforms=[{"translate": [0, float("nan"), 0]}]),
        "obj_file_nan": obj(file=str(tmp_path / "nan.obj")),
        "obj_file_inf": obj(file=str(tmp_path / "inf.obj")),
        "toml_nan": str(tmp_path / "nan.toml"),
        "toml_inf": str(tmp_path / "inf.toml"),
    }


CASES = ["inline_nan", "inline_inf", "polygon_nan", "transform_overflow", "transform_nan",
         "obj_file_nan", "obj_file_inf", "toml_nan", "toml_inf"]


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
@pytest.mark.parametrize("case", CASES)
def test_non_finite_vertices_are_rejected_at_load(case, tmp_path):
    with pytest.raises(raytrace.SceneError) as e:
        raytrace.load_scene(non_finite_cases(tmp_path)[case])
    msg = str(e.value)
    assert "\n" not in msg and ("finite" in msg or "nan" in msg.lower() or "inf" in msg.lower()), msg


def test_non_finite_rays_are_rejected():
    sc = raytrace.load_scene(mesh_scene(TRI, [[0, 1, 2]]))
    for o, d in (([0, 0, np.nan], [0, 0, -1]), ([0, 0, 1], [0, np.inf, -1]), ([0, 0, 1], [0, 0, 0])):
        with pytest.raises(ValueError):
            raytrace.trace(sc, np.array([o], float), np.array([d], float))


# -- deep BVHs ----------------------------------------------------------------------------------------

def stacked(n=4096, seed=0):
    """Thousands of triangles stacked at almost the same place (jitter 1e-3 in-plane, 1e-4 normal)."""
    rng = np.random.default_rng(seed)
    base = np.array([[-0.5, -0.5, 0], [0.5, -0.5, 0], [0, 0.5, 0]])
    return base[None] + rng.normal(size=(n, 1, 3)) * [1e-3, 1e-3, 1e-4]


def exponential_line(ratio=2.0, levels=30, per=2):
    """Triangles of size ~ratio^-k at distance ratio^-k from the origin along ±x, k = 0..levels-1
    (point-symmetric, so the scene's centre is the origin and float32 resolves every level)."""
    tris = []
    for k in range(levels):
        s = ratio ** -k
        for j in range(per):
            a = 1 + 0.3 * j
            t = np.array([[s, 0, 0], [1.2 * s, 0.1 * a * s, 0], [1.1 * s, 0, 0.1 * s]])
            tris += [t, -t]
    return np.array(tris)


def huge_and_tiny(n=3000, seed=1):
    """One triangle 2000 units across over 3000 triangles ~1e-3 across, 1e-2 above it."""
    rng = np.random.default_rng(seed)
    big = np.array([[[-1e3, -1e3, 0], [1e3, -1e3, 0], [0, 1e3, 0]]])
    c = rng.uniform(-1, 1, (n, 1, 3)) * [1, 1, 0] + [0, 0, 1e-2]
    return np.concatenate([big, c + rng.normal(size=(n, 3, 3)) * 1e-3])


def near_aimed(tri, per, seed=3):
    """Rays at interior points of every triangle, from 2–20 triangle sizes away (resolvable in
    float32 however small the triangle)."""
    rng = np.random.default_rng(seed)
    k = np.repeat(np.arange(len(tri)), per)
    target = np.einsum("ni,nij->nj", rng.dirichlet([2, 2, 2], len(k)), tri[k])
    size = np.linalg.norm(np.ptp(tri[k], axis=1), axis=1)[:, None]
    d = rng.normal(size=(len(k), 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return target - d * size * rng.uniform(2, 20, (len(k), 1)), d


DEEP = {"stacked_4096": (stacked, 5), "exponential_line": (exponential_line, 20), "huge_and_tiny": (huge_and_tiny, 10)}


@pytest.mark.parametrize("name", list(DEEP))
def test_adversarial_bvh_meshes_agree_with_embree(name, report):
    """Warp 1.19's builder stops splitting at depth BVH_QUERY_STACK_SIZE − 1 (bvh.cpp
    build_recursive; bvh.cu for LBVH), turning what is left into one large leaf, so a query
    cannot overflow its 32-entry stack; these meshes would catch a builder or Warp version that
    does not. Every aimed ray must hit, and agree with Embree."""
    make, per = DEEP[name]
    tri = make()
    v = tri.reshape(-1, 3)
    sc = raytrace.load_scene(mesh_scene(v, np.arange(len(v)).reshape(-1, 3)))
    accel = Accel(sc, "cpu")
    o, d = near_aimed(sc.triangles, per)
    ours = raytrace.trace(sc, o, d, accel=accel)
    a = verify(sc, o, d, accel)
    c = conditioned_disagreements(sc, accel, o, d, ours, embree_hits(sc, accel, o, d))
    report(f"deep BVH {name:16s} {sc.triangle_count} triangles: misses ours {int((ours['triangle'] < 0).sum())}; "
           f"{a.summary()} | {summary(c)}")
    assert int((ours["triangle"] < 0).sum()) == 0
    # (verify's fixed distance rule flags one grazing ray of the exponential line, cos 9e-5:
    # within the conditioned reach, so judged by the conditioned comparison)
    assert c["unexcused"] == 0, (a.summary(), summary(c))
