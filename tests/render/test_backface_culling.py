"""Back-face culling per object (``cull_backfaces``): camera and secondary rays pass through the
object's back faces, its front faces stay, and it still casts shadows."""
import numpy as np

import raytrace
from conftest import pixel_camera


def scene(cull, flip=False, **extra):
    """A glowing quad in front of a dim wall, seen head-on; ``flip`` turns the quad's front away."""
    quad = {"name": "quad", "type": "quad", "material": "glow", "size": [2, 2], "cull_backfaces": cull,
            "transforms": [{"rotate": [0, 1, 0], "degrees": 180}] if flip else []}
    quad["transforms"].append({"translate": [0, 0, 1]})
    d = {"camera": pixel_camera(), "materials": {"glow": {"emission": 1.0}, "dim": {"emission": 0.25}},
         "objects": [quad, {"name": "wall", "type": "quad", "material": "dim", "size": [4, 4]}]}
    d.update(extra)
    return d


def pixel(d, **kw):
    return raytrace.render(d, width=1, height=1, spp=1, **kw).image[0, 0, 0]


def test_culled_back_face_is_invisible():
    assert pixel(scene(False, flip=True)) == 1.0     # two-sided by default
    assert pixel(scene(True, flip=True)) == 0.25     # its back faces the camera: the wall shows through
    assert pixel(scene(True, flip=False)) == 1.0     # its front face stays


def test_plan_reports_culling():
    sc = raytrace.load_scene(scene(True, flip=True))
    from raytrace.render.effects import plan
    assert plan(sc, 1, 2).decisions["backface_culling"].on
    assert not plan(raytrace.load_scene(scene(False)), 1, 2).decisions["backface_culling"].on


def test_mirror_rays_pass_culled_back_faces():
    # a 45° mirror turns the camera ray up (+y) onto the quad's back (culled): the reflection
    # shows the background; unculled, the quad
    d = scene(True, flip=True, background=0.5)
    d["camera"] = {"type": "orthographic", "position": [0, -3, 5], "look_at": [0, -3, 0], "view_height": 1e-3}
    d["materials"]["mirror"] = {"kr": 1.0}
    # the mirror at y = -3 faces (0, 1, 1)/√2; the quad at y = 0 faces +y, away from the reflected ray
    d["objects"] = [d["objects"][0], {"name": "mirror", "type": "quad", "material": "mirror", "size": [2, 2],
                    "transforms": [{"rotate": [1, 0, 0], "degrees": -45}, {"translate": [0, -3, 0]}]}]
    d["objects"][0]["transforms"] = [{"rotate": [1, 0, 0], "degrees": -90}]
    seen = pixel(d, max_depth=1)
    d["objects"][0]["cull_backfaces"] = False
    assert seen == 0.5 and pixel(d, max_depth=1) == 1.0


def test_culled_object_still_casts_shadows():
    # a culled quad between a directional light and a lit floor shadows it from either side
    d = {"camera": pixel_camera(), "materials": {"glow": {"emission": 0.0, "kd": 0.5}, "floor": {"kd": 1.0}},
         "lights": [{"type": "directional", "direction": [0, 0, -1], "intensity": np.pi}],
         "objects": [{"name": "blocker", "type": "quad", "material": "glow", "size": [4, 4], "cull_backfaces": True,
                      "transforms": [{"rotate": [0, 1, 0], "degrees": 180}, {"translate": [0, 0, 8]}]},
                     {"name": "floor", "type": "quad", "material": "floor", "size": [4, 4]}]}
    assert pixel(d) == 0.0
