"""Renders on a Dask cluster: ``raytrace render --cluster local[:N] | tcp://HOST:PORT``.

Importing this module makes it the engine behind ``raytrace.render(..., cluster=...)``
(:func:`raytrace.parallel.register_engine`); it needs the optional extra ``warplight[cluster]``
(``dask[distributed]``), imported only when an engine is made.

* ``local`` / ``local:N``: a :class:`distributed.LocalCluster` of N worker processes (default: the
  cores this process may use), one thread each, started for the render and closed after it.
  The workers inherit this process's environment (PYTHONPATH included), so they import the same
  warplight.
* ``tcp://HOST:PORT``: an existing scheduler (``dask scheduler``, with ``dask worker tcp://HOST:PORT
  --nthreads 1`` on each machine; the workers need warplight installed and the scene's files are
  not needed there: the loaded scene is sent).

A render's tasks (:mod:`raytrace.render.split`: tiles, or frames, each with its camera and
settings) go to the workers with the scene scattered once to every worker and kept there, under a
digest of its content, for the engine's later renders of the same scene (the last ``KEPT``). Each
worker keeps, in its process, the scene's BVH, the compiled kernel and the device tables of each
render's settings, so it builds, compiles and uploads once, and each of its tiles after the first
pays only for its camera rays. A task whose worker dies is run again on another (the scheduler's
``allowed-failures``, default 3), and one that raises is retried ``RETRIES`` times; results are
gathered on the client, which assembles the image and writes it atomically.
"""
from __future__ import annotations

import functools
import os

from raytrace.parallel import register_engine

#: times a task that raised is run again (a worker that dies is the scheduler's business)
RETRIES = 2
#: seconds to wait for a scheduler given as tcp://HOST:PORT
CONNECT_TIMEOUT_S = 5
#: scenes an engine keeps on its workers between renders (``DaskEngine.map``'s ``key``)
KEPT = 2
#: Dask settings of a ``local`` cluster (its scheduler and workers): no statistical profiler (it
#: samples every worker thread every 10 ms), a slower event-loop tick and memory and system
#: monitors, no work stealing (the scheduler queues the tasks and hands each to the next free
#: worker). Together they spent 0.10 CPU seconds a second, idle, of a LocalCluster of 2 workers and
#: its client, 5 % of a 2-core machine; with these 0.02.
QUIET = {"distributed.worker.profile.enabled": False, "distributed.admin.tick.interval": "500ms",
         "distributed.worker.memory.monitor-interval": "1s", "distributed.admin.system-monitor.interval": "2s",
         "distributed.scheduler.work-stealing": False}


def _distributed():
    """The modules distributed and dask.config (a ValueError without the extra)."""
    try:
        import dask.config
        import distributed
    except ImportError:
        raise ValueError("--cluster needs Dask: pip install 'warplight[cluster]' (dask[distributed])") from None
    return distributed, dask.config


def parse_spec(spec: str) -> tuple[str, object]:
    """("local", N or None) or ("tcp", address) for a ``--cluster`` spec; a ValueError otherwise."""
    spec = str(spec).strip()
    if spec == "local":
        return "local", None
    if spec.startswith("local:"):
        n = spec.split(":", 1)[1]
        if not n.isdigit() or int(n) < 1:
            raise ValueError(f"--cluster {spec}: expected local:N with N ≥ 1 worker processes")
        return "local", int(n)
    if spec.startswith(("tcp://", "tls://", "inproc://")) or ("://" not in spec and ":" in spec):
        return "tcp", spec if "://" in spec else "tcp://" + spec
    raise ValueError(f"--cluster {spec}: expected local, local:N or tcp://HOST:PORT")


class DaskEngine:
    """A Dask client (and, for ``local``, its cluster) that runs a render's tasks."""

    def __init__(self, spec: str, workers: int | None = None):
        kind, arg = parse_spec(spec)
        d, config = _distributed()
        self.spec, self.cluster, self._kept = spec, None, {}
        if kind == "local":
            n = arg or workers or max(1, len(os.sched_getaffinity(0)))
            with config.set(QUIET):
                self.cluster = d.LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                              dashboard_address=":0", silence_logs=40)  # logging.ERROR
                self.client = d.Client(self.cluster)
        else:
            try:
                self.client = d.Client(arg, timeout=f"{CONNECT_TIMEOUT_S}s")
            except (OSError, TimeoutError) as e:
                raise ValueError(f"--cluster {spec}: cannot reach the scheduler ({type(e).__name__}: "
                                 f"{str(e).splitlines()[0] if str(e) else 'no answer'})") from None

    def map(self, fn, shared, items, key: str | None = None) -> list:
        """``[fn(shared, item) for item in items]`` on the workers, ``shared`` sent once to each.
        With ``key`` (a name for ``shared``'s content), ``shared`` stays on the workers for the
        engine's later maps with the same key, which send it no more (the last ``KEPT`` keys)."""
        ref = self._kept.pop(key, None) if key is not None else None
        if ref is None or ref.status != "finished":
            [ref] = self.client.scatter([shared], broadcast=True, hash=False)
        futures = self.client.map(fn, [ref] * len(items), list(items), retries=RETRIES, pure=False)
        try:
            return self.client.gather(futures)
        finally:
            del futures
            if key is None:
                self.client.cancel([ref])
            else:
                self._kept[key] = ref   # the newest last
                while len(self._kept) > KEPT:
                    self.client.cancel([self._kept.pop(next(iter(self._kept)))])

    def info(self) -> dict:
        return {"engine": "dask", "scheduler": self.client.scheduler.address,
                "workers": len(self.client.scheduler_info().get("workers", {}))}

    def worker_pids(self) -> dict:
        return self.client.run(os.getpid)

    def close(self):
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class _KillOnce:
    """Fault injection for the tests: ``engine``, except that the first task run kills its worker
    process (``os._exit``), once per ``marker`` file."""

    def __init__(self, engine, marker: str):
        self.engine, self.marker = engine, os.fspath(marker)

    def map(self, fn, shared, items, key=None):
        return self.engine.map(functools.partial(_die_once, fn, self.marker), shared, items)

    def info(self):
        return self.engine.info()

    def close(self):
        pass


def _die_once(fn, marker, shared, item):
    try:
        fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        return fn(shared, item)
    os.close(fd)
    os._exit(1)


register_engine(DaskEngine)
