"""The scene model: plain data, validated once at load.

A scene is a TOML file or a Python dict with the same layout (see ``docs/scene-format.md``)::

    ambient = [0.05, 0.05, 0.05]        # I_a, the ambient light
    [render]   width/height/spp/max_depth/cutoff/exposure/gather defaults for this scene
    [camera]   type, position, look_at, up, fov (perspective) or view_height (orthographic)
    [materials.NAME]  ka, kd, ks, shininess, kr, kt, ior, emission
    [[lights]] type = point | spot | directional, intensity, position/direction, ...
    [[objects]] name, type, material, smooth, transforms, + the type's parameters

:func:`load_scene` returns a :class:`Scene`; every problem is a one-line :class:`SceneError`.
"""
from __future__ import annotations

import copy
import math
import os
import tomllib
from dataclasses import dataclass, field
from importlib import resources

import numpy as np

from raytrace.scene import shapes
from raytrace.scene.effect_names import EFFECTS
from raytrace.scene.image_files import read_image, read_rgbe
from raytrace.scene.schema import SceneError, Table
from raytrace.scene.textures import load_texture

#: ``Object.bake`` as the kernels see it: what a radiosity bake's per-vertex radiance holds
BAKE_NONE = 0
BAKE_ALL = 1        # all light (emission and every bounce): drawn as it is
BAKE_INDIRECT = 2   # emission + indirect light: area lights add the direct light per pixel
BAKE_REFLECTED = 3  # indirect reflected light ρ·F·(B − E)/π, for final-gather rays: emission,
                    # direct light and the gather's first bounce per pixel (``Effects.final_gather``)
#: ``Object.bake`` → its code
BAKE_CODES = {"all": BAKE_ALL, "indirect": BAKE_INDIRECT, "reflected": BAKE_REFLECTED}


DEFAULT_RENDER = {"width": 512, "height": 512, "spp": 4, "max_depth": 5, "exposure": 0.0, "gather": 16}


@dataclass
class Material:
    """Phong coefficients per RGB channel (each in [0, 1]) plus mirror, glass and emission.

    ``kr`` is a mirror coating; ``kt`` the transparent fraction, split between reflection and
    refraction by the exact Fresnel equations at index ``ior``; ``emission`` is radiance.
    """
    name: str
    ka: np.ndarray
    kd: np.ndarray
    ks: np.ndarray
    shininess: float
    kr: np.ndarray
    kt: np.ndarray
    ior: float
    emission: np.ndarray
    kd_tex: int = -1   # index into Scene.textures, -1 for none
    ks_tex: int = -1
    bump_tex: int = -1     # height map (red channel, 0..1 as stored)
    normal_tex: int = -1   # tangent-space normal map (RGB = (n + 1)/2 as stored)
    bump_scale: float = 1.0


@dataclass
class Light:
    """A light. ``intensity`` is RGB; ``falloff`` is ``inverse_square`` (I/d²) or ``none``.

    An ``area`` light is an emissive object (``object``, its material's emission the radiance)
    sampled with ``samples`` stratified shadow rays per shading point.
    """
    kind: str  # point | spot | directional | area
    intensity: np.ndarray
    position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    direction: np.ndarray = field(default_factory=lambda: np.array([0.0, -1.0, 0.0]))
    falloff: str = "inverse_square"
    inner_deg: float = 180.0
    outer_deg: float = 180.0
    object: str | None = None   # area lights: the emissive object
    object_index: int = -1
    samples: int = 16


@dataclass
class Camera:
    kind: str  # perspective | orthographic
    position: np.ndarray
    look_at: np.ndarray
    up: np.ndarray
    fov_deg: float = 40.0       # vertical field of view (perspective)
    view_height: float = 2.0    # height of the view in scene units (orthographic)


@dataclass
class Object:
    name: str
    kind: str
    vertices: np.ndarray  # (V, 3) float64, world space
    faces: np.ndarray     # (F, 3) int64, into this object's vertices
    normals: np.ndarray   # (V, 3) float64 unit vertex normals
    material: int         # index into Scene.materials
    smooth: bool
    vertex_emission: np.ndarray | None = None  # (V, 3) radiance of a baked mesh (Gouraud-interpolated)
    uvs: np.ndarray | None = None              # (V, 2) texture coordinates, where the geometry has them
    shading: str = ""                          # flat | phong | gouraud ("" → from smooth)
    #: what the bake holds (``vertex_emission`` or ``bake_values``): "all" light; "indirect":
    #: emission + indirect light (the renderer adds the direct light of area lights, physically
    #: scaled, k_d/π, so shadows and falloff stay per pixel); "reflected": the indirect reflected
    #: radiance ρ·F·(B − E)/π, which final-gather rays look up (emission and direct light per
    #: pixel too). See ``radiosity.two_pass``.
    bake: str = "all"
    #: An in-memory radiosity bake on the object's own triangles (``radiosity.two_pass``):
    #: face f was cut into bake_grid[f]² patches (0: none) on the barycentric grid of
    #: ``radiosity.patches``; the values at its (k+1)(k+2)/2 grid points follow one another in
    #: ``bake_values`` (and, for "reflected" bakes, the direct part ρ·F·E/π in ``bake_direct``),
    #: face after face, point (i, j) (weights i/k on the face's second vertex, j/k on its third)
    #: at i·(k+1) − i(i−1)/2 + j.
    bake_grid: np.ndarray | None = None     # (F,) int
    bake_values: np.ndarray | None = None   # (G, 3) radiance
    bake_direct: np.ndarray | None = None   # (G, 3) radiance

    @property
    def baked(self) -> bool:
        """Does the object carry radiosity (a baked mesh file or an in-memory bake)?"""
        return self.vertex_emission is not None or self.bake_grid is not None

    def __post_init__(self):
        if not self.shading:
            self.shading = "phong" if self.smooth else "flat"
        self.smooth = self.shading != "flat"


@dataclass
class Scene:
    source: str
    camera: Camera
    materials: list[Material]
    lights: list[Light]
    objects: list[Object]
    ambient: np.ndarray
    background: np.ndarray
    render: dict
    effects: dict = field(default_factory=dict)  # effect name → forced on/off, from [effects]
    environment: np.ndarray | None = None  # (H, W, 3) lat-long radiance seen by escaping rays
    textures: list = field(default_factory=list)  # raytrace.scene.textures.Texture, indexed by materials

    # -- flattened triangle list (object order), the one every kernel and query indexes ---------
    def flat(self):
        """Vertices (V,3), faces (T,3), normals (V,3), per-triangle material and object ids."""
        if not hasattr(self, "_flat"):
            verts, faces, norms, mats, objs, emis, uvs, base = [], [], [], [], [], [], [], 0
            grid, values, direct = [], [np.zeros((0, 3))], [np.zeros((0, 3))]
            for i, o in enumerate(self.objects):
                verts.append(o.vertices)
                norms.append(o.normals)
                emis.append(o.vertex_emission if o.vertex_emission is not None else np.zeros_like(o.vertices))
                grid.append(o.bake_grid if o.bake_grid is not None else np.zeros(len(o.faces), np.int64))
                if o.bake_grid is not None:
                    values.append(o.bake_values)
                    direct.append(o.bake_direct if o.bake_direct is not None else np.zeros_like(o.bake_values))
                uvs.append(o.uvs if o.uvs is not None else np.zeros((len(o.vertices), 2)))
                faces.append(o.faces + base)
                mats.append(np.full(len(o.faces), o.material, np.int32))
                objs.append(np.full(len(o.faces), i, np.int32))
                base += len(o.vertices)
            self._flat = (np.concatenate(verts), np.concatenate(faces), np.concatenate(norms),
                          np.concatenate(mats), np.concatenate(objs))
            self._vertex_emission = np.concatenate(emis)
            k = np.concatenate(grid).astype(np.int64)
            size = (k + 1) * (k + 2) // 2 * (k > 0)
            self._bake_grids = (k, np.concatenate([[0], np.cumsum(size)[:-1]]).astype(np.int64),
                                np.concatenate(values), np.concatenate(direct))
            self._uvs = np.concatenate(uvs)
        return self._flat

    def vertex_uvs(self) -> np.ndarray:
        """(V, 2) texture coordinates (zeros where an object has none), aligned with flat()[0]."""
        self.flat()
        return self._uvs

    def vertex_emission(self) -> np.ndarray:
        """(V, 3) per-vertex radiance of baked objects (zeros elsewhere), aligned with flat()[0]."""
        self.flat()
        return self._vertex_emission

    def bake_grids(self):
        """(grid k per triangle (T,), first grid point per triangle (T,), values (G, 3), direct
        (G, 3)) of the in-memory bakes (``Object.bake_grid``), aligned with flat()[1]."""
        self.flat()
        return self._bake_grids

    @property
    def triangle_count(self) -> int:
        return sum(len(o.faces) for o in self.objects)

    @property
    def bounds(self) -> np.ndarray:
        v = self.flat()[0]
        return np.stack([v.min(axis=0), v.max(axis=0)])

    @property
    def triangles(self) -> np.ndarray:
        """(T, 3, 3) float64 corner positions, in triangle-id order."""
        v, f = self.flat()[:2]
        return v[f]


def load_scene(scene, base_dir: str | None = None) -> Scene:
    """Load and validate a scene from a TOML path or a dict.

    Parameters
    ----------
    scene : str | os.PathLike | dict | Scene
        A path to a ``.toml`` file, or the same data as a dict (mesh files in a dict are resolved
        against ``base_dir``, default the current directory). A :class:`Scene` is returned as is.

    Raises
    ------
    SceneError
        One line naming the file and the key, for any problem with the scene.
    """
    if isinstance(scene, Scene):
        return scene
    if isinstance(scene, dict):
        return _parse(scene, "<dict>", base_dir)
    path = os.fspath(scene)
    if not os.path.isfile(path):
        raise SceneError(f"{path}: no such scene file")
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as e:
        raise SceneError(f"{path}: not valid TOML: {e}") from None
    return _parse(data, path, os.path.dirname(os.path.abspath(path)))


def _parse(data: dict, source: str, base_dir: str | None) -> Scene:
    top = Table(source, "", data)
    render = dict(DEFAULT_RENDER)
    r = top.table("render")
    if r is not None:
        for k in ("width", "height", "spp", "max_depth", "gather"):
            if r.has(k):
                render[k] = r.number(k, lo=0 if k in ("max_depth", "gather") else 1, hi=1 << 15, integer=True)
        if r.has("cutoff"):
            render["cutoff"] = r.number("cutoff", lo=0, hi=1)
        if r.has("exposure"):
            render["exposure"] = r.number("exposure", lo=-64, hi=64)
        r.finish()
    camera = _camera(top.table("camera", required=True))
    materials, names, textures = [], {}, []
    mats = top.table("materials", required=True)
    for name in list(mats.data):
        names[name] = len(materials)
        materials.append(_material(name, mats.table(name), base_dir, textures))
    mats.finish()
    light_tables = top.tables("lights")
    lights = [_light(t) for t in light_tables]
    objects = [_object(i, t, names, base_dir) for i, t in enumerate(top.tables("objects"))]
    by_name = {o.name: i for i, o in enumerate(objects)}
    for t, light in zip(light_tables, lights):
        if light.kind == "area":
            if light.object not in by_name:
                t.fail(f"no object named '{light.object}'", "object")
            light.object_index = by_name[light.object]
            light.intensity = materials[objects[light.object_index].material].emission
            if not np.any(light.intensity > 0):
                t.fail(f"object '{light.object}' is not emissive (its material has no emission)", "object")
    if not objects:
        top.fail("the scene has no objects", "objects")
    used = set()
    for o in objects:
        if o.name in used:
            top.fail(f"two objects are named '{o.name}'", "objects")
        used.add(o.name)
    effects = {}
    e = top.table("effects")
    if e is not None:
        for k in list(e.data):
            if k not in EFFECTS:
                e.fail(f"unknown effect '{k}' (effects: {', '.join(EFFECTS)})", k)
            effects[k] = e.boolean(k, False)
        e.finish()
    ambient = top.colour("ambient", 0.0, hi=math.inf)
    background = top.colour("background", 0.0, hi=math.inf)
    environment = None
    if top.has("environment"):
        environment = _environment(top, base_dir)
    top.finish()
    for t, o in zip(top.tables("objects"), objects):
        m = materials[o.material]
        if max(m.kd_tex, m.ks_tex, m.bump_tex, m.normal_tex) >= 0 and o.uvs is None:
            t.fail(f"material '{m.name}' has a texture but this {o.kind} has no texture coordinates", "material")
    return Scene(source, camera, materials, lights, objects, ambient, background, render, effects, environment,
                 textures)


def _environment(t: Table, base_dir: str | None) -> np.ndarray:
    """A lat-long environment image as linear radiance (H, W, 3): .npy, .hdr (Radiance RGBE, run-length
    encoded or flat) or other images (sRGB-decoded, 16-bit PNGs at 16 bits: ``image_files.read_image``)."""
    name = t.string("environment")
    path = name if os.path.isabs(name) or base_dir is None else os.path.join(base_dir, name)
    if not os.path.isfile(path):
        t.fail(f"no such file '{path}'", "environment")
    ext = os.path.splitext(path)[1].lower()
    try:
        if ext == ".npy":
            img = np.load(path).astype(np.float64)
        elif ext == ".hdr":
            img = read_rgbe(path).astype(np.float64)
        else:
            c = read_image(path)
            img = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    except Exception as e:  # a broken file is one line for the user
        t.fail(f"cannot read '{path}': {e}".splitlines()[0], "environment")
    if img.ndim != 3 or img.shape[2] != 3 or min(img.shape[:2]) < 1:
        t.fail(f"'{path}' is not an RGB image", "environment")
    if not np.all(np.isfinite(img)) or np.any(img < 0):
        t.fail(f"'{path}' has negative or non-finite values", "environment")
    return img


def _camera(t: Table) -> Camera:
    kind = t.string("type", "perspective", choices=("perspective", "orthographic"))
    cam = Camera(kind, t.vector("position", required=True), t.vector("look_at", required=True),
                 t.vector("up", default=[0, 1, 0]))
    if kind == "perspective":
        cam.fov_deg = t.number("fov", 40.0, lo=0, hi=179, lo_open=True)
    else:
        cam.view_height = t.number("view_height", 2.0, lo=0, lo_open=True)
    forward = cam.look_at - cam.position
    if np.linalg.norm(forward) == 0:
        t.fail("look_at equals position", "look_at")
    if np.linalg.norm(np.cross(forward, cam.up)) <= 1e-9 * np.linalg.norm(forward) * np.linalg.norm(cam.up):
        t.fail("up is parallel to the viewing direction", "up")
    t.finish()
    return cam


def _material(name: str, t: Table, base_dir: str | None = None, textures: list | None = None) -> Material:
    tex = {}
    for key in ("kd_texture", "ks_texture", "bump_texture", "normal_texture"):
        if t.has(key):
            textures.append(load_texture(t, key, base_dir, srgb=key in ("kd_texture", "ks_texture")))
            tex[key] = len(textures) - 1
    if "bump_texture" in tex and "normal_texture" in tex:
        t.fail("use either bump_texture or normal_texture, not both", "normal_texture")
    bump_scale = t.number("bump_scale", 1.0, lo=-1e6, hi=1e6) if "bump_texture" in tex else 1.0
    for key in ("texture_wrap", "texture_scale", "checker_squares", "checker_colors"):
        if t.has(key) and not tex:
            t.fail("only meaningful with kd_texture or ks_texture", key)
    kd = t.colour("kd", 1.0 if "kd_texture" in tex else 0.0)
    ks = t.colour("ks", 1.0 if "ks_texture" in tex else 0.0)
    m = Material(name, ka=t.colour("ka", kd), kd=kd, ks=ks,
                 shininess=t.number("shininess", 32.0, lo=0, hi=1e6), kr=t.colour("kr", 0.0),
                 kt=t.colour("kt", 0.0), ior=t.number("ior", 1.5, lo=0, hi=10, lo_open=True),
                 emission=t.colour("emission", 0.0, hi=math.inf),
                 kd_tex=tex.get("kd_texture", -1), ks_tex=tex.get("ks_texture", -1),
                 bump_tex=tex.get("bump_texture", -1), normal_tex=tex.get("normal_texture", -1), bump_scale=bump_scale)
    t.finish()
    return m


def _light(t: Table) -> Light:
    kind = t.string("type", required=True, choices=("point", "spot", "directional", "area"))
    if kind == "area":
        light = Light(kind, np.zeros(3), object=t.string("object", required=True),
                      samples=int(t.number("samples", 16, lo=1, hi=4096, integer=True)))
        t.finish()
        return light
    light = Light(kind, t.colour("intensity", required=True, hi=math.inf))
    if kind == "directional":
        light.direction = _unit(t, "direction", required=True)
    else:
        light.position = t.vector("position", required=True)
        light.falloff = t.string("falloff", "inverse_square", choices=("inverse_square", "none"))
    if kind == "spot":
        if t.has("look_at"):
            d = t.vector("look_at") - light.position
            if np.linalg.norm(d) == 0:
                t.fail("look_at equals position", "look_at")
            light.direction = d / np.linalg.norm(d)
        else:
            light.direction = _unit(t, "direction", required=True)
        light.outer_deg = t.number("outer_angle", 30.0, lo=0, hi=180, lo_open=True)
        light.inner_deg = t.number("inner_angle", light.outer_deg, lo=0, hi=light.outer_deg)
    t.finish()
    return light


def _unit(t: Table, k: str, required=False) -> np.ndarray:
    v = t.vector(k, required=required)
    if np.linalg.norm(v) == 0:
        t.fail("direction is zero", k)
    return v / np.linalg.norm(v)


def _object(i: int, t: Table, materials: dict, base_dir: str | None) -> Object:
    name = t.string("name", f"object{i}")
    kind = t.string("type", required=True, choices=shapes.PRIMITIVES)
    mat = t.string("material", required=True)
    if mat not in materials:
        t.fail(f"unknown material '{mat}'", "material")
    smooth = t.boolean("smooth", kind in shapes.SMOOTH_BY_DEFAULT)
    shading = t.string("shading", "phong" if smooth else "flat", choices=("flat", "phong", "gouraud"))
    if t.has("smooth") and t.has("shading") and smooth != (shading != "flat"):
        t.fail(f"smooth = {str(smooth).lower()} contradicts shading = \"{shading}\"", "shading")
    baked = t.boolean("baked", False)
    if baked and not (kind == "mesh" and t.has("file")):
        t.fail("baked = true needs a mesh file written by 'radiosity bake'", "baked")
    vertices, faces, normals, uvs = shapes.build_geometry(t, kind, base_dir)
    emission = shapes.baked_radiance(t, base_dir, len(vertices)) if baked else None
    m = shapes.transform_matrix(t)
    vertices, faces, normals = shapes.apply_transform(m, vertices, faces, normals)
    if not np.all(np.isfinite(vertices)):
        t.fail("the transforms give non-finite vertices", "transforms")
    t.finish()
    return Object(name, kind, vertices, faces, normals, materials[mat], smooth, emission, uvs, shading)


def shipped_scene(name: str) -> str:
    """Path of a scene shipped in ``scenes/`` (from a source checkout or the installed package)."""
    checkout = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # raytrace/scene/..
    here = os.path.join(checkout, "scenes", name)
    if os.path.isfile(here):
        return here
    return str(resources.files("warplight_scenes") / name)


def with_shadow_samples(scene, n: int):
    """A copy of ``scene`` whose every area light casts ``n`` shadow rays per shading point."""
    sc = copy.copy(scene)
    sc.lights = [copy.copy(x) for x in scene.lights]
    for x in sc.lights:
        if x.kind == "area":
            x.samples = int(n)
    return sc
