"""The reference intersector: Embree (through ``embreex``) on the same triangles.

Used by ``raytrace verify``, the tests and the benchmarks. Embree's barycentrics use the same
convention as ours ((1 − u − v)·v0 + u·v1 + v·v2).
"""
from __future__ import annotations

import numpy as np
from embreex import rtcore_scene as rtcs
from embreex.mesh_construction import TriangleMesh


class EmbreeReference:
    """Closest-hit queries on a (T, 3, 3) triangle array, in the re-centred frame we give it."""

    def __init__(self, triangles: np.ndarray):
        self.scene = rtcs.EmbreeScene()
        self.mesh = TriangleMesh(self.scene, np.ascontiguousarray(triangles, dtype=np.float32))

    def closest(self, origins: np.ndarray, directions: np.ndarray) -> dict:
        """t (inf on a miss), triangle (-1), barycentric (n, 2) for unit directions."""
        res = self.scene.run(np.ascontiguousarray(origins, np.float32),
                             np.ascontiguousarray(directions, np.float32), output=1)
        tri = np.asarray(res["primID"], dtype=np.int64)
        hit = tri >= 0
        t = np.where(hit, res["tfar"], np.inf).astype(np.float32)
        return {"t": t, "triangle": np.where(hit, tri, -1), "barycentric": np.stack([res["u"], res["v"]], axis=1)}
