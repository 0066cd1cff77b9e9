"""Kernel side of a shared work queue: threads of concurrent CPU launches claim blocks of items.

On the CPU, :func:`raytrace.parallel.launch_claimed` starts one launch of the same kernel per
core; each kernel thread claims the next block of items from one shared counter and processes
it, so the cores finish together whatever the cost of each item, with one launch per core
instead of one per chunk (measured: per-chunk launches cost about 0.1 ms each, and the last
chunks left one core idle). Warp's own ``atomic_add`` is a plain read-modify-write on the CPU,
where it assumes one thread per launch, so the claim is a native atomic fetch-and-add there.
On CUDA one launch fills the device: each thread takes one item by its index (``claimed`` 0).
"""
import warp as wp


@wp.func_native("""
#if defined(__CUDA_ARCH__)
return atomicAdd(counter.data, count);
#else
return __atomic_fetch_add(counter.data, count, __ATOMIC_RELAXED);
#endif
""")
def fetch_add(counter: wp.array(dtype=wp.int32), count: int) -> int:
    """Atomically add ``count`` to ``counter[0]`` (across CPU threads too); the old value."""
    ...


@wp.func
def first_item(counter: wp.array(dtype=wp.int32), claimed: int, block: int, tid: int) -> int:
    """First item of this thread's block: claimed from the queue, or tid·block when not claimed."""
    if claimed != 0:
        return fetch_add(counter, block)
    return tid * block
