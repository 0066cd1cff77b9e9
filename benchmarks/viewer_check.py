"""Check a bake end to end: the glTF-Validator's summary, and our viewer in headless Chromium
against ``--preview`` from the scene's camera; writes the pair of pictures for the docs.

    python benchmarks/viewer_check.py [SCENE] [--max-patch-area A] [--size 256] [--img docs/img]

Needs Node with ``tests/.node`` (``npm install --prefix tests/.node gltf-validator``) and
``chromium`` (both installed by .ci/run). Prints one JSON object: the validator's issue counts,
the bake's patches and the mean |browser − preview| in 8-bit sRGB steps.
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
import threading

import numpy as np
from PIL import Image

import radiosity
from radiosity.tools import viewer
from raytrace.scene.model import shipped_scene

ROOT = pathlib.Path(__file__).resolve().parents[1]


def validate(path) -> dict:
    r = subprocess.run(["node", str(ROOT / "tests" / "gltf_validate.cjs"), str(path)], capture_output=True, text=True)
    if r.returncode not in (0, 1):
        sys.exit(f"glTF-Validator failed: {r.stderr.strip()}")
    return json.loads(r.stdout)


def screenshot(url: str, size: int, out, profile) -> np.ndarray:
    window = max(size, 512)   # headless Chromium lays out no narrower than ~500 px: crop the canvas
    subprocess.run([shutil.which("chromium") or "chromium", "--headless", "--no-sandbox", "--disable-gpu",
                    "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--hide-scrollbars",
                    f"--user-data-dir={profile}", f"--window-size={window},{window}", "--virtual-time-budget=30000",
                    f"--screenshot={out}", url], capture_output=True, timeout=300, check=True)
    return np.asarray(Image.open(out).convert("RGB"))[:size, :size]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("scene", nargs="?", default=shipped_scene("cornell_box_classic.toml"))
    p.add_argument("--max-patch-area", type=float)
    p.add_argument("--size", type=int, default=256)
    p.add_argument("--img", default=str(ROOT / "docs" / "img"), help="where the screenshot pair goes ('' : nowhere)")
    args = p.parse_args(argv)
    with tempfile.TemporaryDirectory() as d:
        glb, prev = os.path.join(d, "bake.glb"), os.path.join(d, "preview.png")
        st = radiosity.bake(args.scene, glb, max_patch_area=args.max_patch_area, preview=prev, preview_size=args.size)
        report = validate(glb)
        server = viewer.make_server(glb)
        threading.Thread(target=server.serve_forever, daemon=True).start()
        try:
            shot = screenshot(viewer.url(server, f"ui=0&width={args.size}&height={args.size}"), args.size,
                              os.path.join(d, "shot.png"), os.path.join(d, "profile"))
        finally:
            server.shutdown()
        preview = np.asarray(Image.open(prev).convert("RGB"))
        diff = float(np.abs(shot.astype(np.float64) - preview).mean())
        if args.img:
            Image.fromarray(shot).save(os.path.join(args.img, "viewer_screenshot.png"), optimize=True)
            Image.fromarray(preview).save(os.path.join(args.img, "viewer_preview.png"), optimize=True)
    issues = report["issues"]
    print(json.dumps({"scene": str(args.scene), "patches": st["patches"], "baked_vertices": st["baked_vertices"],
                      "validator": {k: issues[k] for k in ("numErrors", "numWarnings", "numInfos", "numHints")},
                      "validator_messages": issues["messages"], "size": args.size,
                      "mean_abs_diff_8bit": round(diff, 3)}, indent=1))
    return 0 if issues["numErrors"] == 0 and issues["numWarnings"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
