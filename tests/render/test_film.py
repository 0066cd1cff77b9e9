"""Image output: display mapping, HDR round trip, atomic writes."""
import numpy as np
import pytest

from raytrace.scene.image_files import read_rgbe
from raytrace.render.film import save_image, srgb_encode, to_8bit


def test_srgb_endpoints_and_midpoint():
    assert srgb_encode(np.array(0.0)) == 0.0
    assert srgb_encode(np.array(1.0)) == pytest.approx(1.0)
    assert srgb_encode(np.array(0.214041)) == pytest.approx(0.5, abs=1e-4)   # linear 0.214 is sRGB 0.5


def test_exposure_is_in_stops():
    img = np.full((1, 1, 3), 0.25, np.float32)
    np.testing.assert_array_equal(to_8bit(img, exposure=1.0), to_8bit(img * 2))
    assert to_8bit(np.full((1, 1, 3), np.nan))[0, 0, 0] == 0


def test_hdr_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    img = (rng.random((5, 7, 3)) * 100).astype(np.float32)
    save_image(tmp_path / "a.hdr", img)
    back = read_rgbe(tmp_path / "a.hdr")
    # RGBE keeps 8 mantissa bits relative to each pixel's brightest channel
    assert np.all(np.abs(back - img) <= img.max(axis=2, keepdims=True) / 128)
    assert np.abs(back - img).max() > 0  # it is a lossy format: the check above is not vacuous


def test_failed_write_leaves_nothing(tmp_path):
    with pytest.raises(ValueError):
        save_image(tmp_path / "a.exr", np.zeros((2, 2, 3), np.float32)) if not _has_exr() else \
            save_image(tmp_path / "a.bmp", np.zeros((2, 2, 3), np.float32))
    assert list(tmp_path.iterdir()) == []


def _has_exr():
    try:
        import OpenEXR  # noqa: F401
        return True
    except ImportError:
        return False
