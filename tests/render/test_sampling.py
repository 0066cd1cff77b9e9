"""Pixel sample patterns: stratified, distinct per sample, centred."""
import math

import numpy as np
import pytest
import warp as wp

import raytrace  # noqa: F401  (quiet Warp)
from raytrace.render.integrator import lattice_step, sample_offset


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


# -- the per-pixel lattices of light samples and gather directions (raytrace.render.sampling) ----------

from raytrace.render.sampling import PixelSample, cosine_direction, lattice_point, stream_shift  # noqa: E402


@wp.kernel
def pooled_points(n_per: int, spp: int, out: wp.array3d(dtype=wp.vec2)):
    px = wp.tid()
    ps = PixelSample()
    ps.key = wp.rand_init(3, px)
    ps.count = spp
    step = lattice_step(n_per * spp)
    shift = stream_shift(ps, 0)
    for s in range(spp):
        ps.index = s
        for k in range(n_per):
            out[px, s, k] = lattice_point(k, n_per, ps, step, shift)


def pooled(n_per, spp, pixels=500):
    out = wp.zeros((pixels, spp, n_per), dtype=wp.vec2, device="cpu")
    wp.launch(pooled_points, dim=pixels, inputs=[n_per, spp, out], device="cpu")
    return out.numpy()


@pytest.mark.parametrize("n_per,spp", [(16, 1), (4, 16), (3, 5), (16, 64)])
def test_a_pixels_light_samples_are_one_stratified_lattice(n_per, spp):
    p = pooled(n_per, spp)
    n = n_per * spp
    # pooled over the pixel's camera samples, the points fill the n columns of x once each
    cols = np.floor(((p[..., 0] - p[:, :1, :1, 0]) % 1.0) * n + 0.5).astype(int) % n
    for k in range(5):
        assert sorted(cols[k].ravel()) == list(range(n))
    # every point is uniform over the square (random rotation per pixel): unbiased estimates
    np.testing.assert_allclose(p.reshape(-1, 2).mean(axis=0), [0.5, 0.5], atol=0.01)
    np.testing.assert_allclose((p.reshape(-1, 2) ** 2).mean(axis=0), [1 / 3, 1 / 3], atol=0.01)
    # each camera sample's own points are spread over the whole square (stride spp in the lattice)
    if n_per >= 4:
        assert np.ptp(((p[..., 0] - p[:, :, :1, 0]) % 1.0), axis=2).min() >= 0.5


@wp.kernel
def cos_dirs(n: wp.vec3, count: int, out: wp.array(dtype=wp.vec3)):
    i = wp.tid()
    state = wp.rand_init(11, i)
    out[i] = cosine_direction(wp.vec2(wp.randf(state), wp.randf(state)), n)


@pytest.mark.parametrize("normal", [[0, 0, 1], [0, 0, -1], [1, 0, 0], [0.6, -0.48, 0.64]])
def test_cosine_directions_follow_cos_over_pi(normal):
    n = np.array(normal, float) / np.linalg.norm(normal)
    out = wp.zeros(40000, dtype=wp.vec3, device="cpu")
    wp.launch(cos_dirs, dim=40000, inputs=[wp.vec3(*n), 40000, out], device="cpu")
    d = out.numpy()
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-5)
    c = d @ n
    assert c.min() >= 0.0
    # under pdf cos θ/π: E[cos θ] = 2/3, E[cos² θ] = 1/2
    assert c.mean() == pytest.approx(2 / 3, abs=0.005) and (c ** 2).mean() == pytest.approx(0.5, abs=0.005)


# -- the final gather's light samples: a permutation of the pixel's lattice for every count ----------

from raytrace.render.sampling import scrambled_index  # noqa: E402


@wp.kernel
def scrambled(count: int, out: wp.array(dtype=wp.int32)):
    i = wp.tid()
    out[i] = scrambled_index(i, count)


@pytest.mark.parametrize("gather,spp", [(32, 32), (15, 4), (5, 9), (7, 3), (30, 35), (21, 10), (105, 1)])
def test_gather_light_samples_are_a_permutation(gather, spp):
    """gather × spp counts with factors 2, 3, 5 and 7: each gather ray's light sample is its own
    (narrowed to int32, the old multiplier −1640531535 = −3·5·109368769 was no permutation for
    counts divisible by 3 or 5; as int64, 2654435761 ≡ 1 mod 60 did not scramble at all)."""
    n = gather * spp
    out = wp.zeros(n, dtype=wp.int32, device="cpu")
    wp.launch(scrambled, dim=n, inputs=[n, out], device="cpu")
    idx = out.numpy()
    assert sorted(idx.tolist()) == list(range(n))
    p = int(idx[1])
    step = max(int(n * 0.6180339887), 1)       # the directions' lattice step (sampling.lattice_step)
    while math.gcd(step, n) != 1:
        step += 1
    assert math.gcd(p, n) == 1 and abs(p - 433 * n / 1024) <= 1 + n / 8
    # no alignment with the directions' lattice: p is not ±1 or ±g
    assert p not in {1, n - 1, step, n - step}
    if n == 1024:
        assert p == 2654435761 % 1024     # the bench's count keeps the multiplier it had
