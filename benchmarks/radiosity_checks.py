"""The figures of the radiosity issue's "Why" list, measured again on the current code
(docs/accuracy.md, "Radiosity checks").

    python benchmarks/radiosity_checks.py [--quick] [--json OUT]

One function per defect rebuilds its scene (the scenes tests/radiosity builds) and measures what
the issue measured; the table puts each current figure beside the "before" figure the issue quotes.
``--quick`` skips the slow checks (the renders, the bakes of shipped scenes, ρ = 0.999).
"""
import argparse
import json
import math
import pathlib
import sys
import tempfile
import time
from dataclasses import replace

import numpy as np
import trimesh
from PIL import Image, ImageDraw

ROOT = pathlib.Path(__file__).resolve().parents[1]
# the test scenes (tests/radiosity_scenes.py), then this checkout's own packages before them: the
# folder tests/radiosity would otherwise stand in for the package where it is installed editable
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT))

import radiosity  # noqa: E402
import raytrace  # noqa: E402
from radiosity import analytic, balance, two_pass  # noqa: E402
from radiosity.form_factors import scene_patches  # noqa: E402
from radiosity.solver import METHODS, solve as solve_matrix  # noqa: E402
from radiosity_scenes import CAM, gap_room, mesh, object_ff, plates, quad, room_with_cube  # noqa: E402
from raytrace.accel.accel import Accel  # noqa: E402
from raytrace.scene.loading import load_scene  # noqa: E402

SCENES = pathlib.Path(__file__).resolve().parents[1] / "scenes"
ROWS = []          # (bullet, measure, before, now)


def row(bullet, measure, before, now):
    ROWS.append({"bullet": bullet, "measure": measure, "before": before, "now": now})
    print(f"| {bullet} | {measure} | {before} | {now} |", flush=True)


def inward_box(**mat):
    return {"camera": CAM, "materials": {"w": mat}, "objects": [mesh("box", trimesh.creation.box(), "w", True)]}


def pixel(scene, p):
    """The (row, column) where the perspective camera of ``scene`` sees world point ``p``."""
    cam = scene.camera
    eye, fwd = np.asarray(cam.position, float), np.asarray(cam.look_at, float) - np.asarray(cam.position, float)
    fwd /= np.linalg.norm(fwd)
    right = np.cross(fwd, cam.up)
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    d = np.asarray(p, float) - eye
    t = math.tan(math.radians(cam.fov_deg) / 2)
    x, y = d @ right / (d @ fwd) / t, d @ up / (d @ fwd) / t
    return (1 - y) / 2, (1 + x) / 2


def window_mean(img, frac, half=2):
    h, w = img.shape[:2]
    r, c = int(frac[0] * h), int(frac[1] * w)
    return float(img[r - half:r + half + 1, c - half:c + half + 1].mean())


def polygon_mask(scene, corners, shape):
    """The pixels whose square lies wholly inside the image of the world polygon ``corners``."""
    h, w = shape
    draw = Image.new("L", (w, h))
    ImageDraw.Draw(draw).polygon([(c * w, r * h) for r, c in (pixel(scene, p) for p in corners)], fill=1)
    m = np.asarray(draw, bool)
    inner = m.copy()
    for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
        inner &= np.roll(m, (dr, dc), axis=(0, 1))
    return inner


# -- the checks, in the order ---------------------------------------------------------------

def radiosity_on_darker(size=256, spp=16):
    """Linear radiance (channel mean) of the short block's top (every pixel wholly inside it) and of
    the back wall (5×5 pixels between the lamp and the tall block) in the classic box, the plain
    render against ``--effect radiosity=on``."""
    scene = load_scene(str(SCENES / "cornell_box_classic.toml"))
    plain = raytrace.render(scene, width=size, height=size, spp=spp).image
    on = two_pass.render(scene, width=size, height=size, spp=spp).image
    top = polygon_mask(scene, [(130, 165, 65), (82, 165, 225), (240, 165, 272), (290, 165, 114)], plain.shape[:2])
    back = pixel(scene, (278.0, 420.0, 559.2))
    row("radiosity=on darker", f"classic box short block top ({top.sum()} px): off → on", "0.71 → 0.26",
        f"{plain[top].mean():.3f} → {on[top].mean():.3f}")
    row("radiosity=on darker", "classic box back wall: off → on", "0.51 → 0.24",
        f"{window_mean(plain, back):.3f} → {window_mean(on, back):.3f}")


def bake_preview_exposure(size=64):
    """The bake preview against the two-pass render with ``--gather 0`` at the scene's exposure:
    the exposure the bake used and the ratio of the two PNGs' means in stops."""
    classic = load_scene(str(SCENES / "cornell_box_classic.toml"))
    darker = replace(classic, render={**classic.render, "exposure": -1.5})
    for name, scene in (("cornell_box_classic.toml", classic), ("classic, [render] exposure = −1.5", darker),
                        ("cornell_box.toml", load_scene(str(SCENES / "cornell_box.toml")))):
        with tempfile.TemporaryDirectory() as tmp:
            st = radiosity.bake(scene, f"{tmp}/b.glb", preview=f"{tmp}/p.png", preview_size=size)
            two_pass.render(scene, width=size, height=size, spp=4, gather=0, out=f"{tmp}/r.png")
            p = np.asarray(Image.open(f"{tmp}/p.png").convert("RGB"), np.float64).mean()
            r = np.asarray(Image.open(f"{tmp}/r.png").convert("RGB"), np.float64).mean()
        row("bake preview exposure", f"{name}: preview exposure / scene's; PNG means in stops",
            "0 / −1.5 (1.5 stops)" if name == "cornell_box_classic.toml" else "—",
            f"{st['exposure']:g} / {scene.render['exposure']:g}; {math.log2(p / r):+.3f} stops")


def punctual_lights_default_scene():
    """``radiosity bake scenes/cornell_box.toml`` (point light, spheres): patches and seconds."""
    scene = load_scene(str(SCENES / "cornell_box.toml"))
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        st = radiosity.bake(scene, f"{tmp}/b.glb")
        wall = time.perf_counter() - t
    row("punctual lights", "bake cornell_box.toml: patches, wall s",
        "fails: 36336 patches need ~25 GiB", f"{st['patches']} patches, {wall:.1f} s, "
        f"{st.get('punctual_lights', '?')} punctual light(s) fed")
    sol = radiosity.solve(scene)
    pt = sol.patches
    floor = pt.object == [o.name for o in scene.objects].index("floor")
    indirect = sol.B - sol.E - sol.direct_punctual
    x = pt.centroid[:, 0]
    ratio = [(indirect[m, 0] * pt.area[m]).sum() / (indirect[m, 1] * pt.area[m]).sum()
             for m in (floor & (x > 450), floor & (x < 100))]
    row("punctual lights", "cornell_box.toml floor, indirect B − E − ρ·H: R/G by the red wall, by the green",
        "no indirect light (no bleeding)", f"{ratio[0]:.2f}, {ratio[1]:.2f}")


def spheres_no_emitter():
    scene = load_scene(str(SCENES / "spheres.toml"))
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        try:
            st = radiosity.bake(scene, f"{tmp}/b.glb")
            now = f"bakes: {st['patches']} patches in {time.perf_counter() - t:.1f} s"
        except (ValueError, RuntimeError) as e:
            now = f"refused in {time.perf_counter() - t:.2f} s: {str(e).splitlines()[0]}"
    row("spheres.toml", "radiosity bake spheres.toml", "14 s of form factors, then \"no emissive material\"", now)


def montecarlo_near_field():
    """Closed unit box: Monte Carlo rows and the furnace B = E/(1 − ρ); the near-field square; the
    perpendicular plates at 16 samples."""
    pt, F, _ = radiosity.form_factors(inward_box(kd=0.5, emission=0.3), max_patch_area=0.05, method="montecarlo")
    row("Monte Carlo near field", f"closed box ({pt.count} patches) rows: max \\|row − 1\\|", "0.35–0.47",
        f"{np.abs(F.sum(axis=1) - 1).max():.1e}")
    for rho, before in ((0.5, "23.5 %"), (0.9, "63 %")):
        exact = np.pi * 0.3 / (1 - rho)
        R, E = np.full((pt.count, 3), rho), np.full((pt.count, 3), np.pi * 0.3)
        errs = {m: np.abs(solve_matrix(F, R, E, method=m, tol=1e-8, max_iters=100000, areas=pt.area).B / exact - 1)
                .max() for m in METHODS}
        row("Monte Carlo near field", f"furnace ρ = {rho}: max \\|B/exact − 1\\| by solver",
            before + " (every solver)",
            ", ".join(f"{m} {100 * e:.1e} %" for m, e in errs.items()))
    small = quad("s", [{"rotate": [1, 0, 0], "degrees": 180}, {"translate": [0.1, 0.2, 0.001]}], size=(0.01, 0.01))
    pt, F, _ = radiosity.form_factors(plates(quad("a", []), small), method="montecarlo", samples=16)
    row("Monte Carlo near field", "0.01² square 0.001 above a unit square: F (exact 0.999997)", "0.0072",
        f"{object_ff(pt, F, 1, 0):.7f}")
    b = quad("b", [{"rotate": [1, 0, 0], "degrees": -90}, {"translate": [0, -0.5, 0.5]}])
    pt, F, _ = radiosity.form_factors(plates(quad("a", []), b), max_patch_area=0.005, method="montecarlo", samples=16)
    exact = analytic.perpendicular_rectangles(1, 1, 1)
    row("Monte Carlo near field", "perpendicular plates, 16 samples: F/exact − 1 (a→b, b→a)", "−7 … −8 %",
        f"{100 * (object_ff(pt, F, 0, 1) / exact - 1):+.2f} %, {100 * (object_ff(pt, F, 1, 0) / exact - 1):+.2f} %")


def cube_rows(samples=(None, 16)):
    """A unit cube floating (z = 0.7) and standing (z = 0) in a closed ρ = 0.9 room: the rows of the
    patches not buried, and B against the furnace's closed form; default settings and 16 samples."""
    exact = np.pi * 0.3 / (1 - 0.9)
    for z, name, before in ((0.7, "floating", "min 0.983 (mean 0.994)"), (0.0, "standing", "min 0.866")):
        for s in samples:
            kw = {} if s is None else {"samples": s}
            sol = radiosity.solve(room_with_cube(z), max_patch_area=0.1, solver="gauss-seidel", tol=1e-8, **kw)
            live = sol.openness > 0
            r, e = sol.row_sums[live], sol.B[live, 0] / exact - 1
            label = f"{sol.stats['samples']} samples" + (" (default)" if s is None else "")
            row("visibility rows", f"cube {name}, {label}: rows min … max (mean)", before,
                f"{r.min():.5f} … {r.max():.5f} ({r.mean():.5f})")
            row("visibility rows", f"cube {name}, {label}: B mean / worst error",
                "−0.9 % / −13.6 % (the issue's, for the two cubes)",
                f"{100 * e.mean():+.2f} % / {100 * e[np.abs(e).argmax()]:+.2f} %")


def buried_contact_faces():
    sol = radiosity.solve(room_with_cube(0.0), max_patch_area=0.1, solver="gauss-seidel", tol=1e-8)
    s, pt = sol.stats, sol.patches
    bottom = (pt.object == 1) & (pt.normal[:, 2] < -0.5)
    esc = max(s["power_escaped"]) / max(s["power_emitted"])
    row("buried contact faces", "standing cube: bottom openness (max), closed, row_sum_error, escaped/emitted",
        "1, False, None, 2.3 %",
        f"{sol.openness[bottom].max():g}, {s['closed']}, {s['row_sum_error']:.1e}, {100 * esc:.1e} %")
    room = trimesh.creation.box(extents=(4, 4, 3))
    inner = trimesh.creation.box(extents=(0.2, 0.2, 0.2))
    inner.apply_translation((0.3, 0.3, 0.3))
    scene = {"camera": CAM, "materials": {"w": {"kd": 0.5, "emission": 0.3}},
             "objects": [mesh("room", room, "w", True), mesh("shell", trimesh.creation.box(extents=(1, 1, 1)), "w"),
                         mesh("inner", inner, "w")]}
    sol = radiosity.solve(scene, form_factors="montecarlo", max_patch_area=0.2, samples=4, tol=1e-8)
    s = sol.stats
    esc = max(s["power_escaped"]) / max(s["power_emitted"])
    row("buried contact faces", "patch sealed inside a cube: row_sum_error, escaped/emitted",
        "1.0, its emission escaped", f"{s['row_sum_error']:.1e}, {100 * esc:.1e} %")


def escape_fraction_cosine(rays=100000):
    facing = [{"rotate": [1, 0, 0], "degrees": 180}, {"translate": [0, 0, 1]}]
    scene = load_scene(plates(quad("a", []), quad("b", facing)))
    esc = balance.escape_fraction(scene, Accel(scene, "cpu"), scene_patches(scene, 0.05, None), rays=rays, seed=1)
    exact = 1 - analytic.parallel_rectangles(1, 1, 1)
    row("escape_fraction", f"facing unit squares 1 apart, {rays} rays (cosine: 1 − F = {exact:.3f})", "0.891",
        f"{esc:.4f} (σ {math.sqrt(exact * (1 - exact) / rays):.4f})")


def thin_gap_leak():
    sol = radiosity.solve(gap_room(), solver="gauss-seidel", tol=1e-8)
    s, live = sol.stats, sol.openness > 0
    wide = radiosity.solve(gap_room(5e-3), solver="gauss-seidel", tol=1e-8).stats
    r = sol.row_sums[live]
    row("thin gap leak", "0.1 mm gap room (default settings): max row, energy_relative_error, closed",
        "1.238, 0.095, False", f"{r.max():.5f}, {s['energy_relative_error']:.1e}, {s['closed']}")
    mb, mw = s["objects"]["room"]["mean_B"][0], wide["objects"]["room"]["mean_B"][0]
    row("thin gap leak", "room mean B, 0.1 mm gap / 5 mm gap − 1", "+1.4 … +2.8 %", f"{100 * (mb / mw - 1):+.2f} %")
    for gap, st in (("0.1 mm", s), ("5 mm", wide)):
        row("thin gap leak", f"warnings of the {gap} bake", "none (exit 0 in silence)" if gap == "0.1 mm" else "—",
            "; ".join(st["warnings"]) or "none (balance within tolerance)")


def progressive(rhos=(0.9, 0.99, 0.999)):
    """Inward unit box, uniform ρ: progressive refinement to tol 1e-4 (shots, true residual)."""
    pt, F, _ = radiosity.form_factors(inward_box(kd=0.5, emission=1.0), max_patch_area=0.02)
    P = pt.count
    before = {0.9: "10000 shots: unconverged (4.8e-4)", 0.99: "—", 0.999: "1e6 shots: unconverged"}
    uniform = np.full((P, 3), 0.3 * np.pi)
    four = np.zeros((P, 3))
    four[:4] = 0.3 * np.pi
    for E, what in ((uniform, "every patch emits"), (four, "4 patches emit")):
        for rho in rhos:
            R = np.full((P, 3), rho)
            sol = solve_matrix(F, R, E, method="progressive", tol=1e-4, max_iters=20 * P, areas=pt.area)
            true = float(np.abs(E + R * (F @ sol.B) - sol.B).max() / E.max())
            row("progressive refinement", f"{P}-patch box, {what}, ρ = {rho}, tol 1e-4, ≤ 20·P shots",
                before[rho], f"converged={sol.converged} in {sol.iterations} shots ({sol.iterations / P:.2f}·P), "
                f"residual {sol.residual:.1e} (true {true:.1e})")


CHECKS = [  # (function, slow)
    (radiosity_on_darker, True), (bake_preview_exposure, True), (punctual_lights_default_scene, True),
    (spheres_no_emitter, True), (montecarlo_near_field, False), (cube_rows, False), (buried_contact_faces, False),
    (escape_fraction_cosine, False), (thin_gap_leak, False), (progressive, False),
]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="skip the renders and the bakes of shipped scenes")
    ap.add_argument("--json", metavar="OUT", help="also write the rows as JSON")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    print("| bullet | measure | before (issue) | now |")
    print("| --- | --- | --- | --- |")
    for fn, slow in CHECKS:
        if a.quick and slow:
            continue
        fn()
    print(f"\n{time.perf_counter() - t0:.0f} s", flush=True)
    if a.json:
        pathlib.Path(a.json).write_text(json.dumps(ROWS, indent=1))


if __name__ == "__main__":
    main()
