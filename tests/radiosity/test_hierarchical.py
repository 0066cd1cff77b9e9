"""Hierarchical radiosity (``radiosity.hierarchy``): the furnace, agreement with the uniform solve,
refinement at a shadow boundary, a crack-free bake mesh, and the bake through the glTF writer."""
import numpy as np
import pytest
import trimesh

import radiosity
import raytrace
from radiosity import vertex_bake
from radiosity.analytic import point_to_polygon
from radiosity.baking import bake_mesh
from radiosity.hierarchy.mesh import crack_free_triangles, t_vertices
from radiosity.hierarchy.solve import solve_hierarchical
from radiosity_scenes import CAM, quad


def inward_box(rho=0.5, emission=0.3):
    box = trimesh.creation.box()
    return {"camera": CAM, "materials": {"w": {"kd": rho, "emission": emission}},
            "objects": [{"name": "box", "type": "mesh", "material": "w", "vertices": box.vertices.tolist(),
                         "faces": box.faces[:, ::-1].tolist()}]}


def lamp_over_floor(block: bool):
    """A 2 × 2 floor (z = 0, facing +z) under a 0.5 × 0.5 lamp facing down at z = 1, with or without a
    0.4-high block standing on the floor beside the lamp's foot point."""
    objs = [dict(quad("floor", [], size=(2, 2)), material="floor"),
            dict(quad("lamp", [{"rotate": [1, 0, 0], "degrees": 180}, {"translate": [0, 0, 1]}], size=(0.5, 0.5)),
                 material="lamp")]
    if block:
        b = trimesh.creation.box(extents=(0.4, 0.4, 0.4))
        b.apply_translation((0.4, 0.0, 0.2))
        objs.append({"name": "block", "type": "mesh", "material": "floor", "vertices": b.vertices.tolist(),
                     "faces": b.faces.tolist()})
    return {"camera": {"position": [0, -3, 3], "look_at": [0, 0, 0]},
            "materials": {"floor": {"kd": 0.6}, "lamp": {"kd": 0.0, "emission": 5.0}}, "objects": objs}


def test_furnace():
    """Closed box, uniform ρ and E: B = E/(1 − ρ). The area-weighted mean to 1 %; single leaves
    scatter about it (a coarse link's gather is constant over its receiver: leaves at the box's
    edges gather up to ~20 % too much from the next face, those inside a little too little), by
    5 % in the mean."""
    sol = solve_hierarchical(inward_box(), error=0.02, min_area=2e-3, tol=1e-8)
    exact = np.pi * 0.3 / (1 - 0.5)
    w = sol.patches.area
    assert np.average(sol.B[:, 0], weights=w) == pytest.approx(exact, rel=1e-2)
    assert np.average(np.abs(sol.B[:, 0] / exact - 1), weights=w) < 0.05
    assert sol.stats["levels"] > 1 and sol.stats["refinements"] > 0
    assert sol.stats["converged"]


def test_agrees_with_uniform_solve():
    """Lamp over a floor: the floor's mean radiosity agrees with a fine uniform solve."""
    scene = lamp_over_floor(block=False)
    h = solve_hierarchical(scene, error=0.005, min_area=1e-3)
    u = radiosity.solve(scene, max_patch_area=0.004)
    mh, mu = h.patches.object == 0, u.patches.object == 0
    bh = np.average(h.B[mh, 0], weights=h.patches.area[mh])
    bu = np.average(u.B[mu, 0], weights=u.patches.area[mu])
    assert bh == pytest.approx(bu, rel=0.02)
    # and pointwise: the radiosity under the lamp's centre and at the floor's corner
    for p in ([0.0, 0.0], [0.9, 0.9]):
        ih = np.argmin(((h.patches.centroid[mh, :2] - p) ** 2).sum(1))
        iu = np.argmin(((u.patches.centroid[mu, :2] - p) ** 2).sum(1))
        assert h.B[mh][ih, 0] == pytest.approx(u.B[mu][iu, 0], rel=0.05)


def test_refinement_concentrates_at_the_shadow_boundary():
    """More floor elements per unit area along the block's foot than on the open floor."""
    sol = solve_hierarchical(lamp_over_floor(block=True), error=0.02, min_area=5e-4)
    floor = sol.patches.object == 0
    c = sol.patches.centroid[floor]
    dx = np.maximum(np.abs(c[:, 0] - 0.4) - 0.2, 0)
    dy = np.maximum(np.abs(c[:, 1]) - 0.2, 0)
    near = (np.hypot(dx, dy) < 0.1) & ((dx > 0) | (dy > 0))       # a 0.1 band around the foot
    far = (c[:, 0] < -0.6) & (np.abs(c[:, 1]) > 0.6)               # the open corners, lamp-side away
    band_area = 0.6 * 0.6 - 0.4 * 0.4 - (4 - np.pi) * 0.1 ** 2     # the band, its corners rounded
    far_area = 2 * 0.4 * 0.4
    # measured: 4.1× the elements per unit area, elements a quarter the size in the median
    assert near.sum() / band_area > 2.5 * far.sum() / far_area
    a = sol.patches.area[floor]
    assert np.median(a[near]) <= np.median(a[far]) / 3
    assert sol.stats["elements"] == floor.sum() + (~floor).sum()


def test_bake_mesh_has_no_cracks():
    """Every leaf corner lying on another leaf's edge (same object) becomes a vertex of that leaf's
    triangles, so each position of the bake mesh has one vertex per surface, with one value."""
    scene = lamp_over_floor(block=True)
    sol = solve_hierarchical(scene, error=0.02, min_area=1e-3)
    pt = sol.patches
    groups = pt.object
    leaf, _, _, _ = t_vertices(pt.corners, groups)
    assert len(leaf) > 0                                    # the adaptive mesh has T-vertices ...
    tris, owner = crack_free_triangles(pt.corners, groups)
    assert len(t_vertices(tris, groups[owner])[0]) == 0    # ... and the bake triangles none
    area = lambda t: 0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1)  # noqa: E731
    assert area(tris).sum() == pytest.approx(pt.area.sum(), rel=1e-9)
    verts, faces, values = bake_mesh(raytrace.load_scene(scene), sol)
    # one vertex per position on the floor (no duplicated vertices with different values; the
    # block's bottom, another surface, shares positions with the floor under it)
    under = (np.abs(verts[:, 0] - 0.4) <= 0.2 + 1e-9) & (np.abs(verts[:, 1]) <= 0.2 + 1e-9)
    on_floor = (np.abs(verts[:, 2]) < 1e-9) & ~under
    key = np.round(verts[on_floor, :2] * 1e7).astype(np.int64)
    assert len(np.unique(key, axis=0)) == on_floor.sum()


def test_hierarchical_bake_writes_a_valid_gltf_and_a_wireframe_preview(tmp_path, valid_gltf):
    out = tmp_path / "h.glb"
    st = radiosity.bake(lamp_over_floor(block=True), str(out), method="hierarchical", error=0.05,
                        min_area=4e-3, preview=str(tmp_path / "p.png"), preview_size=64, wireframe=True)
    for key in ("elements", "links", "levels", "refinements", "link_mib"):
        assert key in st
    assert st["method"] == "hierarchical" and st["link_mib"] > 0
    valid_gltf(out)
    plain = tmp_path / "q.png"
    radiosity.bake(lamp_over_floor(block=True), str(tmp_path / "q.glb"), method="hierarchical", error=0.05,
                   min_area=4e-3, preview=str(plain), preview_size=64)
    from PIL import Image
    a = np.asarray(Image.open(tmp_path / "p.png")).astype(int)
    b = np.asarray(Image.open(plain)).astype(int)
    assert (a >= b).all() and (a > b).any()                # white edges drawn over the same preview


def test_uniform_refuses_hierarchical_settings(tmp_path):
    with pytest.raises(ValueError, match="--method hierarchical"):
        radiosity.bake(lamp_over_floor(block=False), str(tmp_path / "x.glb"), error=0.1)
    with pytest.raises(ValueError, match="--method"):
        radiosity.bake(lamp_over_floor(block=False), str(tmp_path / "x.glb"), method="adaptive")
    with pytest.raises(ValueError, match="--solver: not settings of --method hierarchical"):
        radiosity.bake(lamp_over_floor(block=False), str(tmp_path / "x.glb"), method="hierarchical", solver="jacobi")


def test_point_light_feeds_the_hierarchical_solve():
    """A point light over a floor and a facing ceiling (no emitter): the floor's first bounce ρ·H and
    the ceiling's light, which comes only from the floor, agree with the uniform solve."""
    scene = {"camera": {"position": [0, -3, 3], "look_at": [0, 0, 0]},
             "materials": {"m": {"kd": 0.6}},
             "lights": [{"type": "point", "position": [0, 0, 0.5], "intensity": 2.0}],
             "objects": [quad("floor", [], size=(2, 2)),
                         quad("ceiling", [{"rotate": [1, 0, 0], "degrees": 180}, {"translate": [0, 0, 1]}],
                              size=(2, 2))]}
    h = solve_hierarchical(scene, error=0.01, min_area=2e-3)
    u = radiosity.solve(scene, max_patch_area=0.01)
    for obj in (0, 1):
        mh, mu = h.patches.object == obj, u.patches.object == obj
        bh = np.average(h.B[mh, 0], weights=h.patches.area[mh])
        bu = np.average(u.B[mu, 0], weights=u.patches.area[mu])
        assert bh == pytest.approx(bu, rel=0.03)
    assert np.average(h.B[h.patches.object == 1, 0]) > 0


def test_bake_vertices_are_gathered_at_the_vertex():
    """Lamp over a bare floor: every floor vertex of the bake mesh carries ρ·E·F(v)/π, F(v) the
    point-to-polygon form factor from the vertex to the lamp (closed form), to float precision;
    the leaves' means averaged into the corners (what the gather replaces) are off by percents
    under the lamp, where F peaks."""
    scene = raytrace.load_scene(lamp_over_floor(block=False))
    sol = solve_hierarchical(scene, error=0.02, min_area=1e-3)
    verts, faces, values = bake_mesh(scene, sol)
    floor = np.abs(verts[:, 2]) < 1e-9
    lamp = np.array([[0.25, 0.25, 1.0], [0.25, -0.25, 1.0], [-0.25, -0.25, 1.0], [-0.25, 0.25, 1.0]])
    exact = np.array([0.6 * 5.0 * point_to_polygon(v, np.array([0.0, 0.0, 1.0]), lamp) for v in verts[floor]])
    assert values[floor, 0] == pytest.approx(exact, rel=2e-3, abs=1e-6)
    assert sol.stats["vertex_gather_pairs"] > 0
    # the averaged corner values the gather replaced: worst near the lamp's foot point
    pt = sol.patches
    groups = pt.object * (len(scene.materials) + 1) + pt.material
    tris, leaf = crack_free_triangles(pt.corners, groups)
    _, _, avg = vertex_bake.bake_vertices(tris, sol.radiance[leaf], groups[leaf], pt.normal[leaf], pt.area[leaf])
    assert np.abs(avg[floor, 0] / exact - 1).max() > 0.01
