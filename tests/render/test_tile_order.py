"""The order a distributed render's pieces start in (raytrace.render.tile_order): costliest first."""
import numpy as np

import raytrace
from raytrace.render import tile_order
from raytrace.render.split import tiles
from raytrace.scene.model import Camera, shipped_scene


def test_screen_box_inverts_the_camera_mapping():
    cam = Camera("perspective", np.array([0.0, 0.0, 10.0]), np.zeros(3), np.array([0.0, 1.0, 0.0]), fov_deg=90.0)
    # at distance 10 a 90° view spans ±10 vertically and ±20 horizontally (aspect 2): the box
    # [−10, 10] × [0, 5] at z = 0 covers the right half and the upper quarter to the middle
    box = tile_order.screen_box(cam, 200, 100, np.array([0.0, 0.0, 0.0]), np.array([10.0, 5.0, 0.0]))
    assert np.allclose(box, (100, 25, 150, 50))
    assert tile_order.screen_box(cam, 200, 100, np.array([0, 0, 11.0]), np.array([1, 1, 12.0])) is None
    assert tile_order.screen_box(cam, 200, 100, np.array([0, 0, 5.0]), np.array([1, 1, 12.0])) == (0, 0, 200, 100)
    ortho = Camera("orthographic", np.array([0.0, 0.0, 10.0]), np.zeros(3), np.array([0.0, 1.0, 0.0]), view_height=4.0)
    assert np.allclose(tile_order.screen_box(ortho, 100, 100, np.array([-1.0, -1, 0]), np.array([1.0, 1, 0])),
                       (25, 25, 75, 75))


def test_the_tiles_over_glass_come_first_and_every_tile_once():
    scene = raytrace.load_scene(shipped_scene("cornell_box.toml"))
    pieces = tiles((0, 0, 512, 512), 128)
    items = [(0, p, scene.camera, {}) for p in pieces]
    order = tile_order.costliest_first(items, scene, 512, 512)
    assert sorted(it[1] for it in order) == sorted(pieces)
    glass = next(i for i, o in enumerate(scene.objects) if o.name == "glass_sphere")
    x0, y0, x1, y1 = tile_order.screen_box(scene.camera, 512, 512, scene.objects[glass].vertices.min(axis=0),
                                          scene.objects[glass].vertices.max(axis=0))
    first = order[0][1]
    assert first[0] < x1 and first[2] > x0 and first[1] < y1 and first[3] > y0   # over the glass sphere
    plain = tile_order.piece_costs(scene, scene.camera, 512, 512, [pieces[0]])   # the top-left: walls only
    assert plain[0] == 128 * 128
