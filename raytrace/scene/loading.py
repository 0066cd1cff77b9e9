"""Loading a scene: the TOML layout (or a dict of it), glTF and OBJ files, trimesh meshes.

A scene is a TOML file or a Python dict with the same layout (see ``docs/scene-format.md``)::

    unit = "mm"                         # optional: the length unit (m, cm, mm, km, in, ft)
    ambient = [0.05, 0.05, 0.05]        # I_a, the ambient light
    [render]   width/height/spp/max_depth/cutoff/exposure/gather defaults for this scene
    [camera]   type, position, look_at, up, fov (perspective) or view_height (orthographic)
    [materials.NAME]  ka, kd, ks, shininess, kr, kt, ior, emission, textures, displacement
    [[lights]] type = point | spot | directional, intensity, position/direction, ...
    [[objects]] name, type, material, smooth, transforms, + the type's parameters
    [[objects]] type = "scene", file = "room.glb": a glTF/OBJ file's objects (raytrace.scene.formats)

A ``.glb``, ``.gltf`` or ``.obj`` file, or a trimesh mesh or scene, is read into the same layout
(:mod:`raytrace.scene.gltf`, :mod:`raytrace.scene.obj`) and parsed like a dict.

:func:`load_scene` returns a :class:`Scene`; every problem is a one-line :class:`SceneError`.
"""
from __future__ import annotations

import math
import os
import sys
import tomllib
import warnings

import numpy as np
from PIL import Image
import trimesh

from raytrace import limits
from raytrace.numerics import srgb_decode
from raytrace.scene import camera_lens, camera_path, displacement, formats, shapes, transforms, vertex_colors
from raytrace.scene.effect_names import EFFECTS
from raytrace.scene.image_files import read_image, read_rgbe
from raytrace.scene.schema import SceneError, Table
from raytrace.scene.model import DEFAULT_RENDER, RENDER_RANGES, Camera, Light, Material, Object, Scene
from raytrace.scene.textures import FILTERS, Texture, load_texture, set_filter


def load_scene(scene, base_dir: str | None = None, camera: str | int | None = None) -> Scene:
    """Load and validate a scene: a file, a dict, a trimesh mesh or scene.

    Parameters
    ----------
    scene : str | os.PathLike | dict | trimesh.Trimesh | trimesh.Scene | Scene
        A path to a ``.toml``, ``.glb``, ``.gltf`` or ``.obj`` file; the TOML layout as a dict
        (mesh files in a dict are resolved against ``base_dir``, default the current directory; an
        object may carry ``"mesh": trimesh.Trimesh``); or a trimesh mesh or scene, read like the
        glTF it exports. A :class:`Scene` is returned as is.
    camera : str | int, optional
        glTF only: the camera by name or index (default: the first).

    Notes on the load (features of a file that are not mapped, a default light) are printed to
    stderr, one line each, and kept in ``Scene.warnings``.

    Raises
    ------
    SceneError
        One line naming the file and the key, for any problem with the scene.
    """
    if isinstance(scene, Scene):
        return scene
    if isinstance(scene, dict):
        sc = _guarded(_parse, "<dict>", scene, "<dict>", base_dir)
        _print_warnings(sc)
        return sc
    if isinstance(scene, (trimesh.Trimesh, trimesh.Scene)):
        return _imported(formats.read_trimesh(scene, camera), f"<trimesh.{type(scene).__name__}>", None)
    path = os.fspath(scene)
    if not os.path.isfile(path):
        raise SceneError(f"{path}: no such scene file")
    if os.path.splitext(path)[1].lower() in formats.READERS:
        return _imported(formats.read_file(path, camera), path, os.path.dirname(os.path.abspath(path)))
    if camera is not None:
        raise SceneError(f"{path}: camera: only a glTF file's cameras can be chosen")
    try:
        with open(path, "rb") as fh:
            data = _guarded(tomllib.load, path, fh)
    except tomllib.TOMLDecodeError as e:
        raise SceneError(f"{path}: not valid TOML: {e}") from None
    except UnicodeDecodeError as e:
        raise SceneError(f"{path}: not valid TOML: not UTF-8 text ({e.reason} at byte {e.start})") from None
    sc = _guarded(_parse, path, data, path, os.path.dirname(os.path.abspath(path)))
    _print_warnings(sc)
    return sc


def _guarded(fn, source: str, *args):
    """``fn(*args)``, with a nesting too deep for Python's recursion (a 5,000-deep array or table,
    in TOML or a dict) a SceneError instead of a RecursionError."""
    try:
        return fn(*args)
    except RecursionError:
        raise SceneError(f"{source}: arrays or tables are nested too deeply") from None


def _imported(imp, source: str, base_dir: str | None) -> Scene:
    sc = _guarded(_parse, source, imp.data, source, base_dir)
    sc.warnings = list(imp.warnings) + sc.warnings
    sc.cameras = [(name, _camera(Table(source, f"cameras[{i}]", d))) for i, (name, d) in enumerate(imp.cameras)]
    sc.nodes = imp.nodes
    _print_warnings(sc)
    return sc


def _print_warnings(sc: Scene):
    for w in sc.warnings:
        print(f"{sc.source}: {w}", file=sys.stderr)


def _parse(data: dict, source: str, base_dir: str | None) -> Scene:
    warnings = []
    data = formats.expand_includes(data, source, base_dir, warnings)
    top = Table(source, "", data)
    unit = top.string("unit", choices=tuple(formats.UNITS)) if top.has("unit") else ""
    render = dict(DEFAULT_RENDER)
    r = top.table("render")
    if r is not None:
        for k, (lo, hi, integer) in RENDER_RANGES.items():
            if r.has(k):
                render[k] = r.number(k, lo=lo, hi=hi, integer=integer)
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
    object_tables = top.tables("objects")
    objects = [_object(i, t, names, base_dir, materials) for i, t in enumerate(object_tables)]
    by_name = {o.name: i for i, o in enumerate(objects)}
    for t, light in zip(light_tables, lights):
        if light.kind == "area":
            if light.object not in by_name:
                t.fail(f"no object named '{light.object}'", "object")
            light.object_index = by_name[light.object]
            light.intensity = materials[objects[light.object_index].material].emission
            if not np.any(light.intensity > 0):
                t.fail(f"object '{light.object}' is not emissive (its material has no emission)", "object")
            o = objects[light.object_index]
            tri = o.vertices[o.faces]
            if not np.any(np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1) > 0):
                t.fail(f"object '{light.object}' has zero area: an area light needs a surface to sample", "object")
    if not objects:
        top.fail("the scene has no objects", "objects")
    n_tri = sum(len(o.faces) for o in objects)
    msg = limits.triangles_message("objects", f"{len(objects)} objects", n_tri)
    if msg:
        top.fail(msg.split(": ", 1)[1], "objects")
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
    for t, o in zip(object_tables, objects):
        m = materials[o.material]
        if max(m.kd_tex, m.ks_tex, m.kr_tex, m.bump_tex, m.normal_tex) >= 0 and o.uvs is None:
            t.fail(f"material '{m.name}' has a texture but this {o.kind} has no texture coordinates", "material")
    return Scene(source, camera, materials, lights, objects, ambient, background, render, effects, environment,
                 textures, unit, warnings)


def _environment(t: Table, base_dir: str | None) -> np.ndarray:
    """A lat-long environment image as linear radiance (H, W, 3): .npy, .hdr (Radiance RGBE, run-length
    encoded or flat) or other images (sRGB-decoded, 16-bit PNGs at 16 bits: ``image_files.read_image``)."""
    name = t.string("environment")
    path = name if os.path.isabs(name) or base_dir is None else os.path.join(base_dir, name)
    if not os.path.isfile(path):
        t.fail(f"no such file '{path}'", "environment")
    ext = os.path.splitext(path)[1].lower()
    if ext not in (".npy", ".hdr"):
        try:
            with warnings.catch_warnings():   # over Pillow's guard: our message below says so
                warnings.simplefilter("ignore", Image.DecompressionBombWarning)
                with Image.open(path) as im:
                    size = im.size
        except Exception as e:  # noqa: BLE001 - a broken file is one line for the user
            t.fail(f"cannot read '{path}': {type(e).__name__}: {e}".splitlines()[0], "environment")
        msg = limits.image_pixels_message(t.key("environment"), *size)
        if msg:
            t.fail(msg.split(": ", 1)[1], "environment")
    try:
        if ext == ".npy":
            img = np.load(path).astype(np.float64)
        elif ext == ".hdr":
            img = read_rgbe(path).astype(np.float64)
        else:
            c = read_image(path)
            img = srgb_decode(c)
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
    if t.has("frustum"):
        camera_lens.frustum(t, cam)
    else:
        if kind == "perspective":
            cam.fov_deg = t.number("fov", 40.0, lo=0, hi=179, lo_open=True)
        else:
            cam.view_height = t.number("view_height", 2.0, lo=0, lo_open=True)
        camera_lens.clip_shift_aspect(t, cam)
    forward = cam.look_at - cam.position
    if np.linalg.norm(forward) == 0:
        t.fail("look_at equals position", "look_at")
    if np.linalg.norm(np.cross(forward, cam.up)) <= 1e-9 * np.linalg.norm(forward) * np.linalg.norm(cam.up):
        t.fail("up is parallel to the viewing direction", "up")
    cam.fps, cam.keys = camera_path.parse_keys(t, cam)
    t.finish()
    return cam


def _material(name: str, t: Table, base_dir: str | None = None, textures: list | None = None) -> Material:
    tex = {}
    for key in ("kd_texture", "ks_texture", "kr_texture", "bump_texture", "normal_texture"):
        if t.has(key) and isinstance(t.data[key], Texture):  # read by an importer (raytrace.scene.imported)
            textures.append(t.raw(key))
            tex[key] = len(textures) - 1
        elif t.has(key):
            textures.append(load_texture(t, key, base_dir, srgb=key in ("kd_texture", "ks_texture", "kr_texture")))
            tex[key] = len(textures) - 1
    if "bump_texture" in tex and "normal_texture" in tex:
        t.fail("use either bump_texture or normal_texture, not both", "normal_texture")
    bump_scale = t.number("bump_scale", 1.0, lo=-1e6, hi=1e6) if "bump_texture" in tex else 1.0
    disp = load_texture(t, "displacement_texture", base_dir, srgb=False) if t.has("displacement_texture") else None
    if t.has("texture_filter"):
        texture_filter = t.string("texture_filter", choices=tuple(FILTERS))
        for key in ("kd_texture", "ks_texture", "kr_texture", "bump_texture", "normal_texture"):
            if key in tex:
                set_filter(textures[tex[key]], texture_filter)
    for key in ("texture_wrap", "texture_scale", "texture_offset", "texture_rotation", "checker_squares",
                "checker_colors", "texture_filter"):
        if t.has(key) and not tex and (disp is None or key == "texture_filter"):
            t.fail("only meaningful with a texture (kd_texture, ks_texture, kr_texture, ...)", key)
    for key in ("displacement_scale", "displacement_resolution"):
        if t.has(key) and disp is None:
            t.fail("only meaningful with displacement_texture", key)
    kd = t.colour("kd", 1.0 if "kd_texture" in tex else 0.0)
    ks = t.colour("ks", 1.0 if "ks_texture" in tex else 0.0)
    m = Material(name, ka=t.colour("ka", kd), kd=kd, ks=ks,
                 shininess=t.number("shininess", 32.0, lo=0, hi=1e6),
                 kr=t.colour("kr", 1.0 if "kr_texture" in tex else 0.0),
                 kt=t.colour("kt", 0.0), ior=t.number("ior", 1.5, lo=0, hi=10, lo_open=True),
                 emission=t.colour("emission", 0.0, hi=math.inf),
                 kd_tex=tex.get("kd_texture", -1), ks_tex=tex.get("ks_texture", -1), kr_tex=tex.get("kr_texture", -1),
                 ka_follows_kd=not t.has("ka"),
                 bump_tex=tex.get("bump_texture", -1), normal_tex=tex.get("normal_texture", -1), bump_scale=bump_scale)
    if disp is not None:
        m.displacement = disp
        m.displacement_scale = t.number("displacement_scale", 1.0, lo=-limits.MAX_COORDINATE, hi=limits.MAX_COORDINATE)
        m.displacement_resolution = t.number("displacement_resolution", 8, lo=1, hi=1 << 15, integer=True)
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


def _displaced(t: Table, m: Material, kind: str, vertices, faces, normals, uvs, colors, baked: bool):
    """The object's geometry (and per-vertex colours) moved by its material's displacement map
    (raytrace.scene.displacement)."""
    if uvs is None:
        t.fail(f"material '{m.name}' has a displacement_texture but this {kind} has no texture coordinates",
               "material")
    if baked:
        t.fail(f"material '{m.name}' has a displacement_texture: a baked mesh cannot be displaced", "material")
    n = m.displacement_resolution
    msg = limits.triangles_message(t.key("material"), f"material '{m.name}': displacement_resolution {n}: "
                                   f"{len(faces)} triangles × {n}²", len(faces) * n * n)
    if msg:
        t.fail(msg.split(": ", 1)[1], "material")
    return displacement.displace(vertices, faces, normals, uvs, m.displacement, m.displacement_scale, n, colors)


def _object(i: int, t: Table, materials: dict, base_dir: str | None, material_list: list) -> Object:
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
    cull = t.boolean("cull_backfaces", False)
    if baked and not (kind == "mesh" and t.has("file")):
        t.fail("baked = true needs a mesh file written by 'radiosity bake'", "baked")
    extras = {}
    vertices, faces, normals, uvs = shapes.build_geometry(t, kind, base_dir, extras)
    colors, per_face = vertex_colors.object_colors(t, kind, extras.get("mesh"), len(vertices), len(faces), baked)
    if per_face:
        vertices, faces, normals, uvs, colors = vertex_colors.split_faces(vertices, faces, normals, uvs, colors)
    emission = shapes.baked_radiance(t, base_dir, len(vertices)) if baked else None
    if material_list[materials[mat]].displacement is not None:
        vertices, faces, normals, uvs, colors = _displaced(t, material_list[materials[mat]], kind, vertices, faces,
                                                           normals, uvs, colors, baked)
    m = transforms.transform_matrix(t)
    lin = m[:3, :3]
    with np.errstate(all="ignore"):
        det = np.linalg.det(lin) if np.all(np.isfinite(m)) else np.nan
        cond = np.linalg.cond(lin) if np.isfinite(det) and det != 0 else np.inf
    if not np.isfinite(det) or det == 0 or not cond < 1e15:
        t.fail("the transforms are singular (they flatten the object or overflow)", "transforms")
    with np.errstate(all="ignore"):
        vertices, faces, normals = transforms.apply_transform(m, vertices, faces, normals)
    if not np.all(np.abs(vertices) <= limits.MAX_COORDINATE):
        t.fail(f"the transforms give vertices that are not finite or beyond ±{limits.MAX_COORDINATE:g}", "transforms")
    if not np.all(np.isfinite(normals)):
        t.fail("the transforms give non-finite normals", "transforms")
    t.finish()
    obj = Object(name, kind, vertices, faces, normals, materials[mat], smooth, emission, uvs, shading)
    obj.cull_backfaces = cull
    obj.colors = colors
    return obj
