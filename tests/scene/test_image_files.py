"""Reading image files written by other programs: Radiance ``.hdr`` with run-length encoded (and
flat, and old-style run-length) scanlines in every orientation, and 16-bit PNG textures at their
16 bits."""
from __future__ import annotations

import pathlib

import numpy as np
import pytest
from PIL import Image

import raytrace
from raytrace.render.film import write_rgbe
from raytrace.scene.image_files import decode_rgbe, read_image, read_rgbe

DATA = pathlib.Path(__file__).parent / "data"
HEADER = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n"


def analytic_image(h=16, w=40):
    """What ``data/analytic_rle.hdr`` holds (data/README.md)."""
    y, x = np.mgrid[0:h, 0:w].astype(np.float64)
    img = np.stack([4.0 * (x + 1) / w, (y + 1) / h, np.where(x < 20, 0.25, 0.0)], -1)
    img[min(3, h - 1), min(7, w - 1)] = [1000.0, 0.5, 2.0]
    return img.astype(np.float32)


def within_rgbe_precision(a, b):
    """RGBE keeps 8 bits of mantissa of each pixel's largest channel."""
    scale = np.maximum(np.abs(b).max(axis=2, keepdims=True), 1e-30)
    return np.all(np.abs(a - b) <= scale / 128)


def test_reads_the_run_length_encoded_file_opencv_wrote():
    data = (DATA / "analytic_rle.hdr").read_bytes()
    start = data.index(b"\n", data.index(b"\n\n") + 2) + 1
    assert data[start:start + 4] == b"\x02\x02\x00\x28" and len(data) < 16 * 40 * 4   # RLE scanlines
    img = read_rgbe(DATA / "analytic_rle.hdr")
    assert img.shape == (16, 40, 3) and img.dtype == np.float32
    assert within_rgbe_precision(img, analytic_image())


def test_agrees_with_opencv_on_what_opencv_writes(tmp_path):
    cv2 = pytest.importorskip("cv2")  # the `test` extra installs opencv-python-headless
    rng = np.random.default_rng(1)
    img = (rng.random((64, 128, 3)) ** 3 * 50).astype(np.float32)
    img[10:20, 30:90] = [2.0, 0.5, 0.125]       # runs
    img[40] = 0.0                               # a black row: zero exponents
    cv2.imwrite(str(tmp_path / "x.hdr"), img[..., ::-1])
    theirs = cv2.imread(str(tmp_path / "x.hdr"), cv2.IMREAD_ANYDEPTH | cv2.IMREAD_COLOR)[..., ::-1]
    ours = read_rgbe(tmp_path / "x.hdr")
    assert ours.shape == (64, 128, 3) and np.array_equal(ours, theirs)
    assert within_rgbe_precision(ours, img)


def test_reads_back_our_own_flat_files(tmp_path):
    img = analytic_image(5, 7)
    write_rgbe(tmp_path / "flat.hdr", img)
    assert within_rgbe_precision(read_rgbe(tmp_path / "flat.hdr"), img)


def _pixels(rgbe_rows):
    return np.array(rgbe_rows, np.uint8)


def test_old_style_run_lengths_and_orientations():
    # one 2×3 picture: row 0 = (A, A, A) as A and a repeat of 2, row 1 = B, C, C as B, C, repeat 1
    a, b, c = [128, 64, 32, 129], [16, 16, 16, 130], [200, 0, 0, 128]
    body = bytes(a + [1, 1, 1, 2] + b + c + [1, 1, 1, 1])
    img = decode_rgbe(HEADER + b"-Y 2 +X 3\n" + body)
    expect = lambda p: np.array(p[:3]) * 2.0 ** (p[3] - 136)  # noqa: E731
    assert np.allclose(img[0], [expect(a)] * 3) and np.allclose(img[1], [expect(b), expect(c), expect(c)])
    flat = bytes(a + b + c + c + a + b)         # the same six pixels, stored in other orders
    grid = np.array([expect(p) for p in (a, b, c, c, a, b)]).reshape(2, 3, 3)
    assert np.allclose(decode_rgbe(HEADER + b"-Y 2 +X 3\n" + flat), grid)
    assert np.allclose(decode_rgbe(HEADER + b"+Y 2 +X 3\n" + flat), grid[::-1])
    assert np.allclose(decode_rgbe(HEADER + b"-Y 2 -X 3\n" + flat), grid[:, ::-1])
    # scanlines as columns: "+X 2 -Y 3" stores column 0 top to bottom, then column 1
    assert np.allclose(decode_rgbe(HEADER + b"+X 2 -Y 3\n" + flat), grid.reshape(2, 3, 3).transpose(1, 0, 2))


@pytest.mark.parametrize("data,match", [
    (b"P6\n", "signature"),
    (HEADER.replace(b"rle_rgbe", b"rle_xyze") + b"-Y 1 +X 1\n\0\0\0\0", "only 32-bit_rle_rgbe"),
    (HEADER + b"-Y 2 +Y 2\n", "resolution"),
    (HEADER + b"-Y 2 +X 3\n" + bytes(8), "truncated"),
    (HEADER + b"-Y 1 +X 8\n" + b"\x02\x02\x00\x08" + b"\x89\x00", "overflows"),
])
def test_malformed_files_are_one_clear_error(data, match):
    with pytest.raises(ValueError, match=match):
        decode_rgbe(data, "sky.hdr")


def test_an_rle_environment_map_in_a_scene(tmp_path):
    import shutil
    shutil.copy(DATA / "analytic_rle.hdr", tmp_path / "sky.hdr")
    sc = raytrace.load_scene({"camera": {"position": [0, 0, 5], "look_at": [0, 0, 0]}, "environment": "sky.hdr",
                              "materials": {"m": {"kd": 0.5}}, "objects": [{"type": "uv_sphere", "material": "m"}]},
                             base_dir=str(tmp_path))
    assert sc.environment.shape == (16, 40, 3)
    assert within_rgbe_precision(sc.environment, analytic_image())


def _write_png16(path, rgb16):
    png = pytest.importorskip("png")  # pypng, a dependency
    h, w, planes = rgb16.shape
    png.Writer(w, h, greyscale=planes == 1, bitdepth=16).write(open(path, "wb"), rgb16.reshape(h, w * planes).tolist())


def test_16_bit_png_keeps_its_16_bits(tmp_path):
    rng = np.random.default_rng(2)
    rgb = rng.integers(0, 65536, (3, 5, 3)).astype(np.uint16)
    rgb[0, 0] = [0x1234, 0x1200, 0x12FF]         # the same high byte: 8 bits would make them equal
    _write_png16(tmp_path / "t16.png", rgb)
    assert Image.open(tmp_path / "t16.png").mode == "RGB"  # Pillow itself gives 8 bits here
    got = read_image(tmp_path / "t16.png")
    assert got.dtype == np.float64 and np.array_equal(np.rint(got * 65535).astype(np.uint16), rgb)
    grey = rng.integers(0, 65536, (4, 2, 1)).astype(np.uint16)
    _write_png16(tmp_path / "g16.png", grey)
    assert np.array_equal(np.rint(read_image(tmp_path / "g16.png") * 65535), np.repeat(grey, 3, axis=2))


def test_a_16_bit_png_texture_loads_at_16_bits(tmp_path):
    rgb = np.array([[[0x1234, 0x1200, 0x12FF], [65535, 0, 300]]], np.uint16)
    _write_png16(tmp_path / "t16.png", rgb)
    sc = raytrace.load_scene({"camera": {"position": [0, 0, 5], "look_at": [0, 0, 0]},
                              "materials": {"m": {"kd_texture": "t16.png"}, "h": {"kd": 0.5, "bump_texture": "t16.png"}},
                              "objects": [{"type": "quad", "material": "m"}, {"type": "quad", "material": "h"}]},
                             base_dir=str(tmp_path))
    data = [t for t in sc.textures if t.name == "t16.png"]
    stored = rgb[::-1] / 65535.0
    assert any(np.allclose(t.texels, stored, atol=1e-9) for t in data)     # the bump map: as stored
    colour = np.where(stored <= 0.04045, stored / 12.92, ((stored + 0.055) / 1.055) ** 2.4)
    assert any(np.allclose(t.texels, colour, atol=1e-9) for t in data)     # the colour map: sRGB-decoded
    assert len({t.texels[0, 0, 0] for t in data} | {t.texels[0, 0, 1] for t in data}) == 4


def test_8_bit_textures_read_as_before(tmp_path):
    px = np.random.default_rng(3).integers(0, 256, (4, 4, 3)).astype(np.uint8)
    Image.fromarray(px).save(tmp_path / "t8.png")
    assert np.array_equal(read_image(tmp_path / "t8.png"), px / 255.0)


def test_png_environment_map_loads_sRGB_decoded(tmp_path):
    import numpy as np
    from PIL import Image

    import raytrace
    Image.fromarray(np.full((8, 16, 3), 188, np.uint8)).save(tmp_path / "env.png")
    sc = raytrace.load_scene({"environment": "env.png", "camera": {"position": [0, 0, 5], "look_at": [0, 0, 0]},
                              "materials": {"m": {"kd": 0.5}}, "objects": [{"type": "quad", "material": "m"}]},
                             base_dir=str(tmp_path))
    assert sc.environment.shape == (8, 16, 3)
    assert np.allclose(sc.environment, ((188 / 255 + 0.055) / 1.055) ** 2.4, rtol=1e-6)
