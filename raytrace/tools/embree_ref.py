"""The reference intersector: Embree (through ``embreex``) on the same triangles.

Used by ``raytrace verify``, the tests and the benchmarks. Embree's barycentrics use the same
convention as ours ((1 − u − v)·v0 + u·v1 + v·v2).

One embreex ``run`` call casts its rays one after another on the calling thread
(``rtcIntersect1`` / ``rtcOccluded1``) and releases the GIL while it does, so :meth:`run_threads`
spreads a batch over several Python threads to give Embree as many cores as our queries get.
"""
from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
from embreex import rtcore_scene as rtcs
from embreex.mesh_construction import TriangleMesh


class EmbreeReference:
    """Closest-hit queries on a (T, 3, 3) triangle array, in the re-centred frame we give it."""

    def __init__(self, triangles: np.ndarray):
        self.scene = rtcs.EmbreeScene()
        self.mesh = TriangleMesh(self.scene, np.ascontiguousarray(triangles, dtype=np.float32))
        self._pool: ThreadPoolExecutor | None = None

    def run_threads(self, origins: np.ndarray, directions: np.ndarray, query: str = "INTERSECT",
                    threads: int = 1) -> list:
        """One embreex ``run`` per chunk of the float32 rays, from ``threads`` threads.

        The rays are cut into 8 chunks per thread (contiguous slices, not copies), which the threads
        take in turn, so they finish together as our work queue's do. Returns the chunks' results
        in ray order, each what ``run`` gives (``output=1``'s dict for ``INTERSECT``, the hit array
        for ``OCCLUDED``); they are not joined, so only the queries are timed.
        """
        n = len(origins)
        if threads <= 1:
            return [self._run(origins, directions, query)]
        if not self.scene.is_committed:  # embreex commits the scene on its first query: not from every thread
            self._run(origins[:1], directions[:1], query)
        if self._pool is None or self._pool._max_workers != threads:
            self._pool = ThreadPoolExecutor(max_workers=threads, thread_name_prefix="embree-ref")
        step = max(1, -(-n // (8 * threads)))
        cuts = range(0, n, step)
        return list(self._pool.map(lambda a: self._run(origins[a:a + step], directions[a:a + step], query), cuts))

    def _run(self, origins, directions, query):
        if query == "INTERSECT":
            return self.scene.run(origins, directions, output=1)
        return self.scene.run(origins, directions, query=query)

    def closest(self, origins: np.ndarray, directions: np.ndarray) -> dict:
        """t (inf on a miss), triangle (-1), barycentric (n, 2) for unit directions."""
        res = self.scene.run(np.ascontiguousarray(origins, np.float32),
                             np.ascontiguousarray(directions, np.float32), output=1)
        tri = np.asarray(res["primID"], dtype=np.int64)
        hit = tri >= 0
        t = np.where(hit, res["tfar"], np.inf).astype(np.float32)
        return {"t": t, "triangle": np.where(hit, tri, -1), "barycentric": np.stack([res["u"], res["v"]], axis=1)}
