"""Fuzzing the scene loader: malformed scenes made by mutating the shipped ones.

The clean-rejection rule (docs/robustness.md): :func:`raytrace.load_scene` either returns a scene
whose arrays are all finite in float32, or raises :class:`SceneError` (one line, naming the key)
- never another exception, never a hang or a huge allocation.

Each case takes a shipped scene (``scenes/*.toml``, as a dict) and applies one or two mutations:
a key deleted, its value retyped (string, bool, list, table, None), set to NaN, ±inf, a huge
finite float, a 401-digit integer, a negative number, zero, a deeply nested array or table, a
2-million-character key; or a mesh object pointing at a hostile file (garbage OBJ/STL/PLY, a PLY
with an index out of range, an empty or broken baked ``.npz``); or (one case in five) the scene's
TOML text edited byte-wise (spans deleted, tokens such as ``nan``, a 401-digit number, 3,000 ``[``
or a NUL inserted, lines repeated) and loaded as a file. Fixed seed; ``--fuzz-cases N``
runs more (``pytest tests/scene/test_fuzz.py --fuzz-cases 5000``). The command line's values,
paths and interrupts are fuzzed in ``tests/tools/test_fuzz_cli.py``.
"""
from __future__ import annotations

import copy
import os
import pathlib
import random
import tomllib

import numpy as np
import pytest

import raytrace
from raytrace.scene.schema import SceneError

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCENES = sorted((ROOT / "scenes").glob("*.toml"))
SEED = 20261216


def _deep_list(n=5000):
    v = 0
    for _ in range(n):
        v = [v]
    return v


def _deep_table(n=5000):
    v = {}
    for _ in range(n):
        v = {"a": v}
    return v


VALUES = [
    lambda: "text", lambda: True, lambda: False, lambda: [], lambda: {}, lambda: None, lambda: [1, 2],
    lambda: [[0, 1, 2.7]], lambda: [[True, False, True]], lambda: [[0, 0], [1, 0]],
    lambda: float("nan"), lambda: float("inf"), lambda: -float("inf"), lambda: 1e308, lambda: -1e308,
    lambda: 1e39, lambda: 10 ** 401, lambda: -(10 ** 401), lambda: 2 ** 62, lambda: 4611686018427387904,
    lambda: -1, lambda: 0, lambda: 0.0, lambda: -0.5, lambda: 1e-300, lambda: [1e308, 1e308, 1e308],
    lambda: [float("nan")] * 3, lambda: [0, 0, 0], lambda: _deep_list(), lambda: _deep_table(),
    lambda: "x" * 2_000_000,
]


def hostile_files(d: pathlib.Path) -> dict[str, dict]:
    """name → an object table (its material filled in later) over a hostile mesh file in ``d``."""
    (d / "garbage.obj").write_bytes(bytes(range(256)) * 8)
    (d / "garbage.stl").write_bytes(b"solid x\n facet normal nan nan\n" + bytes(range(256)) * 4)
    (d / "binary.stl").write_bytes(b"\0" * 80 + (10 ** 6).to_bytes(4, "little") + b"\0" * 50)
    (d / "bad_index.ply").write_text("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                     "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                                     "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n")
    (d / "huge.obj").write_text("v 1e308 0 0\nv 0 1e308 0\nv 0 0 1e308\nf 1 2 3\n")
    (d / "nan.obj").write_text("v nan 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\n")
    (d / "empty.obj").write_text("")
    tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"
    for name in ("baked_empty", "baked_nokey", "baked_nan", "baked_garbage"):
        (d / f"{name}.obj").write_text(tri)
    (d / "baked_empty.npz").write_bytes(b"")
    np.savez(d / "baked_nokey.npz", other=np.zeros((3, 3)))
    np.savez(d / "baked_nan.npz", vertex_values=np.full((3, 3), np.nan))
    (d / "baked_garbage.npz").write_bytes(b"PK\x03\x04" + bytes(range(256)))
    files = {n: {"type": "mesh", "file": str(d / n)} for n in
             ("garbage.obj", "garbage.stl", "binary.stl", "bad_index.ply", "huge.obj", "nan.obj", "empty.obj")}
    files.update({n: {"type": "mesh", "file": str(d / f"{n}.obj"), "baked": True} for n in
                  ("baked_empty", "baked_nokey", "baked_nan", "baked_garbage")})
    files["singular"] = {"type": "box", "transforms": [{"scale": [1, 1, 1e-320]}]}
    files["tiny_scale"] = {"type": "box", "transforms": [{"scale": 1e-200}, {"scale": 1e-200}]}
    files["huge_translate"] = {"type": "box", "transforms": [{"translate": [1e300, 0, 0]}]}
    files["flat_mesh"] = {"type": "mesh", "vertices": [[0, 0], [1, 0], [0, 1]], "faces": [[0, 1, 2]]}
    files["no_faces"] = {"type": "mesh", "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]], "faces": []}
    files["float_faces"] = {"type": "mesh", "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]], "faces": [[0, 1, 2.7]]}
    files["bool_faces"] = {"type": "mesh", "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]],
                           "faces": [[True, False, True]]}
    files["many_rings"] = {"type": "uv_sphere", "rings": 4611686018427387904}
    files["many_sections"] = {"type": "torus", "minor_sections": 100000, "major_sections": 100000}
    return files


def key_paths(node, path=()):
    """Every (path, container) below ``node``: dict keys and list indices."""
    out = []
    if len(path) > 8:
        return out
    if isinstance(node, dict):
        for k, v in node.items():
            out.append(path + (k,))
            out += key_paths(v, path + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out.append(path + (i,))
            out += key_paths(v, path + (i,))
    return out


def _get(d, path):
    for k in path:
        d = d[k]
    return d


def mutate(rng: random.Random, data: dict, hostile: dict) -> tuple[dict, str]:
    d = copy.deepcopy(data)
    descr = []
    for _ in range(rng.choice((1, 1, 1, 2))):
        what = rng.random()
        if what < 0.12 and hostile:
            name = rng.choice(sorted(hostile))
            mats = d.get("materials")
            obj = dict(hostile[name], name=f"hostile_{name}",
                       material=next(iter(mats)) if isinstance(mats, dict) and mats else "m")
            if not isinstance(d.get("objects"), list):
                d["objects"] = []
            d["objects"].append(obj)
            descr.append(f"add {name}")
            continue
        paths = key_paths(d)
        if not paths:
            break
        path = rng.choice(paths)
        parent = _get(d, path[:-1])
        if what < 0.3:
            del parent[path[-1]]
            descr.append(f"del {path}")
        elif what < 0.35:
            if isinstance(parent, dict):
                parent["k" * 2_000_000 if rng.random() < 0.5 else "unknown_key"] = 1
                descr.append(f"unknown key in {path[:-1]}")
        else:
            i = rng.randrange(len(VALUES))
            parent[path[-1]] = VALUES[i]()
            descr.append(f"{path} = VALUES[{i}]")
    return d, "; ".join(descr)


def finite32(scene) -> list[str]:
    """The arrays of a loaded scene that are not finite in float32 (what the kernels see)."""
    bad = []

    def check(name, a):
        a = np.asarray(a, np.float64)
        with np.errstate(over="ignore", invalid="ignore"):
            if a.size and not np.all(np.isfinite(a.astype(np.float32))):
                bad.append(name)

    check("ambient", scene.ambient)
    check("background", scene.background)
    for k in ("position", "look_at", "up"):
        check(f"camera.{k}", getattr(scene.camera, k))
    for m in scene.materials:
        for k in ("ka", "kd", "ks", "kr", "kt", "emission", "shininess", "ior", "bump_scale"):
            check(f"materials.{m.name}.{k}", getattr(m, k))
    for i, x in enumerate(scene.lights):
        for k in ("intensity", "position", "direction"):
            check(f"lights[{i}].{k}", getattr(x, k))
    for o in scene.objects:
        for k in ("vertices", "normals", "vertex_emission", "uvs"):
            if getattr(o, k) is not None:
                check(f"{o.name}.{k}", getattr(o, k))
        if len(o.faces) == 0 or o.faces.min() < 0 or o.faces.max() >= len(o.vertices):
            bad.append(f"{o.name}.faces")
    for t in scene.textures:
        check(f"texture {t.name}", t.texels)
    if scene.environment is not None:
        check("environment", scene.environment)
    return bad


TOKENS = ["nan", "inf", "-inf", "1e308", "1" * 401, "[", "]", "{", "}", "=", '"', "'", ",", "\n[[objects]]\n",
          "\n[materials.x]\n", "-", "0", "true", "\\u0000", "\x00", "\xff", "#", "[" * 3000]


def mutate_text(rng: random.Random, text: str) -> tuple[str, str]:
    """The TOML text with one to three byte-level edits: a span deleted, a token inserted, a line
    repeated."""
    descr = []
    for _ in range(rng.randint(1, 3)):
        i = rng.randrange(len(text))
        what = rng.random()
        if what < 0.3:
            j = min(len(text), i + rng.randint(1, 40))
            descr.append(f"del {text[i:j]!r}"[:60])
            text = text[:i] + text[j:]
        elif what < 0.8:
            tok = rng.choice(TOKENS)
            descr.append(f"insert {tok!r}"[:60])
            text = text[:i] + tok + text[i:]
        else:
            lines = text.splitlines(keepends=True)
            k = rng.randrange(len(lines))
            descr.append(f"repeat {lines[k]!r}"[:60])
            lines.insert(k, lines[k])
            text = "".join(lines)
    return text, "text: " + "; ".join(descr)


def run_cases(n: int, tmp: pathlib.Path, seed: int = SEED):
    """(counts by outcome, examples of each failure kind)."""
    rng = random.Random(seed)
    hostile = hostile_files(tmp)
    bases = [(p, tomllib.loads(p.read_text())) for p in SCENES]
    for p in (ROOT / "scenes").iterdir():
        if p.suffix not in (".toml", ".py"):
            (tmp / p.name).write_bytes(p.read_bytes())   # what the scenes refer to (teapot.bpt)
    counts, examples = {}, {}
    for _ in range(n):
        path, data = rng.choice(bases)
        if rng.random() < 0.2:   # a hostile scene file: the shipped text, edited byte-wise
            text, descr = mutate_text(rng, path.read_text())
            case = tmp / "case.toml"
            case.write_text(text, encoding="utf-8", errors="surrogateescape")
            case = str(case)
        else:
            case, descr = mutate(rng, data, hostile)
        try:
            sc = raytrace.load_scene(case, base_dir=str(path.parent)) if not isinstance(case, str) \
                else raytrace.load_scene(case)
        except SceneError as e:
            kind = "SceneError" if "\n" not in str(e) and len(str(e)) < 1000 else "SceneError (not one short line)"
        except Exception as e:  # noqa: BLE001 - the rule under test
            kind = type(e).__name__
        else:
            kind = "accepted" if not finite32(sc) else "accepted with non-finite arrays"
            if kind != "accepted":
                descr += f" → {finite32(sc)[:3]}"
        counts[kind] = counts.get(kind, 0) + 1
        examples.setdefault(kind, []).append(f"{path.name}: {descr}"[:300])
    return counts, examples


def test_fuzzed_scenes_are_loaded_or_cleanly_rejected(tmp_path, request, report, capsys):
    n = request.config.getoption("--fuzz-cases")
    counts, examples = run_cases(n, tmp_path)
    capsys.readouterr()   # the loader's notes on stderr
    report(f"scene fuzz: {n} cases: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    bad = {k: v[:5] for k, v in examples.items() if k not in ("SceneError", "accepted")}
    assert not bad, bad
    assert counts.get("SceneError", 0) > n // 4 and counts.get("accepted", 0) > 0


if __name__ == "__main__":   # python tests/scene/test_fuzz.py [N]: the counts, with examples
    import sys
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        counts, examples = run_cases(int(sys.argv[1]) if len(sys.argv) > 1 else 300, pathlib.Path(tmp))
    for k, v in sorted(counts.items()):
        print(f"{k}: {v}")
        if k not in ("SceneError", "accepted"):
            for e in examples[k][:4]:
                print("    ", e)
