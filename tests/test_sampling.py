"""Pixel sample patterns: stratified, distinct per sample, centred."""
import numpy as np
import pytest
import warp as wp

import raytrace  # noqa: F401  (quiet Warp)
from raytrace.integrator import lattice_step, sample_offset


@wp.kernel
def offsets(spp: int, out: wp.array2d(dtype=wp.vec2)):
    px = wp.tid()
    state = wp.rand_init(7, px)
    step = lattice_step(spp)
    for s in range(spp):
        o, state = sample_offset(s, spp, step, state)
        out[px, s] = o


def run(spp, pixels=2000):
    out = wp.zeros((pixels, spp), dtype=wp.vec2, device="cpu")
    wp.launch(offsets, dim=pixels, inputs=[spp, out], device="cpu")
    return out.numpy()


@pytest.mark.parametrize("spp", [2, 3, 5, 6, 8, 12])
def test_non_square_counts_are_n_rooks(spp):
    o = run(spp)
    cols = np.floor(o[..., 0] * spp).astype(int)
    rows = np.floor(o[..., 1] * spp).astype(int)
    for k in range(5):
        assert sorted(cols[k]) == list(range(spp)) and sorted(rows[k]) == list(range(spp))
    np.testing.assert_allclose(o.mean(axis=(0, 1)), [0.5, 0.5], atol=0.01)


@pytest.mark.parametrize("spp", [4, 9, 16])
def test_square_counts_are_jittered_grids(spp):
    o = run(spp)
    r = int(np.sqrt(spp))
    cells = np.floor(o * r).astype(int)
    for k in range(5):
        assert sorted(map(tuple, cells[k])) == [(i, j) for i in range(r) for j in range(r)]
    # each sample draws its own jitter (not one offset shared by the whole pixel)
    within = o * r - cells
    assert np.std(within[:, 0, 0] - within[:, 1, 0]) > 0.2
    np.testing.assert_allclose(o.mean(axis=(0, 1)), [0.5, 0.5], atol=0.01)
