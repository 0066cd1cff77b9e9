"""Splitting one Warp launch over the CPU's cores.

Warp's CPU launches run on one thread but release the GIL, so launching the same kernel from
several Python threads uses every core: either disjoint chunks (``launch_chunked``, which reports
progress after each) or one launch per core over a shared work queue (``launch_claimed``, for
kernels written with :mod:`raytrace.accel.work_queue`). On CUDA one launch already fills the GPU.
"""
from __future__ import annotations

import contextlib
import contextvars
import math
import os
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import warp as wp


#: the most CPU threads a call takes (``threads=``, ``--threads``, WARPLIGHT_THREADS)
MAX_THREADS = 1024

#: the ``threads=`` of the API call in progress (:func:`using_threads`), None outside one
_threads: contextvars.ContextVar[int | None] = contextvars.ContextVar("warplight_threads", default=None)


def worker_count() -> int:
    """Threads to use on the CPU: the ``threads=`` of the call in progress (``--threads``), else the
    environment variable WARPLIGHT_THREADS, else every core this process may run on."""
    n = _threads.get()
    if n is not None:
        return n
    env = os.environ.get("WARPLIGHT_THREADS")
    if env:
        try:
            return min(MAX_THREADS, max(1, int(env)))
        except ValueError:
            raise ValueError(f"WARPLIGHT_THREADS={env!r}: expected a whole number of threads") from None
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def check_threads(threads) -> int | None:
    """``threads`` as an int ≥ 1 (None stays None: the default); a ValueError otherwise."""
    if threads is None:
        return None
    if (isinstance(threads, bool) or not isinstance(threads, (int, float)) or not math.isfinite(threads)
            or int(threads) != threads or not 1 <= threads <= MAX_THREADS):
        raise ValueError(f"threads={threads!r} (--threads): must be a whole number from 1 to {MAX_THREADS}")
    return int(threads)


@contextlib.contextmanager
def using_threads(threads: int | None):
    """Within the block, :func:`worker_count` is ``threads`` (None: leave it as it is)."""
    threads = check_threads(threads)
    if threads is None:
        yield
        return
    token = _threads.set(threads)
    try:
        yield
    finally:
        _threads.reset(token)


_POOL_PREFIX = "warplight-launch"
_pool: ThreadPoolExecutor | None = None
_pool_lock = threading.Lock()


def _executor(workers: int) -> ThreadPoolExecutor | None:
    """The process's launch pool (made once: starting threads for every query cost about a
    millisecond each time); None from one of its own threads, which then launch in turn."""
    global _pool
    if threading.current_thread().name.startswith(_POOL_PREFIX):
        return None
    with _pool_lock:
        if _pool is None or _pool._max_workers != workers:
            _pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix=_POOL_PREFIX)
        return _pool


_load_lock = threading.Lock()
_load_seconds = 0.0


def load_module(module, device: str) -> float:
    """Build or load the Warp ``module`` for ``device`` now; returns the seconds it took, which
    are also added to :func:`module_load_seconds`.

    CPU launches use a block size of 1, which is part of the module's hash: load that variant, or
    the first launch would build a second one (and, from several threads, build it twice).
    """
    global _load_seconds
    t0 = time.perf_counter()
    module.load(wp.get_device(device), None if device.startswith("cuda") else 1)
    dt = time.perf_counter() - t0
    with _load_lock:
        _load_seconds += dt
    return dt


def load_kernel(kernel, device: str) -> float:
    """:func:`load_module` of ``kernel``'s module."""
    return load_module(kernel.module, device)


def module_load_seconds() -> float:
    """Seconds this process has spent in :func:`load_module` so far (compiling kernel modules, or
    loading them from Warp's cache); the difference over a call is what it spent there."""
    return _load_seconds


def chunk_size(n: int, parts: int, minimum: int, maximum: int | None = None) -> int:
    """Items per launch when ``n`` items are cut into about ``parts`` chunks: ceil(n / parts), but
    at least ``minimum`` (below that a launch costs more than its items) and at most ``maximum``
    (the per-chunk scratch a caller allocates). Results never depend on it: every item is
    independent of the others and of where the chunks start."""
    c = max(minimum, -(-n // parts))
    return c if maximum is None else min(c, maximum)


def launch_chunked(kernel, n: int, inputs_for, device: str, chunk: int | None = None, on_done=None):
    """Launch ``kernel`` over ``n`` items in chunks; ``inputs_for(offset, count)`` gives the inputs.

    ``on_done(done_items)`` is called after each chunk (for progress). Returns when all are done.
    """
    if n == 0:
        return
    load_kernel(kernel, device)
    if device.startswith("cuda"):
        wp.launch(kernel, dim=n, inputs=inputs_for(0, n), device=device)
        wp.synchronize_device(device)
        if on_done:
            on_done(n)
        return
    workers = worker_count()
    if chunk is None:
        chunk = chunk_size(n, 8 * workers, 256)
    offsets = list(range(0, n, chunk))

    def run(off):
        count = min(chunk, n - off)
        wp.launch(kernel, dim=count, inputs=inputs_for(off, count), device=device)
        return count

    pool = _executor(workers) if workers > 1 and len(offsets) > 1 else None
    done = 0
    if pool is None:
        for off in offsets:
            done += run(off)
            if on_done:
                on_done(done)
        return
    futures = [pool.submit(run, off) for off in offsets]
    try:
        for f in futures:
            done += f.result()
            if on_done:
                on_done(done)
    except BaseException:
        # Ctrl-C (or an error): the chunks not started are dropped, so the process ends once the
        # running ones return instead of after the whole launch
        for f in futures:
            f.cancel()
        raise


#: Items a kernel thread claims at a time from a ``launch_claimed`` queue: blocks of 64 cost
#: more than 512 in the ray-query kernels (the counter's cache line moves between the cores).
CLAIM_BLOCK = 512


def launch_claimed(kernel, n: int, inputs_for, device: str, block: int = CLAIM_BLOCK):
    """Launch ``kernel`` over ``n`` items from a shared queue; ``inputs_for(counter, claimed, block)``
    gives the inputs, of which the kernel passes those three (and its thread index) to
    ``work_queue.first_item``.

    On the CPU every core runs one launch of ceil(n / block) threads; each thread claims a block
    of items and processes those below n (so the threads of later launches find the queue empty
    and return). On CUDA one launch runs one thread per item.
    """
    if n == 0:
        return
    load_kernel(kernel, device)
    counter = wp.zeros(1, dtype=wp.int32, device=device)
    if device.startswith("cuda"):
        wp.launch(kernel, dim=n, inputs=inputs_for(counter, 0, 1), device=device)
        wp.synchronize_device(device)
        return
    blocks = -(-n // block)
    workers = min(worker_count(), blocks)
    inputs = inputs_for(counter, 1, block)

    def run(_):
        wp.launch(kernel, dim=blocks, inputs=inputs, device=device)

    pool = _executor(workers) if workers > 1 else None
    if pool is None:
        run(0)
        return
    futures = [pool.submit(run, i) for i in range(workers)]
    try:
        for f in futures:
            f.result()
    except BaseException:
        # Ctrl-C (or an error): empty the queue, so the running launches claim nothing more
        counter.numpy()[0] = n
        for f in futures:
            f.cancel()
        raise


#: the distributed engine's factory, ``cluster spec → engine`` (:func:`register_engine`); set by
#: :mod:`raytrace.tools.cluster` when it is imported, so that the render layer can take ``cluster=``
#: without importing the tools layer above it
_engine_factory = None


def register_engine(factory):
    """Make ``factory(spec)`` (a spec such as "local:2" or "tcp://host:8786" → an engine with
    ``map(fn, shared, items, key=None) -> list``, ``info() -> dict`` and ``close()``; ``key`` names
    ``shared``'s content, which the engine may keep on its workers for later maps) the engine behind
    ``cluster=``; an engine made from a spec is closed after the call that made it."""
    global _engine_factory
    _engine_factory = factory


def engine_for(cluster):
    """The engine ``cluster=`` names: an engine object as it is, a spec through the registered factory."""
    if hasattr(cluster, "map") and hasattr(cluster, "info"):
        return cluster
    if _engine_factory is None:
        raise ValueError(f"cluster={cluster!r}: the distributed engine is raytrace.tools.cluster (pip install "
                         "'warplight[cluster]'); import it first, or use `raytrace render --cluster`")
    return _engine_factory(cluster)
