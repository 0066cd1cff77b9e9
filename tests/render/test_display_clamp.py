"""The display image clamps each sample before the pixel's average: a pixel a quarter covered by a
lamp of radiance 14 shows a quarter white, not white; the linear (HDR) image keeps the mean."""
import numpy as np
import pytest
from PIL import Image

import raytrace
from raytrace.numerics import srgb_encode


def quarter_lamp(background=0.0):
    """One pixel (a 1 × 1 orthographic view); a lamp of radiance 14 over its top-left quarter."""
    return {"camera": {"type": "orthographic", "position": [0, 0, 5], "look_at": [0, 0, 0], "view_height": 1.0},
            "background": background, "materials": {"lamp": {"emission": 14.0}},
            "objects": [{"name": "lamp", "type": "quad", "material": "lamp", "size": [0.5, 0.5],
                         "transforms": [{"translate": [-0.25, 0.25, 0]}]}]}


def render(scene, **kw):
    # 16 spp: a 4 × 4 jittered grid, 4 of its strata exactly on the lamp
    return raytrace.render(scene, width=1, height=1, spp=16, **kw)


def test_quarter_covered_pixel_is_a_quarter_white(tmp_path):
    r = render(quarter_lamp())
    assert r.image[0, 0, 0] == pytest.approx(14 * 0.25, rel=1e-6)   # the linear mean is kept
    assert r.display[0, 0, 0] == pytest.approx(0.25, rel=1e-6)
    r.save(tmp_path / "p.png")
    r.save(tmp_path / "p.npy")
    expect = round(255 * float(srgb_encode(np.array(0.25))))
    assert np.asarray(Image.open(tmp_path / "p.png"))[0, 0, 0] == expect == 137
    assert np.asarray(r.to_pil())[0, 0, 0] == expect
    assert np.load(tmp_path / "p.npy")[0, 0, 0] == pytest.approx(3.5, rel=1e-6)


def test_the_cli_output_path_writes_the_display_image(tmp_path):
    render(quarter_lamp(background=0.2), out=str(tmp_path / "q.png"))
    # a quarter white and three quarters the background's 0.2, not white
    assert np.asarray(Image.open(tmp_path / "q.png"))[0, 0, 0] == round(255 * float(srgb_encode(np.array(0.4))))


def test_unsaturated_pixels_are_unchanged_and_exposure_applies_per_sample(tmp_path):
    r = render(quarter_lamp(), exposure=-4)      # 14/16 < 1: nothing clamps
    assert r.display[0, 0, 0] == pytest.approx(14 / 16 * 0.25, rel=1e-6)
    # written at another exposure than the render's, the mean is clamped as before
    r.save(tmp_path / "e.png", exposure=0)
    assert np.asarray(Image.open(tmp_path / "e.png"))[0, 0, 0] == 255
