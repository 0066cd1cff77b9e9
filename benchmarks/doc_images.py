"""The pictures of docs/scene-format.md's rendering options: texture filters on a distant checker
(1 spp), a glass sphere's shadow with and without ``shadows_through_glass``, per-vertex colours,
and a lamp's edge with each sample clamped before the pixel average and with the mean clamped.

    python benchmarks/doc_images.py   # docs/img/texture_filters.png, glass_shadow.png, vertex_colors.png, lamp_edges.png
"""
from __future__ import annotations

import pathlib
import sys
import tempfile

import numpy as np
from PIL import Image, ImageDraw

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import raytrace  # noqa: E402

IMG = ROOT / "docs" / "img"


def labelled(images, labels, columns=2):
    w, h = images[0].size
    sheet = Image.new("RGB", (w * columns, h * ((len(images) + columns - 1) // columns)))
    for i, (im, text) in enumerate(zip(images, labels)):
        x, y = (i % columns) * w, (i // columns) * h
        sheet.paste(im, (x, y))
        ImageDraw.Draw(sheet).text((x + 6, y + 4), text, fill=(255, 200, 60))
    return sheet


def texture_filters():
    folder = pathlib.Path(tempfile.mkdtemp())
    ij = np.add.outer(np.arange(64) // 8, np.arange(64) // 8) % 2
    Image.fromarray(np.where(ij[..., None] == 0, 230, 26).repeat(3, 2).astype(np.uint8)).save(folder / "chk.png")
    images, names = [], ["nearest", "bilinear", "trilinear", "anisotropic"]
    for f in names:
        d = {"camera": {"position": [0, 1, 0], "look_at": [0, 0.8, -10], "fov": 40}, "ambient": 1.0,
             "materials": {"floor": {"kd_texture": "chk.png", "texture_scale": [50, 50], "texture_filter": f}},
             "objects": [{"name": "floor", "type": "quad", "material": "floor", "size": [400, 400],
                          "transforms": [{"rotate": [1, 0, 0], "degrees": -90}]}]}
        images.append(raytrace.render(raytrace.load_scene(d, base_dir=str(folder)), width=320, height=200,
                                      spp=1).to_pil())
    labelled(images, [f"{n} (1 spp)" for n in names]).save(IMG / "texture_filters.png")


def glass_shadow():
    d = {"camera": {"position": [0, 3, 5], "look_at": [0, 0.4, 0], "fov": 40}, "ambient": 0.05,
         "materials": {"floor": {"kd": 0.8}, "glass": {"kd": 0.0, "kt": 1.0, "ior": 1.5, "ks": 0.3, "shininess": 200},
                       "clay": {"kd": [0.7, 0.3, 0.2]}},
         "lights": [{"type": "point", "position": [2, 5, 2], "intensity": 60}],
         "objects": [{"name": "floor", "type": "quad", "material": "floor", "size": [8, 8],
                      "transforms": [{"rotate": [1, 0, 0], "degrees": -90}]},
                     {"name": "ball", "type": "icosphere", "radius": 0.6, "material": "glass",
                      "transforms": [{"translate": [-0.8, 0.6, 0]}]},
                     {"name": "box", "type": "box", "size": [0.8, 0.8, 0.8], "material": "clay",
                      "transforms": [{"translate": [0.9, 0.4, -0.3]}]}]}
    on = raytrace.render(d, width=320, height=240, spp=4).to_pil()
    off = raytrace.render(d, width=320, height=240, spp=4, effects={"shadows_through_glass": False}).to_pil()
    labelled([off, on], ["shadows_through_glass = off", "on (default with glass)"]).save(IMG / "glass_shadow.png")


def vertex_colors():
    d = {"camera": {"position": [0, 0, 3], "look_at": [0, 0, 0], "fov": 40}, "ambient": 0.1,
         "materials": {"m": {"kd": 0.9}},
         "lights": [{"type": "directional", "direction": [0, 0, -1], "intensity": 3.0}],
         "objects": [{"name": "tri", "type": "mesh", "material": "m",
                      "vertices": [[-0.9, -0.7, 0], [0.9, -0.7, 0], [0, 0.85, 0]], "faces": [[0, 1, 2]],
                      "colors": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}]}
    raytrace.render(d, width=240, height=200, spp=4).to_pil().save(IMG / "vertex_colors.png")


def lamp_edges():
    from raytrace.render.film import to_8bit
    r = raytrace.render(str(ROOT / "scenes" / "cornell_box_classic.toml"), width=128, height=128, spp=4)
    e = r.display_exposure
    rows = np.flatnonzero(r.image[..., 0].max(axis=1) * 2 ** e > 10)
    cols = np.flatnonzero(r.image[..., 0].max(axis=0) * 2 ** e > 10)
    y0, x0 = max(int(rows.min()) - 4, 0), max(int(cols.min()) - 4, 0)
    box = (slice(y0, y0 + 24), slice(x0, x0 + 48))
    big = lambda a: Image.fromarray(a[box]).resize((48 * 5, 24 * 5), Image.NEAREST)  # noqa: E731
    labelled([big(to_8bit(r.image, e)), big(to_8bit(r.image, e, r.display))],
             ["mean, then clamp (before)", "clamp per sample, then mean"]).save(IMG / "lamp_edges.png")


if __name__ == "__main__":
    lamp_edges()
    texture_filters()
    glass_shadow()
    vertex_colors()
