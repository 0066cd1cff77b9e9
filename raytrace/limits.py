"""The budgets every large allocation is checked against before it is made, in one place.

Going over one is a one-line error naming the key and the estimate, e.g.
``objects[6].rings: 100000 rings × 64 segments = 25.6 M triangles, about 24.4 GiB; the limit on
this machine is 11.8 GiB (1/2 of its 23.5 GiB)``: a scene, an image or a solve that cannot
fit is refused at once instead of swapping, being killed by the kernel, or running for days.

The memory limits are a share (``MEMORY_SHARE``) of the memory of the machine (the smaller of
its physical memory and the cgroup limit of the process), or of the GPU's for buffers made on a
CUDA device; the per-item costs below are what the code allocates per triangle, pixel, ray-stack
slot, texel, patch and sample, measured on the shipped scenes and rounded up. The environment
variable ``WARPLIGHT_MEMORY_GIB`` overrides the machine's memory (for tests and shared hosts).
docs/robustness.md ("Limits") lists them.
"""
from __future__ import annotations

import os

import numpy as np

#: The share of the machine's memory that one scene, image or solve may take.
MEMORY_SHARE = 0.5

#: Bytes per triangle of a loaded and rendered scene: the object's float64 vertices, normals and
#: UVs and int64 faces (also during tessellation, by trimesh), the flattened copies, the BVH and its
#: device copy. Measured: peak RSS 254 bytes a triangle after load_scene, 992 after the BVH build
#: (a uv_sphere of 1.28 M triangles, CPU).
BYTES_PER_TRIANGLE = 1024

#: Bytes per triangle of a mesh file, to estimate its triangles from its size before it is read
#: (binary STL: 50; binary PLY: about 25; OBJ and ASCII formats: 40 and more).
BYTES_PER_FILE_TRIANGLE = 32

#: Bytes per pixel of a render: the accumulated image, the per-kind ray counts, the host copy and
#: the written file.
BYTES_PER_PIXEL = 64

#: Bytes per ray-stack slot (origin, direction, weight: 3 × vec3; depth, kind: 2 × int32); every
#: pixel of a chunk (the whole image on a GPU) has max_depth + 2 of them.
BYTES_PER_STACK_SLOT = 44

#: The deepest ray tree a render may ask for (``max_depth``; also the cap of ``[render]`` in a
#: scene file): past it the planned depth is the cut-off's anyway, or the render never ends.
MAX_DEPTH = 1 << 15

#: Bytes per texel of a texture or environment image: Pillow's decoded RGB, then float64 linear
#: RGB, then the float32 device copy.
BYTES_PER_TEXEL = 39

#: Pillow's decompression-bomb guard stays on (``PIL.Image.MAX_IMAGE_PIXELS``, 89.5 M pixels):
#: no image beyond it is decoded, whatever the memory.
MAX_IMAGE_PIXELS = 89_478_485

#: Bytes per radiosity patch beside the form factors: corners, normals, areas, emission, the
#: solution vectors, the sample points of a few samples and the clustered operator's share.
BYTES_PER_PATCH = 2048

#: Bytes per form-factor sample point (float64 point + float64 weight, per patch).
BYTES_PER_SAMPLE = 32

#: The largest coordinate (scene units) after transforms, and the largest light intensity,
#: emission or ambient: the kernels square distances in float32, so coordinates are kept below
#: √(float32 max) ≈ 1.8e19 with room to spare; any value that reaches a kernel is finite in float32.
MAX_COORDINATE = 1e18
FLOAT32_MAX = float(np.finfo(np.float32).max)

#: The largest integer a scene may hold (counts and sizes are int64 in numpy and int32 in kernels).
MAX_INTEGER = 2 ** 31 - 1


class LimitError(ValueError):
    """A request beyond a budget of this machine (one line: the key, the estimate, the limit)."""


def _cgroup_bytes() -> int | None:
    for path in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            with open(path) as fh:
                v = fh.read().strip()
        except OSError:
            continue
        if v.isdigit() and int(v) < 1 << 60:
            return int(v)
    return None


def machine_memory() -> int:
    """The host memory this process may use, in bytes."""
    env = os.environ.get("WARPLIGHT_MEMORY_GIB")
    if env:
        return int(float(env) * 2 ** 30)
    try:
        phys = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):  # pragma: no cover - non-POSIX
        phys = 8 * 2 ** 30
    cg = _cgroup_bytes()
    return min(phys, cg) if cg else phys


def device_memory(device: str | None) -> int:
    """The memory of ``device`` ("cpu", "cuda:0", None = host), in bytes."""
    if device and str(device).startswith("cuda") and not os.environ.get("WARPLIGHT_MEMORY_GIB"):
        try:
            import warp as wp
            return int(wp.get_device(device).total_memory)
        except Exception:  # noqa: BLE001 - no CUDA: fall back on the host's
            pass
    return machine_memory()


def memory_limit(device: str | None = None) -> int:
    return int(MEMORY_SHARE * device_memory(device))


def gib(n: float) -> str:
    """Bytes in MiB, GiB or TiB."""
    if n >= 2 ** 40:
        return f"{n / 2 ** 40:.3g} TiB"
    return f"{n / 2 ** 30:.1f} GiB" if n >= 2 ** 27 else f"{n / 2 ** 20:.1f} MiB"


def count(n: float) -> str:
    """12800000 → '12.8 M'."""
    for unit, s in ((1e12, " T"), (1e9, " G"), (1e6, " M"), (1e3, " k")):
        if n >= unit:
            return f"{n / unit:.3g}{s}"
    return f"{n:g}"


def limit_text(device: str | None = None) -> str:
    share = int(round(1 / MEMORY_SHARE))
    where = "GPU" if device and str(device).startswith("cuda") else "machine"
    return (f"the limit on this {where} is {gib(memory_limit(device))} "
            f"(1/{share} of its {gib(device_memory(device))})")


def check_memory(need: float, what: str, device: str | None = None) -> None:
    """Raise :class:`LimitError` "``what``, about N GiB; the limit on this machine is …" when
    ``need`` bytes exceed the budget. ``what`` names the key and the count."""
    if need > memory_limit(device):
        raise LimitError(f"{what}, about {gib(need)}; {limit_text(device)}")


def triangles_message(key: str, detail: str, triangles: float) -> str | None:
    """The one-line reason ``triangles`` (from ``detail``, e.g. "100000 rings × 64 segments") are too
    many for this machine, or None."""
    need = triangles * BYTES_PER_TRIANGLE
    if need > memory_limit():
        return f"{key}: {detail} = {count(triangles)} triangles, about {gib(need)}; {limit_text()}"
    return None


def image_pixels_message(key: str, width: int, height: int) -> str | None:
    """Why a texture or environment image of width × height pixels is refused, or None."""
    px = width * height
    need = px * BYTES_PER_TEXEL
    if px > MAX_IMAGE_PIXELS:
        return (f"{key}: {width} × {height} = {count(px)} pixels, about {gib(need)} decoded; the limit is "
                f"{count(MAX_IMAGE_PIXELS)} pixels (Pillow's decompression-bomb guard)")
    if need > memory_limit():
        return f"{key}: {width} × {height} = {count(px)} pixels, about {gib(need)} decoded; {limit_text()}"
    return None


def check_render(width: int, height: int, max_depth: int, stack_rows: int, device: str | None = None,
                 planned_depth: int | None = None) -> None:
    """The image and ray-stack budgets of a render: ``max_depth`` (as asked) at most ``MAX_DEPTH``;
    the stack holds ``planned_depth`` (the depth the effect plan sizes the kernel for, default
    ``max_depth``) + 2 slots for each of ``stack_rows`` pixels (those that hold a ray stack at
    once: a chunk per worker on the CPU, the whole image on a GPU)."""
    if max_depth > MAX_DEPTH:
        raise LimitError(f"max_depth: {max_depth} is above the limit of {MAX_DEPTH} bounces")
    px = width * height
    check_memory(px * BYTES_PER_PIXEL, f"width × height: {width} × {height} = {count(px)} pixels", device)
    depth = max_depth if planned_depth is None else planned_depth
    slots = stack_rows * (depth + 2)
    check_memory(slots * BYTES_PER_STACK_SLOT,
                 f"max_depth: {depth} + 2 ray-stack slots × {count(stack_rows)} pixels in flight = "
                 f"{count(slots)} slots", device)


def estimate_patches(total_area: float, n_triangles: int, max_patch_area: float) -> float:
    """About how many patches cutting triangles of ``total_area`` to at most ``max_patch_area``
    gives (every triangle is at least one patch)."""
    return n_triangles + (total_area / max_patch_area if max_patch_area > 0 else float("inf"))


def check_radiosity(patches: float, samples: int, dense: bool = False, device: str | None = None) -> None:
    """The radiosity budgets, for ``radiosity.pipeline`` to call before it cuts patches and computes
    form factors: the patch count (``--max-patch-area``; use :func:`estimate_patches` before
    cutting), the form-factor sample points (``--samples`` per patch) and, for a dense matrix,
    its patches² float64 entries."""
    if not np.isfinite(patches):
        raise LimitError("max_patch_area: must be > 0")
    check_memory(patches * BYTES_PER_PATCH, f"max_patch_area: about {count(patches)} patches", device)
    check_memory(patches * samples * BYTES_PER_SAMPLE,
                 f"samples: {samples} × {count(patches)} patches = {count(patches * samples)} sample points", device)
    if dense:
        check_memory(patches * patches * 8, f"max_patch_area: a dense form-factor matrix of {count(patches)}² entries",
                     device)


def scene_patch_estimate(scene, max_patch_area: float | None, objects=None) -> float:
    """:func:`estimate_patches` for the objects (indices; default all) of a loaded scene.
    ``max_patch_area`` None is the default of ``radiosity.patches.default_max_area``,
    (diag / 16)² / 2 of the whole scene."""
    objs = [scene.objects[i] for i in objects] if objects is not None else scene.objects
    if max_patch_area is None:
        v = np.concatenate([o.vertices for o in scene.objects])
        diag = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))
        max_patch_area = (diag / 16.0) ** 2 / 2.0 if diag > 0 else float("inf")
    area, n = 0.0, 0
    for o in objs:
        t = o.vertices[o.faces]
        area += float(0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1).sum())
        n += len(o.faces)
    return estimate_patches(area, n, max_patch_area) if max_patch_area != float("inf") else float(n)
