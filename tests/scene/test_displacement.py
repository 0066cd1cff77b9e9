"""Displacement mapping: the tessellated surface moved along its normals before the BVH is built."""
import numpy as np
import pytest
from PIL import Image

import raytrace
from raytrace import SceneError
from raytrace.scene import displacement, primitives

SCALE = 0.5


def ramp_scene(tmp_path, **material):
    """A 2 × 2 quad facing +z displaced by a height ramp h = u (a 256-texel grey gradient)."""
    px = np.repeat(np.arange(256, dtype=np.uint8)[None, :, None], 4, 0).repeat(3, 2)
    Image.fromarray(px).save(tmp_path / "ramp.png")
    mat = {"kd": 0.5, "displacement_texture": "ramp.png", "displacement_scale": SCALE, "texture_wrap": "clamp",
           "displacement_resolution": 32, **material}
    return {"camera": {"position": [0, -6, 1], "look_at": [0, 0, 0]}, "materials": {"m": mat},
            "objects": [{"type": "quad", "size": [2, 2], "material": "m"}]}


def height(x):
    """The ramp's height over x: h(u) = (256·u − ½)/255 bilinearly (clamped at the ends), u = (x + 1)/2."""
    return SCALE * np.clip((256 * (x + 1) / 2 - 0.5) / 255, 0, 1)


def test_displaced_plane_silhouette_matches_texture_times_scale(tmp_path):
    sc = raytrace.load_scene(ramp_scene(tmp_path), base_dir=str(tmp_path))
    o = sc.objects[0]
    assert len(o.faces) == 2 * 32 * 32
    np.testing.assert_allclose([o.vertices[:, 2].min(), o.vertices[:, 2].max()], [0.0, SCALE], atol=1e-12)
    np.testing.assert_allclose(o.vertices[:, 2], height(o.vertices[:, 0]), atol=1e-12)
    # through the BVH: rays down from above meet the surface at the ramp's height ...
    xs = np.linspace(-0.9, 0.9, 19)
    hits = raytrace.trace(sc, np.stack([xs, np.full_like(xs, 0.3), np.full_like(xs, 3.0)], 1), np.array([0.0, 0, -1]))
    np.testing.assert_allclose(3.0 - hits["t"], height(xs), atol=1e-5)
    # ... and the silhouette seen along +x rises to the texture's peak × scale, no higher
    zs = np.array([0.1, 0.3, SCALE - 0.01, SCALE + 0.01, 0.7])
    hits = raytrace.trace(sc, np.stack([np.full_like(zs, -5), np.zeros_like(zs), zs], 1), np.array([1.0, 0, 0]))
    assert ((hits["triangle"] >= 0) == (zs < SCALE)).all(), hits["triangle"]
    # recomputed normals: the ramp's slope dz/dx = ½·256/255·½
    inner = np.abs(o.vertices[:, 0]) < 0.9
    slope = SCALE * 256 / 255 / 2
    np.testing.assert_allclose(o.normals[inner], np.tile([-slope, 0, 1] / np.hypot(slope, 1), (inner.sum(), 1)),
                               atol=1e-9)


def test_subdivision_keeps_a_closed_mesh_closed():
    import trimesh
    v, f, n, uv = primitives.icosphere(1.0, 1)
    v2, f2, n2, uv2, _ = displacement.subdivide(v, f, n, uv, 3)
    assert len(f2) == 9 * len(f)
    m = trimesh.Trimesh(v2, f2, process=False)
    m.merge_vertices(merge_tex=True, merge_norm=True)
    assert m.is_watertight
    # a vertex on a shared edge is one vertex (the seam's and poles' UV copies aside)
    assert len(v2) <= len(np.unique(v2, axis=0)) + len(v) * 3


@pytest.mark.parametrize("kind", ["uv_sphere", "icosphere"])
def test_displaced_sphere_stays_closed_at_its_poles_and_seam(tmp_path, kind):
    # h = u (clamped): the copies of a pole (one per face, each with its own u) and the seam's two
    # copies (u = 0 and u = 1) read different heights; they move by their mean, so no crack opens
    import trimesh
    d = ramp_scene(tmp_path, displacement_scale=0.2, displacement_resolution=2)
    d["objects"] = [{"type": kind, "material": "m"}]
    o = raytrace.load_scene(d, base_dir=str(tmp_path)).objects[0]
    m = trimesh.Trimesh(o.vertices, o.faces, process=False)
    m.merge_vertices(digits_vertex=9)
    assert m.is_watertight
    r = np.linalg.norm(o.vertices, axis=1)
    top = np.abs(o.vertices[:, 2] - r) < 1e-12          # the north pole's copies
    assert top.sum() > 1 and np.ptp(r[top]) < 1e-12


@pytest.mark.parametrize("material, obj, message", [
    ({"displacement_scale": 2.0}, {}, r"materials\.m\.displacement_scale: only meaningful with displacement_texture"),
    ({"displacement_texture": "checker", "displacement_resolution": 0}, {},
     r"materials\.m\.displacement_resolution: 0 is outside"),
    ({"displacement_texture": "checker"},
     {"type": "mesh", "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]], "faces": [[0, 1, 2]]},
     r"objects\[0\]\.material: material 'm' has a displacement_texture but this mesh has no texture coordinates"),
])
def test_displacement_errors(material, obj, message):
    sc = {"camera": {"position": [0, 0, 5], "look_at": [0, 0, 0]}, "materials": {"m": material},
          "objects": [dict({"type": "quad", "material": "m"}, **obj)]}
    with pytest.raises(SceneError, match=message):
        raytrace.load_scene(sc)


def test_displacement_budget_is_checked_before_the_cut(monkeypatch):
    monkeypatch.setenv("WARPLIGHT_MEMORY_GIB", "4")
    sc = {"camera": {"position": [0, 0, 5], "look_at": [0, 0, 0]},
          "materials": {"m": {"displacement_texture": "checker", "displacement_resolution": 4096}},
          "objects": [{"type": "uv_sphere", "material": "m"}]}
    with pytest.raises(SceneError, match=r"objects\[0\]\.material: material 'm': displacement_resolution 4096: "
                                         r"7680 triangles × 4096² = 129 G triangles"):
        raytrace.load_scene(sc)


def test_displacement_interpolates_vertex_colours(tmp_path):
    """Per-vertex colours go through the subdivision as the UVs do: a colour linear in (x, y) on
    the quad's corners is that linear function at every new vertex (the ramp moves only z)."""
    sc = raytrace.load_scene(ramp_scene(tmp_path), base_dir=str(tmp_path))
    v = np.array([[-1.0, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]])
    f = np.array([[0, 1, 2], [0, 2, 3]])
    n = np.tile([0.0, 0, 1], (4, 1))
    uv = (v[:, :2] + 1) / 2
    colour = lambda p: np.stack([(p[:, 0] + 1) / 2, (p[:, 1] + 1) / 4, np.full(len(p), 0.5)], 1)  # noqa: E731
    m = sc.materials[0]
    moved, f2, _, uv2, c2 = displacement.displace(v, f, n, uv, m.displacement, SCALE, 8, colour(v))
    assert len(f2) == 2 * 64 and len(c2) == len(moved)
    np.testing.assert_allclose(c2, colour(moved), atol=1e-12)
    np.testing.assert_allclose(moved[:, 2], height(moved[:, 0]), atol=1e-12)
