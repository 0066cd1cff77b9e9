"""The scene model: plain data (materials, lights, camera, objects, the scene), validated once at
load by :mod:`raytrace.scene.loading`, and the shipped scenes' paths.
"""
from __future__ import annotations

import copy
import os
from dataclasses import dataclass, field
from importlib import resources

import numpy as np


#: ``Object.bake`` as the kernels see it: what a radiosity bake's per-vertex radiance holds
BAKE_NONE = 0
BAKE_ALL = 1        # all light (emission and every bounce): drawn as it is
BAKE_INDIRECT = 2   # emission + indirect light: area lights add the direct light per pixel
BAKE_REFLECTED = 3  # indirect reflected light ρ·F·(B − E)/π, for final-gather rays: emission,
                    # direct light and the gather's first bounce per pixel (``Effects.final_gather``)
#: ``Object.bake`` → its code
BAKE_CODES = {"all": BAKE_ALL, "indirect": BAKE_INDIRECT, "reflected": BAKE_REFLECTED}


DEFAULT_RENDER = {"width": 512, "height": 512, "spp": 4, "max_depth": 5, "exposure": 0.0, "gather": 16}
#: the range of each ``[render]`` key, (lo, hi, integer); the same for the render's keywords and flags
RENDER_RANGES = {"width": (1, 1 << 15, True), "height": (1, 1 << 15, True), "spp": (1, 1 << 15, True),
                 "max_depth": (0, 1 << 15, True), "gather": (0, 1 << 15, True), "cutoff": (0.0, 1.0, False),
                 "exposure": (-64.0, 64.0, False)}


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
    kr_tex: int = -1       # reflectance (mirror coating) texture
    bump_tex: int = -1     # height map (red channel, 0..1 as stored)
    normal_tex: int = -1   # tangent-space normal map (RGB = (n + 1)/2 as stored)
    bump_scale: float = 1.0
    #: a height map (raytrace.scene.textures.Texture) that moves the surface of every object with
    #: this material along its normals at load (raytrace.scene.displacement); host only
    displacement: object | None = None
    displacement_scale: float = 1.0       # scene units per unit of height
    displacement_resolution: int = 8      # every triangle cut into n² before it is displaced
    #: ``ka`` was not given: the ambient term uses the diffuse colour at the hit (textures and
    #: vertex colours applied), not the untextured ``ka`` (= ``kd``)
    ka_follows_kd: bool = False


@dataclass
class Light:
    """A light. ``intensity`` is RGB: a radiant intensity I [W/sr] for point and spot lights
    (``falloff`` ``inverse_square``: irradiance I·cos θ/d²), an irradiance for ``falloff = "none"``
    and directional lights; a diffuse surface sends k_d/π × the irradiance (docs/scene-format.md
    "Units of light").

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
    near: float = 0.0           # clip distances along the view axis: nothing nearer or farther is seen
    far: float = float("inf")
    shift: np.ndarray = field(default_factory=lambda: np.zeros(2))  # lens shift, fractions of the view's width, height
    aspect: float = 0.0         # the view's width / height (0: the image's)
    fps: float = 24.0           # frame i of an animation is at time i / fps (raytrace.scene.camera_path)
    keys: tuple = ()            # camera_path.CameraKey path, increasing times; () = a still camera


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
    #: camera, reflected and refracted rays pass through the back faces (seen against the
    #: winding's normal); shadow and final-gather rays still meet them
    cull_backfaces: bool = False
    colors: np.ndarray | None = None   # (V, 3) linear per-vertex colours multiplying k_d (vertex_colors)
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
    unit: str = ""        # the length unit ("m", "mm", …; "" when the scene does not say)
    warnings: list = field(default_factory=list)  # one-line notes of the load (unmapped features, defaults)
    cameras: list = field(default_factory=list)   # (name, Camera) of every camera in an imported file
    nodes: object = None  # a glTF file's node hierarchy (raytrace.scene.node_tree.NodeTree), for its bake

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

    def vertex_colors(self) -> np.ndarray:
        """(V, 3) per-vertex colours multiplying k_d (ones where an object has none), aligned with flat()[0]."""
        return np.concatenate([o.colors if getattr(o, "colors", None) is not None else np.ones((len(o.vertices), 3))
                               for o in self.objects])

    @property
    def has_vertex_colors(self) -> bool:
        return any(getattr(o, "colors", None) is not None for o in self.objects)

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
