"""Camera options: near/far clip distances, lens shift, a set aspect and the frustum form."""
import math

import numpy as np
import pytest

import raytrace

W, H = 64, 48


def glow_scene(camera, objects=None):
    """Emissive quads facing the camera (+z), no lights: a pixel is the radiance of what it sees."""
    cam = {"position": [0, 0, 10], "look_at": [0, 0, 0], "fov": 40, **camera}
    objs = objects or [{"name": "dot", "type": "quad", "material": "glow", "size": [0.5, 0.5]}]
    return {"camera": cam, "materials": {"glow": {"emission": 1.0}, "dim": {"emission": 0.25}}, "objects": objs}


def image(scene, **kw):
    return raytrace.render(scene, width=W, height=H, spp=1, **kw).image[..., 0]


def centroid(img):
    ys, xs = np.nonzero(img > 0.5)
    return xs.mean(), ys.mean()


def test_shift_moves_the_image_by_the_expected_pixels():
    x0, y0 = centroid(image(glow_scene({})))
    x1, y1 = centroid(image(glow_scene({"shift": [0.25, 0.125]})))
    # the window moves a quarter of its width right and an eighth of its height up
    assert x1 - x0 == pytest.approx(-0.25 * W, abs=1e-9)
    assert y1 - y0 == pytest.approx(0.125 * H, abs=1e-9)


def test_aspect_sets_the_horizontal_view():
    # a view twice as wide as the image's own aspect squeezes the dot to half its width in pixels
    wide = image(glow_scene({"aspect": 2 * W / H}))
    plain = image(glow_scene({}))
    cols = lambda img: np.count_nonzero(img.max(axis=0) > 0.5)  # noqa: E731
    rows = lambda img: np.count_nonzero(img.max(axis=1) > 0.5)  # noqa: E731
    assert rows(wide) == rows(plain)
    assert cols(wide) == pytest.approx(cols(plain) / 2, abs=1)


TWO_QUADS = [{"name": "front", "type": "quad", "material": "glow", "size": [20, 20],
              "transforms": [{"translate": [0, 0, 3]}]},          # depth 7 from the camera
             {"name": "back", "type": "quad", "material": "dim", "size": [20, 20]}]   # depth 10


@pytest.mark.parametrize("clip,seen", [({}, 1.0), ({"near": 8}, 0.25), ({"far": 6}, 0.0),
                                       ({"near": 8, "far": 9.5}, 0.0), ({"far": 8}, 1.0)])
def test_clip_planes_cut_objects(clip, seen):
    img = image(glow_scene(clip, TWO_QUADS))
    # depth is along the view axis: the whole quad is cut, corners as well as the centre
    np.testing.assert_allclose(img, seen, atol=1e-6)


def test_near_plane_cuts_through_a_box():
    # a glowing box seen through a near plane inside it: the box's far inner faces show
    box = [{"name": "box", "type": "box", "material": "glow", "size": [2, 2, 2]}]
    ortho = lambda **clip: without_fov(glow_scene({"type": "orthographic", "view_height": 1.0, **clip}, box))  # noqa: E731
    assert image(ortho()).min() == pytest.approx(1.0)
    assert image(ortho(near=9.5)).min() == pytest.approx(1.0)   # the inside of the box
    assert image(ortho(near=11.5)).max() == 0.0                 # beyond the box


def test_frustum_equals_fov_aspect_and_shift():
    l, r, b, t, n = -0.2, 0.6, -0.1, 0.3, 1.0
    frustum = image(without_fov(glow_scene({"frustum": {"l": l, "r": r, "b": b, "t": t, "n": n, "f": 100}})))
    same = image(glow_scene({"fov": math.degrees(2 * math.atan((t - b) / (2 * n))), "aspect": (r - l) / (t - b),
                             "shift": [(r + l) / (2 * (r - l)), (t + b) / (2 * (t - b))], "near": n, "far": 100}))
    np.testing.assert_allclose(frustum, same, atol=1e-6)
    assert frustum.max() == 1.0


def without_fov(d):
    del d["camera"]["fov"]
    return d


@pytest.mark.parametrize("camera,message", [
    ({"frustum": {"l": -1, "r": 1, "b": -1, "t": 1, "n": 1}}, "camera.fov: give either frustum or fov"),
    ({"near": 5, "far": 2}, "camera.far: 2 is not beyond near = 5"),
    ({"shift": [0.1]}, "camera.shift: expected 2 numbers"),
    ({"aspect": 0}, r"camera.aspect: 0 is outside \(0"),
])
def test_bad_camera_keys(camera, message):
    with pytest.raises(raytrace.SceneError, match=message):
        raytrace.load_scene(glow_scene(camera))


def test_bad_frustum_keys():
    cam = {"frustum": {"l": 1, "r": -1, "b": -1, "t": 1, "n": 1}}
    d = without_fov(glow_scene(cam))
    with pytest.raises(raytrace.SceneError, match=r"camera.frustum.r: -1 is not right of l = 1"):
        raytrace.load_scene(d)
    d["camera"]["frustum"] = {"l": -1, "r": 1, "b": -1, "t": 1, "n": 1, "zz": 3}
    with pytest.raises(raytrace.SceneError, match="camera.frustum.zz: unknown key"):
        raytrace.load_scene(d)
