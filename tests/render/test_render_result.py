"""A RenderResult saves what the command line writes, and gives the display image."""
import numpy as np
from PIL import Image

import raytrace
from raytrace.render.film import to_8bit
from raytrace.scene.image_files import read_rgbe


def test_save_and_to_pil_match_the_cli_files(tmp_path):
    res = raytrace.render(raytrace.scenes.path("spheres"), width=16, height=12, spp=1,
                          out=str(tmp_path / "cli.png"), hdr=str(tmp_path / "cli.hdr"))
    res.save(tmp_path / "api.png")
    res.save(tmp_path / "api.hdr")
    res.save(tmp_path / "api.npy")
    assert (tmp_path / "api.png").read_bytes() == (tmp_path / "cli.png").read_bytes()
    assert np.array_equal(read_rgbe(tmp_path / "api.hdr"), read_rgbe(tmp_path / "cli.hdr"))
    assert np.array_equal(np.load(tmp_path / "api.npy"), res.image)
    pil = res.to_pil()
    assert pil.size == (16, 12) and np.array_equal(np.asarray(pil), np.asarray(Image.open(tmp_path / "cli.png")))
    assert np.array_equal(np.asarray(res.to_pil(exposure=1.0)), to_8bit(res.image, 1.0))


def test_packages_are_typed():
    import pathlib

    import radiosity
    for pkg in (raytrace, radiosity):
        assert (pathlib.Path(pkg.__file__).parent / "py.typed").is_file()
