"""The shared work queue of ``raytrace.parallel.launch_claimed``: every item exactly once."""
import numpy as np
import pytest
import warp as wp

from raytrace.accel.accel import init_warp
from raytrace.parallel import launch_claimed
from raytrace.accel.work_queue import first_item


@wp.kernel
def count_items(queue: wp.array(dtype=wp.int32), claimed: int, block: int, seen: wp.array(dtype=wp.int32),
                owner: wp.array(dtype=wp.int32)):
    start = first_item(queue, claimed, block, wp.tid())
    for i in range(start, wp.min(start + block, seen.shape[0])):
        seen[i] = seen[i] + 1
        owner[i] = start


@pytest.mark.parametrize("threads,n,block", [(2, 200_000, 1), (2, 10_001, 7), (3, 5, 512), (1, 1000, 64)])
def test_every_item_is_claimed_once(monkeypatch, threads, n, block):
    """With block 1 and 200k items the two cores claim from the counter about 200k times: a
    non-atomic claim (Warp's CPU atomic_add) hands some items to both (seen twice)."""
    init_warp()
    monkeypatch.setenv("WARPLIGHT_THREADS", str(threads))
    seen = wp.zeros(n, dtype=wp.int32, device="cpu")
    owner = wp.zeros(n, dtype=wp.int32, device="cpu")
    launch_claimed(count_items, n, lambda q, claimed, b: [q, claimed, b, seen, owner], "cpu", block=block)
    assert np.array_equal(seen.numpy(), np.ones(n, np.int32))
    # items come in whole blocks, each starting at a multiple of the block size
    starts = owner.numpy()
    assert np.all(starts % block == 0) and np.all((np.arange(n) - starts >= 0) & (np.arange(n) - starts < block))
