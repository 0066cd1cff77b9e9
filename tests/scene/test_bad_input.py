"""Bad scene input is a one-line SceneError naming the key (docs/robustness.md, "Limits"): values
checked by type and range, float32 overflow, huge integers and nesting, hostile mesh and bake
files, and the budgets of raytrace.limits."""
import math

import numpy as np
import pytest

import raytrace
from raytrace import limits
from raytrace.scene.schema import SceneError

CAM = {"position": [0, 0, 5], "look_at": [0, 0, 0]}


def scene(obj=None, **top):
    d = {"camera": dict(CAM), "materials": {"m": {"kd": 0.5}, "lamp": {"emission": 1.0}},
         "objects": [obj or {"name": "box", "type": "box", "material": "m"}]}
    d.update(top)
    return d


def tri_mesh(**kw):
    return dict({"name": "tri", "type": "mesh", "material": "m", "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]],
                 "faces": [[0, 1, 2]]}, **kw)


def deep(n, table=False):
    v = {} if table else 0
    for _ in range(n):
        v = {"a": v} if table else [v]
    return v


CASES = [  # (scene dict, what the message must say)
    (scene(tri_mesh(faces=[[0, 1, 2.7]])), "objects[0].faces: expected a list of [i, j, k] integers, got 2.7"),
    (scene(tri_mesh(faces=[[True, False, True]])), "objects[0].faces: expected a list of [i, j, k] integers"),
    (scene(tri_mesh(faces=[])), "objects[0].faces: expected a list of [i, j, k] integers, got no rows"),
    (scene(tri_mesh(vertices=[[0, 0], [1, 0], [0, 1]])), "objects[0].vertices: expected a list of [x, y, z]"),
    (scene(tri_mesh(vertices=[[0, 0, 0], [1e308, 0, 0], [0, 1, 0]])), "objects[0].vertices: vertex 1 is not finite"),
    (scene(tri_mesh(faces=[[0, 1, 7]])), "objects[0].faces: face index out of range 0..2"),
    (scene(ambient=[1e308, 0, 0]), "ambient: [1e+308, 0, 0] is not finite in float32"),
    (scene(ambient=1e39), "ambient: 1e+39 is not finite in float32"),
    (scene({"type": "uv_sphere", "material": "m", "radius": 1e308}), "objects[0].radius: 1e+308 is not finite in float32"),
    (scene({"type": "uv_sphere", "material": "m", "radius": 1e30}), "objects[0].vertices: vertex 0 is not finite or beyond"),
    (scene({"type": "box", "material": "m", "transforms": [{"translate": [1e308, 0, 0]}]}),
     "objects[0].transforms[0].translate: [1e+308, 0, 0] is not finite in float32"),
    (scene({"type": "box", "material": "m", "transforms": [{"translate": [3e38, 0, 0]}, {"translate": [3e38, 0, 0]}]}),
     "objects[0].transforms: the transforms give vertices that are not finite or beyond"),
    (scene(lights=[{"type": "point", "position": [0, 1, 0], "intensity": [1e308, 1, 1]}]),
     "lights[0].intensity: [1e+308, 1, 1] is not finite in float32"),
    (scene({"type": "uv_sphere", "material": "m", "rings": 10 ** 401}), "objects[0].rings: 100000000000"),
    (scene(ambient=10 ** 401), "ambient: 1000000000"),
    (scene(ambient=deep(5000)), "ambient: expected 3 numbers, got [[[[...]]]]"),
    (scene(render=deep(5000, table=True)), "render.a: unknown key 'a'"),
    (dict(scene(), **{"k" * 2_000_000: 1}), "unknown key 'kkkkkkkk"),
    (scene({"type": "box", "material": "m", "transforms": [{"scale": [1, 1, 1e-320]}]}), "objects[0].transforms"),
    (scene({"type": "box", "material": "m", "transforms": [{"scale": 1e-200}, {"scale": 1e-200}]}),
     "objects[0].transforms: the transforms are singular"),
    (dict(scene(), materials={"m": None}), "materials.m: expected a table, got NoneType"),
    (dict(scene(), camera=None), "camera: expected a table, got NoneType"),
    (scene({"name": "lamp", "type": "mesh", "material": "lamp", "vertices": [[0, 0, 0], [1, 0, 0], [2, 0, 0]],
            "faces": [[0, 1, 2]]}, lights=[{"type": "area", "object": "lamp"}]),
     "lights[0].object: object 'lamp' has zero area"),
    (scene({"type": "uv_sphere", "material": "m", "rings": 4611686018427387904}),
     "objects[0].rings: 4611686018427387904 is too large"),
]


@pytest.mark.parametrize("data, message", CASES, ids=[m[:40] for _, m in CASES])
def test_bad_dicts_are_one_line_scene_errors(data, message):
    with pytest.raises(SceneError) as e:
        raytrace.load_scene(data)
    text = str(e.value)
    assert message in text and "\n" not in text and len(text) < 700, text


@pytest.mark.parametrize("key, value, detail", [
    ("uv_sphere", {"rings": 100000}, "objects[0].rings: 100000 rings × 64 segments = 25.6 M triangles, about 24.4 GiB"),
    ("torus", {"minor_sections": 100000}, "objects[0].minor_sections: 48 major × 100000 minor sections = 9.6 M"),
    ("cylinder", {"sections": 10 ** 7}, "objects[0].sections: 10000000 sections × 4 = 40 M triangles"),
])
def test_tessellation_beyond_the_budget_is_refused_before_it_is_made(monkeypatch, key, value, detail):
    import trimesh
    assert len(trimesh.creation.uv_sphere(count=[100, 64]).faces) == 4 * 64 * (100 - 2)   # the estimate
    monkeypatch.setenv("WARPLIGHT_MEMORY_GIB", "4")
    with pytest.raises(SceneError) as e:
        raytrace.load_scene(scene(dict({"type": key, "material": "m"}, **value)))
    assert detail in str(e.value) and "the limit on this machine is 2.0 GiB (1/2 of its 4.0 GiB)" in str(e.value)


def test_texture_beyond_pillows_bomb_guard_is_refused_unread(tmp_path):
    import struct
    import zlib
    # a PNG header claiming 13,000 × 13,000 pixels (Image.open reads only the header)
    ihdr = struct.pack(">IIBBBBB", 13000, 13000, 8, 2, 0, 0, 0)
    chunk = lambda typ, data: (struct.pack(">I", len(data)) + typ + data
                               + struct.pack(">I", zlib.crc32(typ + data) & 0xFFFFFFFF))
    (tmp_path / "big.png").write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IEND", b""))
    d = scene({"type": "quad", "material": "m"})
    d["materials"]["m"]["kd_texture"] = "big.png"
    with pytest.raises(SceneError, match=r"materials.m.kd_texture: 13000 × 13000 = 169 M pixels, about .* GiB "
                                         r"decoded; the limit is 89.5 M pixels \(Pillow's decompression-bomb guard\)"):
        raytrace.load_scene(d, base_dir=str(tmp_path))
    d = scene()
    d["environment"] = "big.png"
    with pytest.raises(SceneError, match="environment: 13000 × 13000 = 169 M pixels"):
        raytrace.load_scene(d, base_dir=str(tmp_path))


def hostile(tmp_path, name, content):
    p = tmp_path / name
    p.write_bytes(content) if isinstance(content, bytes) else p.write_text(content)
    return {"type": "mesh", "material": "m", "file": str(p)}


def test_hostile_mesh_files_name_the_file(tmp_path):
    for name in ("garbage.obj", "garbage.stl"):
        with pytest.raises(SceneError) as e:
            raytrace.load_scene(scene(hostile(tmp_path, name, bytes(range(256)) * 8)))
        assert f"objects[0].file: cannot read '{tmp_path / name}'" in str(e.value)
    ply = ("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
           "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n")
    with pytest.raises(SceneError, match=r"objects\[0\].file: face index 7 is out of range 0..2"):
        raytrace.load_scene(scene(hostile(tmp_path, "bad.ply", ply)))
    with pytest.raises(SceneError, match=r"objects\[0\].file: vertex 0 is not finite"):
        raytrace.load_scene(scene(hostile(tmp_path, "huge.obj", "v 1e308 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\n")))


@pytest.mark.parametrize("npz, message", [
    (b"", "cannot read"),
    ("nokey", "has no 'vertex_values' array"),
    ("nan", "does not match the mesh's 3 vertices"),
    (b"PK\x03\x04" + bytes(range(64)), "cannot read"),
])
def test_broken_bakes_are_scene_errors(tmp_path, npz, message):
    obj = hostile(tmp_path, "b.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    if npz == "nokey":
        np.savez(tmp_path / "b.npz", other=np.zeros((3, 3)))
    elif npz == "nan":
        np.savez(tmp_path / "b.npz", vertex_values=np.full((3, 3), np.nan))
    else:
        (tmp_path / "b.npz").write_bytes(npz)
    with pytest.raises(SceneError, match=rf"objects\[0\].baked: .*{message}"):
        raytrace.load_scene(scene(dict(obj, baked=True)))


def test_deeply_nested_toml_file(tmp_path):
    p = tmp_path / "deep.toml"
    p.write_text("x = " + "[" * 100000 + "]" * 100000 + "\n")
    with pytest.raises(SceneError, match="deep.toml: "):
        raytrace.load_scene(str(p))


def test_render_and_radiosity_budgets(monkeypatch):
    monkeypatch.setenv("WARPLIGHT_MEMORY_GIB", "16")
    with pytest.raises(limits.LimitError, match=r"width × height: 32768 × 32768 = 1.07 G pixels, about 64.0 GiB"):
        limits.check_render(32768, 32768, 5, 1024)
    with pytest.raises(limits.LimitError, match=r"max_depth: 1000000 is above the limit of 32768 bounces"):
        limits.check_render(64, 64, 1_000_000, 4096)
    with pytest.raises(limits.LimitError, match=r"max_depth: 30000 \+ 2 ray-stack slots × 65.5 k pixels"):
        limits.check_render(256, 256, 30000, 256 * 256)
    limits.check_render(512, 512, 6, 512 * 512)
    with pytest.raises(limits.LimitError, match=r"samples: 1000000000 × 2 k patches"):
        limits.check_radiosity(2000, 1_000_000_000)
    with pytest.raises(limits.LimitError, match=r"max_patch_area: about 10 M patches, about 19.1 GiB"):
        limits.check_radiosity(limits.estimate_patches(1.0, 12, 1e-7), 4)
    with pytest.raises(limits.LimitError, match=r"max_patch_area: a dense form-factor matrix of 1 M² entries"):
        limits.check_radiosity(limits.estimate_patches(1.0, 12, 1e-6), 4, dense=True)
    limits.check_radiosity(limits.estimate_patches(1.0, 12, 1e-3), 4, dense=True)
    assert issubclass(limits.LimitError, ValueError) and not math.isinf(limits.memory_limit())


def test_scene_patch_estimate_matches_the_cut(monkeypatch):
    from radiosity.form_factors import scene_patches
    from raytrace.scene.model import shipped_scene
    sc = raytrace.load_scene(shipped_scene("cornell_box.toml"))
    for area in (None, 2000.0):
        est, real = limits.scene_patch_estimate(sc, area), scene_patches(sc, area).count
        assert 0.5 * real <= est <= 2.5 * real, (area, est, real)
    monkeypatch.setenv("WARPLIGHT_MEMORY_GIB", "16")
    with pytest.raises(limits.LimitError, match="max_patch_area: about"):
        limits.check_radiosity(limits.scene_patch_estimate(sc, 1e-6), 4)


def test_mesh_file_too_large_for_the_machine_is_refused_unread(tmp_path, monkeypatch):
    monkeypatch.setenv("WARPLIGHT_MEMORY_GIB", "0.001")   # 256 KiB: 1,489 triangles
    p = tmp_path / "big.stl"
    p.write_bytes(b"\0" * 80 + (10 ** 4).to_bytes(4, "little") + b"\0" * 50 * 10 ** 4)
    with pytest.raises(SceneError, match=r"objects\[0\].file: '.*big.stl' of 0.5 MiB \(about 32 bytes a triangle\) = 15.6 k triangles"):
        raytrace.load_scene(scene({"type": "mesh", "material": "m", "file": str(p)}))
