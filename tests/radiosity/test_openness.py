"""Buried sample points (radiosity.openness): inside closed objects or right under another
surface, and the solve that uses each patch's visible part."""
import numpy as np
import pytest
import trimesh

import radiosity
import raytrace
from radiosity.openness import OPEN_COSINE_SHARE, buried
from raytrace.accel.accel import Accel
from radiosity.two_pass import baked_scene
from radiosity_scenes import gap_room


def floor_with(top):
    """A 10×10 floor (z = 0, facing +z) and ``top``: a closed unit cube standing on it, or a 4×4
    table top at height 1 facing up (its underside is a back face)."""
    objs = [{"name": "floor", "type": "quad", "size": [10, 10], "material": "w"}]
    if top == "cube":
        cube = trimesh.creation.box(extents=[1, 1, 1])
        objs.append({"name": "cube", "type": "mesh", "material": "w", "vertices": (cube.vertices + [0, 0, 0.5]).tolist(),
                     "faces": cube.faces.tolist()})
    else:
        objs.append({"name": "table", "type": "quad", "size": [4, 4], "material": "w",
                     "transforms": [{"translate": [0, 0, 1]}]})
    return raytrace.load_scene({"camera": {"position": [0, -8, 4], "look_at": [0, 0, 0]},
                                "materials": {"w": {"kd": 0.5}}, "objects": objs})


def test_points_under_a_closed_block_are_buried_and_beside_it_not():
    sc = floor_with("cube")
    pts = np.array([[0, 0, 0], [0.45, -0.3, 0], [0.55, 0, 0], [3, 3, 0]], float)[:, None]
    got = buried(sc, Accel(sc), pts, np.tile([0.0, 0.0, 1.0], (4, 1)))[:, 0]
    assert got.tolist() == [True, True, False, False]


def test_a_point_under_a_table_top_is_not_buried():
    # its upward rays meet the table's underside (a back face), its 80° rays reach past the edge
    sc = floor_with("table")
    got = buried(sc, Accel(sc), np.array([[[0.0, 0.0, 0.0]]]), np.array([[0.0, 0.0, 1.0]]))
    assert not got[0, 0]


def test_the_solve_gives_partly_buried_patches_their_visible_radiosity():
    # a lamp over the floor and the cube: the floor patches the cube's footprint cuts in part
    # must come out like their open neighbours, not darkened by their buried share
    d = {"camera": {"position": [0, -8, 4], "look_at": [0, 0, 0]},
         "materials": {"w": {"kd": 0.5}, "lamp": {"kd": 0.0, "emission": 10.0}},
         "objects": [{"name": "floor", "type": "quad", "size": [4, 4], "material": "w"},
                     {"name": "cube", "type": "mesh", "material": "w",
                      "vertices": (trimesh.creation.box(extents=[1.0, 1.0, 1.0]).vertices + [0.3, 0.3, 0.5]).tolist(),
                      "faces": trimesh.creation.box(extents=[1.0, 1.0, 1.0]).faces.tolist()},
                     {"name": "lamp", "type": "quad", "size": [6, 6], "material": "lamp",
                      "transforms": [{"rotate": [1, 0, 0], "degrees": 180}, {"translate": [0, 0, 3]}]}]}
    sol = radiosity.solve(d, max_patch_area=0.05)
    pt, o = sol.patches, sol.openness
    floor = pt.object == 0
    assert sol.stats["buried_patches"] > 0 and sol.stats["partly_buried_patches"] > 0
    part = floor & (o > 0) & (o < 1)
    beside = (np.abs(pt.centroid[:, :2] - 0.3) - 0.5).max(axis=1) < 0.3      # within 0.3 of the footprint
    open_ = floor & (o == 1) & beside
    assert part.any() and open_.any()
    ratio = sol.B[part, 0].mean() / sol.B[open_, 0].mean()
    assert 0.9 < ratio < 1.1, ratio   # measured 0.95; 0.69 when the buried share is averaged in
    assert (sol.B[floor & (o == 0)] == 0).all()     # buried: no light, B = E = 0
    assert sol.stats["energy_relative_error"] < 1e-3   # the visible parts balance (to the solve's tolerance)


@pytest.mark.parametrize("scale,shift", [(1.0, 0.0), (1e-3, 1e4), (1e3, -1e5)])
def test_final_gather_in_a_furnace_gives_the_closed_form(scale, shift):
    # a closed box, every face emitting L with reflectance ρ: B = E/(1 − ρ) everywhere, so every
    # pixel sees L/(1 − ρ); the gather render sums emission L, direct ρL and gathered ρ(ρL + ρF(B − E)/π).
    # The same at millimetre and kilometre scale, far from the origin (offsets and the near-gather
    # distance are relative).
    box = trimesh.creation.box(extents=[1.0, 2.0, 3.0])
    rho = 0.5
    at = lambda p: (np.asarray(p, float) * scale + shift).tolist()  # noqa: E731
    d = {"camera": {"position": at([0, 0, 1.2]), "look_at": at([0, 0, -1.5]), "fov": 60},
         "materials": {"w": {"kd": rho, "emission": 1.0}},
         "lights": [{"type": "area", "object": "box", "samples": 16}],
         "objects": [{"name": "box", "type": "mesh", "material": "w", "vertices": at(box.vertices),
                      "faces": box.faces[:, ::-1].tolist()}]}
    sc = raytrace.load_scene(d)
    sol = radiosity.solve(sc, max_patch_area=0.05 * scale ** 2)
    res = raytrace.render(baked_scene(sc, sol, gather=True), width=16, height=16, spp=16, gather=8)
    # measured 1.982 at scale 1: area sampling of the walls next to a corner (1/d²) is heavy-tailed
    assert res.image.mean() == pytest.approx(1.0 / (1 - rho), rel=0.02)
    assert res.stats["rays"]["gather"] == 16 * 16 * 16 * 8
    assert res.stats["effects"]["final_gather"]["on"]


def test_a_point_that_sees_out_only_through_a_slit_is_buried():
    # a lamp housing's face 0.1 mm above the lamp's one-sided panel, 0.15 mm in from the panel's
    # edge: 3 of its 13 test rays (80° from the normal, toward the edge) leave through the slit,
    # cos θ weight 3·cos 80° / (1 + 6·cos 45° + 6·cos 80°) = 0.083, below OPEN_COSINE_SHARE
    sc = raytrace.load_scene(gap_room())
    acc = Accel(sc)
    n = np.array([[0.0, 0.0, -1.0]])
    edge = buried(sc, acc, np.array([[[0.8 - 1.5e-4, 0.3, 2.6]]]), n, np.array([0.85]))
    share = 3 * np.cos(np.radians(80)) / (1 + 6 * np.cos(np.radians(45)) + 6 * np.cos(np.radians(80)))
    assert share == pytest.approx(0.083, abs=1e-3) and share < OPEN_COSINE_SHARE
    assert edge[0, 0]
    # the same face's point beside the housing, on the ceiling, is open
    up = buried(sc, acc, np.array([[[1.2, 0.3, 2.7]]]), n, np.array([0.85]))
    assert not up[0, 0]
