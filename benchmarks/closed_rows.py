"""Form-factor row sums of the closed test scenes and the classic Cornell box (docs/accuracy.md,
"Rows in closed scenes").

    python benchmarks/closed_rows.py [--samples 4 16] [--seeds 1]

For each scene and sample count: the range of the row sums Σ_j F_ij over the patches not buried
(every one should be 1 in a closed scene; the classic box is open at its front, so only its
largest row means something), the worst |row − 1| over the seeds, whether the bake calls the
scene closed, the escaped share of the emitted power and the form-factor seconds (seed 0).
"""
import argparse
import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "tests"))

import radiosity  # noqa: E402
import raytrace  # noqa: E402
from radiosity_scenes import gap_room, room_with_cube  # noqa: E402

SCENES = {
    "cube floating": lambda: (room_with_cube(0.7), {"max_patch_area": 0.1}),
    "cube standing": lambda: (room_with_cube(0.0), {"max_patch_area": 0.1}),
    "0.1 mm gap": lambda: (gap_room(), {}),
    "classic box": lambda: (raytrace.scenes.path("cornell_box_classic"), {}),
}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, nargs="+", default=[4, 16])
    ap.add_argument("--seeds", type=int, default=1)
    a = ap.parse_args(argv)
    print("| scene | samples | rows (seed 0) | worst \\|row − 1\\| | closed | escaped / emitted | form factors (s) |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for name, make in SCENES.items():
        for s in a.samples:
            worst, first = [], None
            for seed in range(a.seeds):
                scene, kw = make()
                sol = radiosity.solve(scene, samples=s, seed=seed, solver="gauss-seidel", tol=1e-8, **kw)
                r = sol.row_sums[sol.openness > 0]
                worst.append(np.abs(r - 1).max() if name != "classic box" else r.max() - 1)
                first = first or (r, sol.stats)
            r, st = first
            esc = np.max(st["power_escaped"]) / np.max(st["power_emitted"])
            print(f"| {name} | {s} | {r.min():.5f} … {r.max():.5f} | {max(worst):.2e} | {st['closed']} | {esc:.1e} "
                  f"| {st['form_factor_s']:.2f} |", flush=True)


if __name__ == "__main__":
    main()
