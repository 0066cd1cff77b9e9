"""OBJ/MTL import: the MTL mapping row by row, several materials → several objects, and errors."""
import numpy as np
import pytest
from PIL import Image

import raytrace
from raytrace import SceneError

QUADS = """mtllib m.mtl
v -1 -1 0
v 1 -1 0
v 1 1 0
v -1 1 0
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vn 0 0 1
usemtl {a}
f 1/1/1 2/2/1 3/3/1 4/4/1
usemtl {b}
f -4/-4/-1 -2/-2/-1 -1/-1/-1
"""


def load(tmp_path, mtl, a="A", b="B", obj=None):
    (tmp_path / "m.mtl").write_text(mtl)
    (tmp_path / "m.obj").write_text(obj if obj is not None else QUADS.format(a=a, b=b))
    return raytrace.load_scene(tmp_path / "m.obj")


def mat(sc, name):
    return next(m for m in sc.materials if m.name == name)


def test_materials_become_objects_with_uvs_and_normals(tmp_path):
    sc = load(tmp_path, "newmtl A\nKd 0.5 0.25 0.125\nnewmtl B\nKd 1 1 1\n")
    assert [o.name for o in sc.objects] == ["A", "B"]
    assert [len(o.faces) for o in sc.objects] == [2, 1]
    a = sc.objects[0]
    assert a.smooth and np.allclose(a.normals, [0, 0, 1]) and a.uvs is not None
    np.testing.assert_allclose(mat(sc, "A").kd, [0.5, 0.25, 0.125])
    assert sc.unit == ""


def test_phong_keys(tmp_path):
    sc = load(tmp_path, "newmtl A\nKa 0.1 0.1 0.1\nKd 0.5 0.5 0.5\nKs 0.3 0.3 0.3\nNs 50\nKe 2 2 2\nillum 2\n"
                        "newmtl B\nKd 1 1 1\nKs 0.5 0.5 0.5\nillum 1\n")
    a, b = mat(sc, "A"), mat(sc, "B")
    np.testing.assert_allclose([a.ka[0], a.kd[0], a.ks[0], a.shininess], [0.1, 0.5, 0.3, 50])
    np.testing.assert_allclose(a.emission, 2)
    assert [(x.kind, x.object) for x in sc.lights] == [("area", "A")]   # Ke: an area light, no key light
    np.testing.assert_allclose(b.ks, 0)   # illum 1: no highlight


@pytest.mark.parametrize("illum,kr,kt,ior", [(0, 0, 0, 1.5), (3, 0.5, 0, 1.5), (4, 0.5, 1, 1.3), (6, 0.5, 1, 1.3),
                                              (7, 0.5, 1, 1.3)])
def test_illum_models(tmp_path, illum, kr, kt, ior):
    sc = load(tmp_path, f"newmtl A\nKd 0.5 0.5 0.5\nKs 0.5 0.5 0.5\nNi 1.3\nillum {illum}\nnewmtl B\n")
    a = mat(sc, "A")
    np.testing.assert_allclose([a.kr[0], a.kt[0]], [kr, kt])
    if kt:
        assert a.ior == pytest.approx(ior) and a.kd[0] == 0
    if illum == 0:
        np.testing.assert_allclose([a.ka[0], a.ks[0]], 0)


def test_dissolve_is_see_through_without_refraction(tmp_path):
    for stmt in ("d 0.25", "Tr 0.75"):
        a = mat(load(tmp_path, f"newmtl A\nKd 1 1 1\n{stmt}\nillum 2\nnewmtl B\n"), "A")
        np.testing.assert_allclose([a.kt[0], a.kd[0], a.ior], [0.75, 0.25, 1.0])


def test_glass_takes_its_transparency_from_d(tmp_path):
    a = mat(load(tmp_path, "newmtl A\nKd 1 1 1\nd 0.4\nNi 1.5\nillum 4\nnewmtl B\n"), "A")
    np.testing.assert_allclose([a.kt[0], a.kd[0]], [0.6, 0.4])


def test_texture_maps(tmp_path):
    Image.fromarray(np.full((2, 2, 3), 255, np.uint8)).save(tmp_path / "w.png")
    sc = load(tmp_path, "newmtl A\nmap_Kd -s 2 3 1 w.png\nmap_Ks w.png\nmap_bump -bm 0.5 w.png\n"
                        "newmtl B\nnorm w.png\nmap_d w.png\n")
    a, b = mat(sc, "A"), mat(sc, "B")
    assert min(a.kd_tex, a.ks_tex, a.bump_tex, b.normal_tex) >= 0
    np.testing.assert_allclose(sc.textures[a.kd_tex].scale, [2, 3])
    assert a.bump_scale == 0.5
    assert any("map_d" in w for w in sc.warnings)


def test_no_mtl_and_no_usemtl(tmp_path):
    (tmp_path / "p.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    sc = raytrace.load_scene(tmp_path / "p.obj")
    assert len(sc.objects) == 1 and sc.materials[0].name == "default" and sc.lights[0].kind == "point"


@pytest.mark.parametrize("obj,mtl,match", [
    ("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "", r"m.obj: line 5: vertex index 9 out of range for 3 vertices"),
    ("v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", "", r"m.obj: line \(vertices\): vertex 2 is not finite"),
    ("mtllib gone.mtl\nv 0 0 0\n", "", r"m.obj: line 1: no such material library"),
    ("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl A\nf 1 2 3\n", "newmtl A\nKd 2 0 0\n",
     r"m.mtl: line 1: newmtl A: Kd 2 0 0 is outside \[0, 1\]"),
    ("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl A\nf 1 2 3\n", "newmtl A\nmap_Kd gone.png\n",
     r"m.mtl: line 2: newmtl A.kd_texture: no such file"),
    ("v 0 0 0\nv x 0 0\n", "", r"m.obj: line 2: cannot read 'v x 0 0'"),
])
def test_bad_files(tmp_path, obj, mtl, match):
    with pytest.raises(SceneError, match=match) as e:
        load(tmp_path, mtl, obj=obj)
    assert "\n" not in str(e.value)


def test_smoothing_groups_without_normals(tmp_path):
    (tmp_path / "s.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 1\ns 1\nf 1 2 3\nf 2 4 3\n")
    (tmp_path / "f.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\ns off\nf 1 2 3\n")
    assert raytrace.load_scene(tmp_path / "s.obj").objects[0].smooth
    assert not raytrace.load_scene(tmp_path / "f.obj").objects[0].smooth
