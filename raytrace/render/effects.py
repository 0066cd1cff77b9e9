"""Which effects a scene needs, and why: the plan the render kernel is specialised to.

Each rule reads the scene alone (plus spp, max_depth and the cut-off):

=================  ==========================================================================
effect             on when
=================  ==========================================================================
``shadows``        some light can be blocked: a lit (k_d or k_s > 0) object is not convex
                   (it may shadow itself), or another object's box overlaps the box spanned by
                   the lit object and the light (the only place a blocker can stand). Shadow
                   rays are then traced only toward lights that can be blocked.
``reflection``     some material has k_r > 0 or k_t > 0 (glass reflects by Fresnel), depth > 0
``refraction``     some material has k_t > 0, depth > 0
``smooth``         some object is Phong-shaded (interpolated normals, lit per sample)
``gouraud``        some object is Gouraud-shaded (lit at its vertices, colours interpolated)
``supersampling``  spp > 1 (with one sample per pixel the ray goes through the pixel centre)
``baked``          some object carries baked radiosity (per-vertex radiance)
``area_lights``    some light is an area light (an emissive object sampled with N shadow rays)
``environment``    the scene has an environment image (escaping rays look it up; else background)
``textures``       some material used by an object has kd_texture, ks_texture or kr_texture
``bump``           some material has a bump_texture (height map) or normal_texture
``glass_contact``  two transparent objects touch (their boxes meet): glass-to-glass interfaces are
                   then looked for at every refraction
``final_gather``   some object carries a bake of reflected light (the radiosity pass with
                   ``gather`` > 0): its indirect light is gathered per pixel by rays that look
                   the bake up where they land
``radiosity``      only when asked (``[effects] radiosity = true`` or ``--effect radiosity=on``)
=================  ==========================================================================

``backface_culling`` is on when some object has ``cull_backfaces = true``: camera, reflected and
refracted rays then pass through that object's back faces. ``vertex_colors`` is on when some
object has per-vertex or per-face colours (they multiply its k_d). ``shadows_through_glass`` is
on when shadows are and some object is transparent (k_t > 0): shadow rays then pass through
transparent faces, attenuated by k_t·(1 − F) at each (F the Fresnel reflectance at the ray's
angle; the ray is not bent: no caustics); off, glass casts solid shadows (classic Whitted).

The bounce depth is planned too: with w the largest per-bounce weight (max over materials and
channels of k_r + k_t), no ray deeper than the largest d with w^d > cut-off can pass the cut-off,
so the kernel's stack is sized for min(max_depth, d).

An effect can be forced on or off (scene file ``[effects]`` table, or ``effects=`` / ``--effect``,
the command line winning). Forcing off an effect the scene needs gives a warning naming what will
be missing. Forced-on effects that the scene does not need cost time and change nothing, except
``supersampling`` with spp = 1, which moves the single sample off the pixel centre.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from raytrace.render.integrator import Effects
from raytrace.scene.effect_names import EFFECTS, KERNEL_EFFECTS  # noqa: F401  (re-exported)

UNAVAILABLE: dict[str, str] = {}


@dataclass
class Decision:
    on: bool
    reason: str
    needed: bool = False   # what the scene alone asked for
    forced: bool = False


@dataclass
class Plan:
    decisions: dict[str, Decision]
    occludable: list[bool]      # per light: can anything block it?
    light_reasons: list[str]
    depth: int                  # bounce depth the kernel is sized for
    depth_reason: str
    warnings: list[str] = field(default_factory=list)

    def effects(self) -> Effects:
        return Effects(**{k: self.decisions[k].on for k in KERNEL_EFFECTS})

    def to_json(self) -> dict:
        d = {k: {"on": v.on, "reason": v.reason, **({"forced": True} if v.forced else {})}
             for k, v in self.decisions.items()}
        d["depth"] = {"value": self.depth, "reason": self.depth_reason}
        d["lights"] = [{"shadow_rays": o, "reason": r} for o, r in zip(self.occludable, self.light_reasons)]
        return d

    def lines(self) -> list[str]:
        w = max(len(k) for k in self.decisions)
        out = [f"  {k:<{w}} {'on ' if v.on else 'off'}  {v.reason}" for k, v in self.decisions.items()]
        out.append(f"  {'depth':<{w}} {self.depth:<3}  {self.depth_reason}")
        for i, (o, r) in enumerate(zip(self.occludable, self.light_reasons)):
            out.append(f"  light {i:<{w - 6}} {'shadow rays' if o else 'no shadow rays'}: {r}")
        return out


def plan(scene, spp: int, max_depth: int, cutoff: float = 1e-3, force: dict | None = None) -> Plan:
    """The effect plan for ``scene``; ``force`` maps effect names to bool (overrides the scene's)."""
    used = sorted({o.material for o in scene.objects})
    mats = [scene.materials[i] for i in used]
    d: dict[str, Decision] = {}

    # -- shadows, per light ---------------------------------------------------------------------
    occl, reasons = [], []
    for light in scene.lights:
        o, r = light_can_be_blocked(scene, light)
        occl.append(o)
        reasons.append(r)
    lit = [m for m in mats if np.any(m.kd > 0) or np.any(m.ks > 0)]
    if not scene.lights:
        d["shadows"] = Decision(False, "the scene has no lights")
    elif not lit:
        d["shadows"] = Decision(False, "no material has a diffuse or specular term")
    elif not any(occl):
        d["shadows"] = Decision(False, "nothing can block any light: " + "; ".join(reasons))
    else:
        d["shadows"] = Decision(True, f"{sum(occl)} of {len(occl)} light(s) can be blocked")

    # -- reflection, refraction and depth ---------------------------------------------------------
    mirrors = [m.name for m in mats if np.any(m.kr > 0)]
    glass = [m.name for m in mats if np.any(m.kt > 0)]
    if max_depth == 0:
        d["reflection"] = Decision(False, "max_depth is 0")
        d["refraction"] = Decision(False, "max_depth is 0")
    else:
        d["reflection"] = (Decision(True, "reflective materials: " + ", ".join(sorted(set(mirrors + glass))))
                           if mirrors or glass else Decision(False, "no material has kr > 0 or kt > 0"))
        d["refraction"] = (Decision(True, "transparent materials: " + ", ".join(glass))
                           if glass else Decision(False, "no material has kt > 0"))
    w = max([float(np.max(m.kr + m.kt)) for m in mats] + [0.0])
    depth, depth_reason = bounce_depth(w, max_depth, cutoff)

    smooth = [o.name for o in scene.objects if o.shading == "phong"]
    d["smooth"] = (Decision(True, "Phong-shaded (interpolated normals): " + _names(smooth)) if smooth
                   else Decision(False, "no object has interpolated normals (shading = \"phong\")"))
    gouraud = [o.name for o in scene.objects if o.shading == "gouraud"]
    d["gouraud"] = (Decision(True, "Gouraud-shaded (lit at vertices): " + _names(gouraud)) if gouraud
                    else Decision(False, "no object is Gouraud-shaded"))
    d["supersampling"] = Decision(spp > 1, f"spp = {spp}" + (" (one sample through each pixel centre)" if spp == 1 else ""))
    baked = [o.name for o in scene.objects if o.baked]
    d["baked"] = (Decision(True, "baked radiosity meshes: " + _names(baked)) if baked
                  else Decision(False, "no object carries baked radiosity"))
    emissive = [o.name for o in scene.objects if np.any(scene.materials[o.material].emission > 0)]
    area = [x.object for x in scene.lights if x.kind == "area"]
    if area:
        d["area_lights"] = Decision(True, "area lights sampled with shadow rays: " + _names(area))
    else:
        d["area_lights"] = Decision(False, "the scene has no area lights" + (
            f" (emissive surfaces {_names(emissive)} are drawn with their radiance; an [[lights]] entry of "
            "type 'area' samples one)" if emissive else ""))
    d["environment"] = (Decision(True, "escaping rays see the environment image") if scene.environment is not None
                        else Decision(False, "no environment image: escaping rays see the background colour"))
    textured = [m.name for m in mats if m.kd_tex >= 0 or m.ks_tex >= 0 or m.kr_tex >= 0]
    d["textures"] = (Decision(True, "textured materials: " + _names(textured)) if textured
                     else Decision(False, "no material uses a texture"))
    d["glass_contact"] = glass_contact(scene) if d["refraction"].on else Decision(False, "no refraction")
    bumped = [m.name for m in mats if m.bump_tex >= 0 or m.normal_tex >= 0]
    d["bump"] = (Decision(True, "bump- or normal-mapped materials: " + _names(bumped)) if bumped
                 else Decision(False, "no material has a bump_texture or normal_texture"))
    gathered = [o.name for o in scene.objects if o.baked and o.bake == "reflected"]
    d["final_gather"] = (Decision(True, "indirect light gathered per pixel from the bake of reflected light on: "
                                  + _names(gathered)) if gathered
                         else Decision(False, "no object carries a bake of reflected light (the radiosity pass makes "
                                              "one when every emitter is an area light and gather > 0)"))
    glassy = [o.name for o in scene.objects if np.any(scene.materials[o.material].kt > 0)]
    if not d["shadows"].on:
        d["shadows_through_glass"] = Decision(False, "no shadow rays")
    elif glassy:
        d["shadows_through_glass"] = Decision(True, "shadow rays pass through the transparent objects "
                                                    + _names(glassy) + ", attenuated by k_t·(1 − F) at each face")
    else:
        d["shadows_through_glass"] = Decision(False, "no transparent object (kt > 0) can block a light")
    coloured = [o.name for o in scene.objects if getattr(o, "colors", None) is not None]
    d["vertex_colors"] = (Decision(True, "per-vertex or per-face colours multiply kd on: " + _names(coloured))
                          if coloured else Decision(False, "no object has vertex or face colours"))
    culled = [o.name for o in scene.objects if o.cull_backfaces]
    d["backface_culling"] = (Decision(True, "back faces culled on: " + _names(culled)) if culled
                             else Decision(False, "no object has cull_backfaces = true"))
    d["radiosity"] = Decision(False, "indirect diffuse light not requested (scene [effects] radiosity = true or "
                                     "--effect radiosity=on asks for it)")
    for v in d.values():
        v.needed = v.on

    # -- forcing: the scene file first, then the caller ------------------------------------------
    warnings = []
    merged = {**getattr(scene, "effects", {}), **(force or {})}
    for k, v in merged.items():
        if k not in d:
            raise ValueError(f"unknown effect '{k}' (effects: {', '.join(EFFECTS)})")
        v = bool(v)
        if v and k in UNAVAILABLE:
            raise ValueError(f"cannot force {k} on: {UNAVAILABLE[k]}")
        was = d[k]
        if v == was.on:
            continue
        if k == "radiosity" and v:
            d[k] = Decision(True, "indirect diffuse light requested", needed=True, forced=True)
            continue
        d[k] = Decision(v, f"forced {'on' if v else 'off'} (plan: {was.reason})", needed=was.needed, forced=True)
        if not v and was.needed:
            warnings.append(f"{k} forced off although the scene needs it ({was.reason}): "
                            + MISSING.get(k, "that effect will be missing"))
    if d["shadows"].forced and d["shadows"].on:
        occl = [True] * len(occl)
    return Plan(d, occl, reasons, depth if (d["reflection"].on or d["refraction"].on) else 0,
                depth_reason, warnings)


MISSING = {
    "shadows": "every light will shine through objects (no shadows)",
    "reflection": "mirrors and glass will show no reflections",
    "refraction": "glass will be opaque to what lies behind it",
    "smooth": "smooth objects will show their facets",
    "supersampling": "edges will alias (one sample per pixel)",
    "baked": "baked meshes will be shaded as plain surfaces",
    "shadows_through_glass": "glass will cast solid black shadows",
}


def glass_contact(scene) -> Decision:
    """On when two transparent objects' bounding boxes meet (within a relative 1e-6)."""
    glassy = [o for o in scene.objects if np.any(scene.materials[o.material].kt > 0)]
    lo, hi = scene.bounds
    tol = 1e-6 * (float(np.linalg.norm(hi - lo)) or 1.0)
    for i, a in enumerate(glassy):
        for b in glassy[i + 1:]:
            if np.all(a.vertices.min(0) <= b.vertices.max(0) + tol) and np.all(b.vertices.min(0) <= a.vertices.max(0) + tol):
                return Decision(True, f"transparent objects '{a.name}' and '{b.name}' touch")
    return Decision(False, "no two transparent objects touch")


def _names(names: list[str]) -> str:
    return ", ".join(names[:5]) + (f" and {len(names) - 5} more" if len(names) > 5 else "")


def bounce_depth(w: float, max_depth: int, cutoff: float):
    """(depth, reason): the deepest bounce whose throughput w^d can exceed the cut-off."""
    if w <= 0 or max_depth == 0:
        return 0, "no material reflects or transmits" if w <= 0 else "max_depth is 0"
    if w >= 1 or cutoff <= 0:
        return max_depth, f"max_depth {max_depth} (largest bounce weight {w:g} never falls below the cut-off)"
    d = math.floor(math.log(cutoff) / math.log(w) - 1e-9)  # largest d with w^d > cutoff
    if d >= max_depth:
        return max_depth, f"max_depth {max_depth} (weight {w:g}^{max_depth} stays above cut-off {cutoff:g})"
    return max(d, 0), f"weight {w:g}^{d + 1} falls below cut-off {cutoff:g} (max_depth {max_depth})"


def light_can_be_blocked(scene, light) -> tuple[bool, str]:
    """Conservative: False only when no geometry can lie between this light and a lit point.

    Object B cannot block the light L from a lit object A when B is separated from A ∪ {L}: by
    their bounding boxes, by a face plane of B (B convex: all of A and L in front of it), by every
    triangle of B at once (all of A and L on one side of each triangle's plane), or by A's plane
    (A planar, B on the far side from L). A lit object that is
    neither planar nor convex may shadow itself.
    """
    lo, hi = scene.bounds
    diag = float(np.linalg.norm(hi - lo)) or 1.0
    tol = 1e-6 * diag
    info = [_shape_info(o) for o in scene.objects]
    boxes = np.stack([x["box"] for x in info]) if info else np.zeros((0, 2, 3))
    planar = np.array([x["planar"] for x in info], bool)
    # each planar object's first face plane (unit normal, offset), for the vectorised side test
    plane_n = np.array([x["normals"][0] if x["planar"] else np.zeros(3) for x in info]).reshape(-1, 3)
    plane_d = np.array([x["points"][0] @ x["normals"][0] if x["planar"] else 0.0 for x in info])
    for i, o in enumerate(scene.objects):
        m = scene.materials[o.material]
        if not (np.any(m.kd > 0) or np.any(m.ks > 0)):
            continue  # not lit by lights: never needs a shadow ray
        if not info[i]["convex"]:
            return True, f"'{o.name}' is not convex and may shadow itself"
        if light.kind == "directional":
            lpts = (0.5 * (info[i]["box"][0] + info[i]["box"][1]) - light.direction * 4 * diag)[None]
        elif light.kind == "area":
            if light.object_index == i:
                continue  # the emitter does not light itself
            lpts = scene.objects[light.object_index].vertices
        else:
            lpts = light.position[None]
        pts = np.vstack([o.vertices, lpts])
        span = np.stack([pts.min(0), pts.max(0)])
        # the two cheapest separations of _separated, for every object at once: boxes apart, or a
        # planar object with all of A ∪ {L} on one side of its plane; the rest are checked one by one
        near = ~(np.any(boxes[:, 0] > span[1] + tol, axis=1) | np.any(boxes[:, 1] < span[0] - tol, axis=1))
        side = pts @ plane_n.T - plane_d
        near &= ~(planar & (np.all(side >= -tol, axis=0) | np.all(side <= tol, axis=0)))
        for j in np.flatnonzero(near):
            b = scene.objects[j]
            own = j == light.object_index and info[j]["convex"]  # a convex emitter cannot block itself
            if j != i and not own and not _separated(info[i], lpts, pts, span, info[j], b, tol):
                return True, f"'{b.name}' may stand between it and '{o.name}'"
    return False, "no object can stand between it and a lit surface"


def _shape_info(o) -> dict:
    v, f = o.vertices, o.faces
    tri = v[f]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    length = np.linalg.norm(n, axis=1)
    ok = length > 0
    n, p0 = n[ok] / np.maximum(length[ok, None], 1e-300), tri[ok, 0]
    scale = float(np.ptp(v, axis=0).max()) or 1.0
    planar = bool(len(n) and np.all(np.abs((v - p0[0]) @ n[0]) <= 1e-6 * scale))
    return {"box": np.stack([v.min(0), v.max(0)]), "normals": n, "points": p0, "planar": planar,
            "convex": planar or self_shadow_free(v, f)}


def _separated(a, lpts, pts, span, b, obj_b, tol) -> bool:
    """Is object B (info b) separated from the lit object A ∪ {L} (points pts, box span)?"""
    bb = b["box"]
    if np.any(bb[0] > span[1] + tol) or np.any(bb[1] < span[0] - tol):
        return True
    if b["planar"]:
        d = (pts - b["points"][0]) @ b["normals"][0]
        if np.all(d >= -tol) or np.all(d <= tol):
            return True
    elif len(b["normals"]) * len(pts) <= 2e7:
        d = pts @ b["normals"].T - (b["points"] * b["normals"]).sum(1)   # (points, faces)
        if b["convex"] and np.any(np.all(d >= -tol, axis=0)):
            return True   # a convex B lies behind each of its face planes
        if np.all(np.all(d >= -tol, axis=0) | np.all(d <= tol, axis=0)):
            return True   # no triangle of B has points of A ∪ {L} on both sides of its plane
    if a["planar"]:
        side = (lpts - a["points"][0]) @ a["normals"][0]
        db = (obj_b.vertices - a["points"][0]) @ a["normals"][0]
        if (np.all(side > tol) and np.all(db <= tol)) or (np.all(side < -tol) and np.all(db >= -tol)):
            return True
    return False


def self_shadow_free(vertices: np.ndarray, faces: np.ndarray, limit: float = 2e7) -> bool:
    """True for a planar surface or a convex one (every vertex behind or on every face's plane)."""
    if len(faces) == 0:
        return True
    tri = vertices[faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    length = np.linalg.norm(n, axis=1)
    ok = length > 0
    if not ok.any():
        return True
    n = n[ok] / length[ok, None]
    p0 = tri[ok, 0]
    scale = float(np.ptp(vertices, axis=0).max()) or 1.0
    tol = 1e-6 * scale
    # planar: all vertices on the first face's plane
    if np.all(np.abs((vertices - p0[0]) @ n[0]) <= tol):
        return True
    if len(n) * len(vertices) > limit:
        return False  # too large to check here: assume it may shadow itself
    step = max(1, int(limit // max(len(vertices), 1) // 8))
    for s in range(0, len(n), step):
        dist = (vertices @ n[s:s + step].T) - (p0[s:s + step] * n[s:s + step]).sum(1)
        if np.any(dist > tol):
            return False
    return True


def radiosity_requested(scene, effects: dict | None = None) -> bool:
    """Does the scene's ``[effects]`` table or the caller ask for the radiosity pass (which only a
    request turns on; it runs before the render, in :func:`radiosity.render`)?"""
    return bool({**getattr(scene, "effects", {}), **(effects or {})}.get("radiosity", False))
