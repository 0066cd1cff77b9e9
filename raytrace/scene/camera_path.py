"""Camera paths: ``[[camera.keys]]`` in a scene, and the camera at a time along them.

A scene's ``[camera]`` table may hold ``fps`` (frames per second, default 24: frame i is at time
i / fps seconds) and an array of keys, each with ``time`` (seconds, strictly increasing),
``position`` and ``look_at`` (default: the camera's own) and ``fov`` (default: the camera's)::

    [camera]
    position = [0, 1, 5]
    look_at = [0, 1, 0]
    fps = 24
    [[camera.keys]]
    time = 0.0
    position = [-2, 1, 5]
    [[camera.keys]]
    time = 5.0
    position = [2, 1, 5]
    fov = 30

Between keys, ``position`` and ``look_at`` follow a uniform Catmull-Rom spline through the keys
(the end keys repeated, so the path passes through every key and stops at the ends) and ``fov``
is linear; before the first key and after the last the camera stays there. ``up`` and the
projection are the camera's. A camera without keys is the same at every time.
"""
from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class CameraKey:
    time: float
    position: np.ndarray
    look_at: np.ndarray
    fov_deg: float


def parse_keys(t, cam) -> tuple[float, tuple[CameraKey, ...]]:
    """(fps, keys) read from the ``[camera]`` :class:`raytrace.scene.schema.Table` ``t`` of camera ``cam``."""
    fps = t.number("fps", 24.0, lo=0, hi=1e6, lo_open=True)
    keys = []
    for k in t.tables("keys"):
        key = CameraKey(k.number("time", required=True),
                        k.vector("position", default=cam.position), k.vector("look_at", default=cam.look_at),
                        k.number("fov", cam.fov_deg, lo=0, hi=179, lo_open=True))
        if np.linalg.norm(key.look_at - key.position) == 0:
            k.fail("look_at equals position", "look_at")
        if keys and not key.time > keys[-1].time:
            k.fail("key times must increase", "time")
        k.finish()
        keys.append(key)
    return fps, tuple(keys)


def _catmull_rom(p0, p1, p2, p3, u):
    u2, u3 = u * u, u * u * u
    return 0.5 * ((2 * p1) + (-p0 + p2) * u + (2 * p0 - 5 * p1 + 4 * p2 - p3) * u2 + (-p0 + 3 * p1 - 3 * p2 + p3) * u3)


def camera_at(cam, time: float):
    """The :class:`raytrace.scene.model.Camera` ``cam`` at ``time`` seconds along its keys."""
    keys = getattr(cam, "keys", ())
    if not keys:
        return cam
    times = [k.time for k in keys]
    if time <= times[0] or len(keys) == 1:
        k = keys[0]
        return dataclasses.replace(cam, position=k.position, look_at=k.look_at, fov_deg=k.fov_deg)
    if time >= times[-1]:
        k = keys[-1]
        return dataclasses.replace(cam, position=k.position, look_at=k.look_at, fov_deg=k.fov_deg)
    i = int(np.searchsorted(times, time, side="right")) - 1
    a, b = keys[i], keys[i + 1]
    u = (time - a.time) / (b.time - a.time)
    k0, k3 = keys[max(i - 1, 0)], keys[min(i + 2, len(keys) - 1)]
    pos = _catmull_rom(k0.position, a.position, b.position, k3.position, u)
    look = _catmull_rom(k0.look_at, a.look_at, b.look_at, k3.look_at, u)
    fov = (1 - u) * a.fov_deg + u * b.fov_deg
    return dataclasses.replace(cam, position=np.asarray(pos, float), look_at=np.asarray(look, float), fov_deg=float(fov))
