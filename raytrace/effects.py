"""Which effects a scene needs, and why: the plan the render kernel is specialised to.

Each rule reads the scene alone (plus the requested samples per pixel):

* shadow rays: on when the scene has a light and geometry that could block it;
* reflection rays: on when some material has k_r > 0 or k_t > 0 (glass reflects by Fresnel);
* refraction rays: on when some material has k_t > 0;
* smooth normals: on when some object is smoothly shaded;
* supersampling (stratified jitter): on when spp > 1 (one sample goes through the pixel centre).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .integrator import Effects


@dataclass
class Decision:
    on: bool
    reason: str


def plan(scene, spp: int, max_depth: int) -> dict[str, Decision]:
    """Map effect name → Decision for this scene."""
    used = sorted({o.material for o in scene.objects})
    mats = [scene.materials[i] for i in used]
    mirrors = [m.name for m in mats if np.any(m.kr > 0)]
    glass = [m.name for m in mats if np.any(m.kt > 0)]
    smooth = [o.name for o in scene.objects if o.smooth]
    lit = [m.name for m in mats if np.any(m.kd > 0) or np.any(m.ks > 0)]
    d = {}
    if not scene.lights:
        d["shadows"] = Decision(False, "the scene has no lights")
    elif not lit:
        d["shadows"] = Decision(False, "no material has a diffuse or specular term")
    else:
        d["shadows"] = Decision(True, f"{len(scene.lights)} light(s) and {scene.triangle_count} triangles that may block them")
    if max_depth == 0:
        d["reflection"] = Decision(False, "max_depth is 0")
        d["refraction"] = Decision(False, "max_depth is 0")
    else:
        d["reflection"] = (Decision(True, "reflective materials: " + ", ".join(sorted(set(mirrors + glass))))
                           if mirrors or glass else Decision(False, "no material has kr > 0 or kt > 0"))
        d["refraction"] = (Decision(True, "transparent materials: " + ", ".join(glass))
                           if glass else Decision(False, "no material has kt > 0"))
    d["smooth"] = (Decision(True, "smooth objects: " + ", ".join(smooth[:5]) + (" …" if len(smooth) > 5 else ""))
                   if smooth else Decision(False, "every object is flat-shaded"))
    d["supersampling"] = Decision(spp > 1, f"spp = {spp}")
    baked = [o.name for o in scene.objects if o.vertex_emission is not None]
    d["baked"] = (Decision(True, "baked radiosity meshes: " + ", ".join(baked)) if baked
                  else Decision(False, "no object carries baked radiosity"))
    return d


def to_effects(decisions: dict[str, Decision]) -> Effects:
    return Effects(**{k: v.on for k, v in decisions.items()})
