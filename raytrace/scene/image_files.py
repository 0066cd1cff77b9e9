"""Reading image files that are not textures: Radiance RGBE (``.hdr``) environment maps."""
from __future__ import annotations

import numpy as np


def read_rgbe(path: str) -> np.ndarray:
    """Read back what :func:`write_rgbe` writes (flat scanlines only)."""
    with open(path, "rb") as fh:
        data = fh.read()
    head, _, rest = data.partition(b"\n\n")
    dims, _, pixels = rest.partition(b"\n")
    _, h, _, w = dims.split()
    h, w = int(h), int(w)
    rgbe = np.frombuffer(pixels, np.uint8)[: h * w * 4].reshape(h, w, 4).astype(np.float64)
    f = np.where(rgbe[..., 3] > 0, np.ldexp(1.0, (rgbe[..., 3] - 136).astype(int)), 0.0)
    return (rgbe[..., :3] * f[..., None]).astype(np.float32)
