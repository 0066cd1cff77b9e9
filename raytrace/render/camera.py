"""Cameras: the host-side set-up and the Warp function that makes a ray through a film point.

Image conventions: pixel (0, 0) is the top-left; x grows right, y grows down; a film point
(x, y) in pixels (continuous) maps to NDC sx = 2x/W − 1, sy = 1 − 2y/H. The camera frame is
right-handed: right = forward × up, so with the Cornell camera (looking +z, up +y) world +x is
on the image's left.

* perspective: direction = forward + sx·tan(fov/2)·aspect·right + sy·tan(fov/2)·up (``fov`` vertical)
* orthographic: origin = position + sx·(h/2)·aspect·right + sy·(h/2)·up, direction = forward,
  with h the ``view_height``.

``aspect`` is the camera's (``[camera] aspect``) or else the image's width / height. A lens
``shift`` (s_x, s_y) moves the view window by s_x of its width right and s_y of its height up
(sx += 2·s_x, sy += 2·s_y): the picture moves s_x·W pixels left and s_y·H pixels down, its
perspective unchanged. The clip distances ``near`` and ``far`` are depths along ``forward``: a
camera ray starts at depth near (t = near / (d·forward)) and ends at depth far.
"""
import numpy as np
import warp as wp

from raytrace import numerics

CAMERA_PERSPECTIVE = 0
CAMERA_ORTHOGRAPHIC = 1


@wp.struct
class CameraParams:
    kind: int
    origin: wp.vec3      # re-centred world space
    forward: wp.vec3
    right: wp.vec3
    up: wp.vec3
    half_height: float   # tan(fov/2) for perspective, view_height/2 for orthographic
    aspect: float        # the view's width / height
    shift: wp.vec2       # lens shift, fractions of the view's width and height
    near: float          # clip depths along forward (far = numerics.INF_DISTANCE: none)
    far: float
    width: int
    height: int
    crop_x0: int         # the pixels rendered: the crop [x0, x0 + crop_width) × [y0, y0 + crop_height)
    crop_y0: int
    crop_width: int
    crop_height: int


def camera_basis(cam) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(forward, right, up) unit vectors of a :class:`raytrace.scene.model.Camera`: the frame the
    kernel's ``camera_ray`` spans the film in (host code that aims rays as the camera does uses it)."""
    f = cam.look_at - cam.position
    f = f / np.linalg.norm(f)
    r = np.cross(f, cam.up)
    r /= np.linalg.norm(r)
    return f, r, np.cross(r, f)


def camera_params(cam, width: int, height: int, center: np.ndarray, crop=None) -> CameraParams:
    """Build the kernel struct from a :class:`raytrace.scene.model.Camera` and the scene's centre;
    ``crop`` (x0, y0, x1, y1), x1 and y1 exclusive, is the part of the image rendered (default: all)."""
    x0, y0, x1, y1 = (0, 0, width, height) if crop is None else (int(c) for c in crop)
    f, r, u = camera_basis(cam)
    p = CameraParams()
    p.kind = CAMERA_PERSPECTIVE if cam.kind == "perspective" else CAMERA_ORTHOGRAPHIC
    p.origin = wp.vec3(*(cam.position - center).astype(np.float32))
    p.forward, p.right, p.up = wp.vec3(*f), wp.vec3(*r), wp.vec3(*u)
    p.half_height = float(np.tan(np.radians(cam.fov_deg) / 2) if cam.kind == "perspective" else cam.view_height / 2)
    p.aspect = float(cam.aspect) if cam.aspect > 0 else width / height
    p.shift = wp.vec2(*np.asarray(cam.shift, np.float32))
    p.near = float(cam.near)
    p.far = float(min(cam.far, numerics.INF_DISTANCE))
    p.width, p.height = width, height
    p.crop_x0, p.crop_y0, p.crop_width, p.crop_height = x0, y0, x1 - x0, y1 - y0
    return p


def camera_cone(cam, height: int, spp: int) -> tuple[float, float]:
    """(width at the camera, spread angle) of a camera ray's cone: a sample's share of a pixel,
    the pixel's height over √spp (perspective: its angle at the image centre; orthographic: its
    size in scene units)."""
    view = 2 * np.tan(np.radians(cam.fov_deg) / 2) if cam.kind == "perspective" else cam.view_height
    per_sample = view / height / np.sqrt(spp)
    return (0.0, float(per_sample)) if cam.kind == "perspective" else (float(per_sample), 0.0)


@wp.func
def camera_ray(cam: CameraParams, x: float, y: float):
    """(origin, unit direction) of the ray through film point (x, y) in pixels."""
    sx = (2.0 * x / float(cam.width) - 1.0 + 2.0 * cam.shift[0]) * cam.half_height * cam.aspect
    sy = (1.0 - 2.0 * y / float(cam.height) + 2.0 * cam.shift[1]) * cam.half_height
    if cam.kind == CAMERA_ORTHOGRAPHIC:
        return cam.origin + sx * cam.right + sy * cam.up, cam.forward
    return cam.origin, wp.normalize(cam.forward + sx * cam.right + sy * cam.up)


@wp.func
def camera_clip(cam: CameraParams, o: wp.vec3, d: wp.vec3):
    """The camera ray o + t·d clipped to depths [near, far]: (its start, the distance it may
    travel from there; ``numerics.INF_DISTANCE`` without a far plane)."""
    depth_per_t = wp.dot(d, cam.forward)
    start = o
    t0 = float(0.0)
    if cam.near > 0.0:
        t0 = cam.near / depth_per_t
        start = o + t0 * d
    t_max = float(wp.static(numerics.INF_DISTANCE))
    if cam.far < wp.static(numerics.INF_DISTANCE):
        t_max = cam.far / depth_per_t - t0
    return start, t_max
