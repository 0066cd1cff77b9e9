"""Visible soft shadows: on the classic Cornell box, the hierarchical bake at its defaults darkens the
floor beside each block, against the open floor, by the amount the shipped path-traced reference
shows, within 10 %.

The bake is drawn as ``radiosity bench`` draws it against the reference (the vertex-coloured mesh,
Gouraud, 16 box-filtered samples per pixel, the reference's 96 × 96 camera). Regions are floor
pixels all of whose 4 × 4 sub-pixel rays hit the floor: *beside a block* within 60 mm of its
footprint (and over 60 mm from the other's), *open* over 100 mm from both footprints and over
60 mm from the walls. The darkening is 1 − mean(beside) / mean(open). The uniform default bake
(1,244 patches) misses it beside the short block (0.50 against the reference's 0.57, 13 % short).
"""
import numpy as np
import pytest

import raytrace
from radiosity.hierarchy.solve import solve_hierarchical
from radiosity.tools.bench import REFERENCE_SPP, _render_mesh
from radiosity.tools.reference import path_reference
from raytrace.render.camera import camera_basis
from raytrace.scene.model import shipped_scene

#: the blocks' footprints on the floor (x, z), from scenes/cornell_box_classic.toml
FOOTPRINTS = {"short_block": [(130, 65), (82, 225), (240, 272), (290, 114)],
              "tall_block": [(423, 247), (265, 296), (314, 456), (472, 406)]}
BESIDE, OPEN_FROM_BLOCKS, OPEN_FROM_WALLS = 60.0, 100.0, 60.0   # mm
SUB = 4   # sub-pixel rays per pixel side


def _floor_points(scene, size):
    """(size·SUB)² camera rays through a sub-pixel grid (raytrace/render/camera.py's convention):
    whether each hits the floor, and its hit point's (x, z)."""
    cam = scene.camera
    f, r, u = camera_basis(cam)
    h = np.tan(np.radians(cam.fov_deg) / 2)
    g = (np.arange(size * SUB) + 0.5) / SUB
    x, y = np.meshgrid(g, g)
    d = f + ((2 * x / size - 1) * h)[..., None] * r + ((1 - 2 * y / size) * h)[..., None] * u
    d = (d / np.linalg.norm(d, axis=-1, keepdims=True)).reshape(-1, 3)
    hits = raytrace.trace(scene, np.broadcast_to(cam.position, d.shape), d)
    floor = hits["object"] == [o.name for o in scene.objects].index("floor")
    p = cam.position + np.where(floor, hits["t"], 0.0)[:, None] * d
    return floor, p[:, [0, 2]]


def _outside_distance(pts, poly):
    """Distance of each point from a convex polygon (0 inside it)."""
    poly = np.asarray(poly, np.float64)
    dist = np.full(len(pts), np.inf)
    inside = np.ones(len(pts), bool)
    centre = poly.mean(axis=0)
    for a, b in zip(poly, np.roll(poly, -1, axis=0)):
        ab = b - a
        t = np.clip((pts - a) @ ab / (ab @ ab), 0.0, 1.0)
        dist = np.minimum(dist, np.linalg.norm(pts - (a + t[:, None] * ab), axis=1))
        n = np.array([ab[1], -ab[0]])
        inside &= (pts - a) @ n * np.sign(n @ (centre - a)) >= 0
    return np.where(inside, 0.0, dist)


def _regions(scene, size):
    floor, xz = _floor_points(scene, size)
    d = {k: _outside_distance(xz, p) for k, p in FOOTPRINTS.items()}
    walls = np.minimum.reduce([xz[:, 0], 549.6 - xz[:, 0], 559.2 - xz[:, 1]])
    per_pixel = lambda m: m.reshape(size, SUB, size, SUB).all(axis=(1, 3))  # noqa: E731
    other = {"short_block": "tall_block", "tall_block": "short_block"}
    beside = {k: per_pixel(floor & (d[k] > 0) & (d[k] < BESIDE) & (d[other[k]] > BESIDE)) for k in FOOTPRINTS}
    open_floor = per_pixel(floor & (d["short_block"] > OPEN_FROM_BLOCKS) & (d["tall_block"] > OPEN_FROM_BLOCKS)
                           & (walls > OPEN_FROM_WALLS))
    return beside, open_floor


def _darkening(img, beside, open_floor):
    return 1.0 - img[beside].mean() / img[open_floor].mean()


def test_hierarchical_bake_shows_the_blocks_soft_shadows():
    scene = raytrace.load_scene(shipped_scene("cornell_box_classic.toml"))
    ref, _ = path_reference()
    size = ref.shape[0]
    beside, open_floor = _regions(scene, size)
    assert open_floor.sum() >= 50 and all(m.sum() >= 50 for m in beside.values())
    img = _render_mesh(scene, solve_hierarchical(scene), size, REFERENCE_SPP, None)
    for name, m in beside.items():
        want = _darkening(ref, m, open_floor)
        assert want > 0.3, name   # the reference's shadow beside each block is deep
        assert _darkening(img, m, open_floor) == pytest.approx(want, rel=0.10), name
