"""Small scenes, one per effect rule, used by the effect tests and the effect benchmark."""
from __future__ import annotations

CAMERA = {"position": [0, 2, 6], "look_at": [0, 0.5, 0], "fov": 45}
MATERIALS = {
    "clay": {"kd": [0.7, 0.4, 0.3], "ks": 0.2, "shininess": 30},
    "floor": {"kd": 0.6},
    "mirror": {"kr": 0.8},
    "glass": {"kt": 1.0, "ior": 1.5, "ks": 0.4, "shininess": 200},
}
LIGHT_ABOVE = {"type": "point", "position": [0, 5, 0], "intensity": 40}
FLOOR = {"name": "floor", "type": "quad", "size": [6, 6], "material": "floor",
         "transforms": [{"rotate": [1, 0, 0], "degrees": -90}]}


def _ball(name, material, at, radius=0.7, kind="icosphere"):
    extra = {"subdivisions": 3} if kind == "icosphere" else {}
    return {"name": name, "type": kind, "radius": radius, "material": material, **extra,
            "transforms": [{"translate": at}]}


def _scene(*objects, lights=(LIGHT_ABOVE,)):
    return {"camera": CAMERA, "ambient": 0.05, "materials": MATERIALS, "lights": list(lights), "objects": list(objects)}


#: name → (scene dict, the effects expected on)
FAMILY = {
    "diffuse_only": (_scene(FLOOR, {"name": "box", "type": "box", "material": "clay",
                                    "transforms": [{"translate": [0, 0.5, 0]}]}), {"shadows"}),
    "one_mirror": (_scene(FLOOR, {"name": "mirror", "type": "quad", "size": [6, 3], "material": "mirror",
                                  "transforms": [{"translate": [0, 1.5, -2]}]},
                          _ball("ball", "clay", [0, 0.7, 0])), {"shadows", "reflection", "smooth"}),
    "glass": (_scene(FLOOR, _ball("lens", "glass", [0, 0.7, 0])), {"shadows", "reflection", "refraction", "smooth",
                                                                 "shadows_through_glass"}),
    "lone_convex": (_scene(_ball("ball", "clay", [0, 0.7, 0])), {"smooth"}),
    "shadowing_pair": (_scene(FLOOR, _ball("ball", "clay", [0, 1.2, 0])), {"shadows", "smooth"}),
    "unblockable_light": (_scene(FLOOR, _ball("ball", "clay", [5, 0.7, 0])), {"smooth"}),
}
