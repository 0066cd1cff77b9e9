"""The shadow planner's vectorised pre-filter gives the same answer as checking every pair."""
import numpy as np
import pytest

import raytrace
from raytrace.render import effects


def _scene(n, heights, seed=0):
    rng = np.random.default_rng(seed)
    k = int(np.ceil(np.sqrt(n)))
    objs = []
    for i in range(n):
        kind = ["quad", "box", "icosphere"][i % 3] if heights else "quad"
        o = {"name": f"o{i}", "type": kind, "material": "m",
             "transforms": [{"translate": [i % k, float(rng.uniform(0, 0.3)) if heights else 0.0, i // k]}]}
        if kind == "quad":
            o["size"] = [0.5, 0.5]
            o["transforms"].insert(0, {"rotate": [1, 0, 0], "degrees": -90})
        elif kind == "box":
            o["size"] = [0.3, 0.3, 0.3]
        else:
            o.update(radius=0.2, subdivisions=1)
        objs.append(o)
    return raytrace.load_scene({
        "camera": {"position": [k / 2, 10, -5], "look_at": [k / 2, 0, k / 2], "fov": 60},
        "materials": {"m": {"kd": 0.5}},
        "lights": [{"type": "point", "position": [k / 2, 5, k / 2], "intensity": 10},
                   {"type": "directional", "direction": [0.3, -1, 0.2], "intensity": 1}],
        "objects": objs})


def _every_pair(scene, light):
    """The planner's rule without the pre-filter: every lit object against every other object."""
    lo, hi = scene.bounds
    diag = float(np.linalg.norm(hi - lo)) or 1.0
    tol = 1e-6 * diag
    info = [effects._shape_info(o) for o in scene.objects]
    for i, o in enumerate(scene.objects):
        if not info[i]["convex"]:
            return True
        lpts = ((0.5 * (info[i]["box"][0] + info[i]["box"][1]) - light.direction * 4 * diag)[None]
                if light.kind == "directional" else light.position[None])
        pts = np.vstack([o.vertices, lpts])
        span = np.stack([pts.min(0), pts.max(0)])
        for j, b in enumerate(scene.objects):
            if j != i and not effects._separated(info[i], lpts, pts, span, info[j], b, tol):
                return True
    return False


@pytest.mark.parametrize("heights", [False, True], ids=["coplanar_quads", "mixed_shapes"])
def test_prefilter_agrees_with_every_pair(heights):
    scene = _scene(60, heights)
    for light in scene.lights:
        blocked = effects.light_can_be_blocked(scene, light)[0]
        assert blocked == _every_pair(scene, light)
        assert blocked == heights   # quads in one plane cannot shadow each other; boxes beside spheres can


def test_a_thousand_coplanar_quads_need_no_shadow_rays():
    # every pair is separated here, so the planner visits all of them: the pre-filter keeps that fast
    scene = _scene(1000, False)
    assert not effects.light_can_be_blocked(scene, scene.lights[0])[0]
