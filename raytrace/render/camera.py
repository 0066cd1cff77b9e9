"""Cameras: the host-side set-up and the Warp function that makes a ray through a film point.

Image conventions: pixel (0, 0) is the top-left; x grows right, y grows down; a film point
(x, y) in pixels (continuous) maps to NDC sx = 2x/W − 1, sy = 1 − 2y/H. The camera frame is
right-handed: right = forward × up, so with the Cornell camera (looking +z, up +y) world +x is
on the image's left.

* perspective: direction = forward + sx·tan(fov/2)·aspect·right + sy·tan(fov/2)·up (``fov`` vertical)
* orthographic: origin = position + sx·(h/2)·aspect·right + sy·(h/2)·up, direction = forward,
  with h the ``view_height``.
"""
import numpy as np
import warp as wp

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
    aspect: float        # width / height
    width: int
    height: int
    crop_x0: int         # the pixels rendered: the crop [x0, x0 + crop_width) × [y0, y0 + crop_height)
    crop_y0: int
    crop_width: int
    crop_height: int


def camera_params(cam, width: int, height: int, center: np.ndarray, crop=None) -> CameraParams:
    """Build the kernel struct from a :class:`raytrace.scene.model.Camera` and the scene's centre;
    ``crop`` (x0, y0, x1, y1), x1 and y1 exclusive, is the part of the image rendered (default: all)."""
    x0, y0, x1, y1 = (0, 0, width, height) if crop is None else (int(c) for c in crop)
    f = cam.look_at - cam.position
    f = f / np.linalg.norm(f)
    r = np.cross(f, cam.up)
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    p = CameraParams()
    p.kind = CAMERA_PERSPECTIVE if cam.kind == "perspective" else CAMERA_ORTHOGRAPHIC
    p.origin = wp.vec3(*(cam.position - center).astype(np.float32))
    p.forward, p.right, p.up = wp.vec3(*f), wp.vec3(*r), wp.vec3(*u)
    p.half_height = float(np.tan(np.radians(cam.fov_deg) / 2) if cam.kind == "perspective" else cam.view_height / 2)
    p.aspect = width / height
    p.width, p.height = width, height
    p.crop_x0, p.crop_y0, p.crop_width, p.crop_height = x0, y0, x1 - x0, y1 - y0
    return p


@wp.func
def camera_ray(cam: CameraParams, x: float, y: float):
    """(origin, unit direction) of the ray through film point (x, y) in pixels."""
    sx = (2.0 * x / float(cam.width) - 1.0) * cam.half_height * cam.aspect
    sy = (1.0 - 2.0 * y / float(cam.height)) * cam.half_height
    if cam.kind == CAMERA_ORTHOGRAPHIC:
        return cam.origin + sx * cam.right + sy * cam.up, cam.forward
    return cam.origin, wp.normalize(cam.forward + sx * cam.right + sy * cam.up)
