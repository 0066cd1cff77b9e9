"""Sample points shared by all the camera samples of a pixel, as Warp functions (no host code).

A pixel's camera samples are stratified (a jittered grid or rank-1 lattice, see
``integrator.sample_offset``). The light samples and final-gather directions taken at their hits
are stratified *across* those camera samples too: the k-th of N light samples (or gather rays) of
camera sample s of S is point i = k·S + s of one rank-1 lattice of N·S points in [0, 1)²,

    x_i = ((i + ½) / (N·S) + shift_x) mod 1,    y_i = (i·g / (N·S) + shift_y) mod 1,

with g coprime with N·S near N·S/φ (a Korobov generator, :func:`lattice_step`). The shift is a
random Cranley–Patterson rotation per pixel and per use (each area light, the gather), so every
point is uniform on the square and independent of the camera sample's position: the estimate
stays unbiased, while the pixel's N·S points fill the square far more evenly than independent
ones would. Each camera sample's own N points (stride S in the lattice) are spread over the
whole square as well. The integrator numbers its camera samples s in a scrambled order (s·p mod S,
p coprime with S), so that a row of the pixel's sample grid does not take one band of the lattice.

Measured on the classic Cornell box against Mitsuba's direct light (docs/performance.md): at 64
camera samples × 4 light samples per pixel, 1.03 % relative RMSE with independent light samples,
0.71 % with the pooled lattice, 0.52 % with the scrambled order too.
"""
import math

import warp as wp

#: Stream of the final-gather directions (area lights use their light index, 0 … count − 1).
STREAM_GATHER = 1 << 20

#: Decorrelates the lattice index of a gather ray's light sample from that of its direction
#: (:func:`scrambled_index`): the multiplier of a count n is the first integer coprime with n from
#: n·433/1024 on, so i → i·p mod n permutes the indices for every count, and p stays away from ±1
#: and ±g (the lattice step, n/φ), which would line the light samples up with the directions.
#: 433/1024 is 2654435761 mod 1024, the multiplier the bench's 32 × 32 count had before, when one
#: fixed constant served all counts: as int64 that prime is ≡ 1 mod 60 (no scramble at all at
#: 15 gather rays × 4 spp), and narrowed to int32 (−1640531535 = −3·5·109368769) no permutation
#: for counts divisible by 3 or 5.
GATHER_LIGHT_SCRAMBLE = (433, 1024)


@wp.struct
class PixelSample:
    """Which camera sample of which pixel is being shaded."""
    key: wp.uint32    # hash of (seed, pixel): the pixel's own lattice rotations
    index: int        # this camera sample, 0 … count − 1
    count: int        # camera samples per pixel
    step: int         # lattice_step(count) when every use takes one point per sample, else 0


@wp.func
def first_coprime(p: int, n: int) -> int:
    """The first integer ≥ p coprime with n (Euclid's gcd, p upwards)."""
    done = bool(False)
    while not done:
        a = p
        b = n
        while b != 0:
            t = a % b
            a = b
            b = t
        if a == 1:
            done = True
        else:
            p += 1
    return p


@wp.func
def lattice_step(n: int) -> int:
    """The step g, coprime with n and near n/φ, of the rank-1 lattice (i, i·g mod n)."""
    return first_coprime(wp.max(int(float(n) * 0.6180339887), 1), n)


@wp.func
def stream_shift(ps: PixelSample, stream: int) -> wp.vec2:
    """The pixel's random rotation of the lattice used by ``stream``."""
    state = wp.rand_init(int(ps.key), stream)
    x = wp.randf(state)
    y = wp.randf(state)
    return wp.vec2(x, y)


@wp.func
def lattice_point(k: int, n_per_sample: int, ps: PixelSample, step: int, shift: wp.vec2) -> wp.vec2:
    """Point k (of ``n_per_sample``) of camera sample ``ps.index``: point k·S + s of the pixel's
    rotated lattice of n_per_sample·S points (``step`` = ``lattice_step`` of that count)."""
    n = n_per_sample * ps.count
    i = k * ps.count + ps.index
    x = (float(i) + 0.5) / float(n) + shift[0]
    y = float(int((wp.int64(i) * wp.int64(step)) % wp.int64(n))) / float(n) + shift[1]
    return wp.vec2(x - wp.floor(x), y - wp.floor(y))


@wp.func
def scramble_multiplier(n: int) -> int:
    """The first integer p ≥ n·433/1024 coprime with n (``GATHER_LIGHT_SCRAMBLE``)."""
    p = wp.max((n * wp.static(GATHER_LIGHT_SCRAMBLE[0]) + wp.static(GATHER_LIGHT_SCRAMBLE[1] - 1))
               / wp.static(GATHER_LIGHT_SCRAMBLE[1]), 1)
    return first_coprime(p, n)


@wp.func
def scrambled_index(i: int, count: int) -> int:
    """i·p mod count for 0 ≤ i < count (p: ``scramble_multiplier``), in int64: a permutation of
    0 … count − 1 for every count."""
    return int((wp.int64(i) * wp.int64(scramble_multiplier(count))) % wp.int64(count))


@wp.func
def tangent_frame(n: wp.vec3) -> wp.mat33:
    """Rows t1, t2, n: an orthonormal frame about the unit normal n, without branches on its
    sign (Duff et al., JCGT 2017)."""
    sgn = wp.where(n[2] >= 0.0, 1.0, -1.0)
    a = -1.0 / (sgn + n[2])
    b = n[0] * n[1] * a
    return wp.mat33(1.0 + sgn * n[0] * n[0] * a, sgn * b, -sgn * n[0],
                    b, sgn + n[1] * n[1] * a, -n[1],
                    n[0], n[1], n[2])


@wp.func
def cosine_in_frame(uv: wp.vec2, frame: wp.mat33) -> wp.vec3:
    """Cosine-weighted direction (pdf cos θ/π about the frame's third row) of the point uv in [0, 1)²."""
    r = wp.sqrt(uv[0])
    phi = 2.0 * wp.pi * uv[1]
    z = wp.sqrt(wp.max(1.0 - uv[0], 0.0))
    return wp.normalize(wp.transpose(frame) * wp.vec3(r * wp.cos(phi), r * wp.sin(phi), z))


@wp.func
def cosine_direction(uv: wp.vec2, n: wp.vec3) -> wp.vec3:
    """Cosine-weighted direction about the unit normal n (pdf cos θ/π) of the point uv in [0, 1)²."""
    return cosine_in_frame(uv, tangent_frame(n))


def is_square(spp: int) -> bool:
    """spp that the integrator samples on a jittered r×r grid (else a jittered rank-1 lattice)."""
    r = int(math.floor(math.sqrt(spp) + 0.5))
    return r * r == spp
