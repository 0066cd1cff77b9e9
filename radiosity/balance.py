"""How far a solve is from the physics: its energy balance and row sums (and the warning when they
are off), reciprocity, and the share of light that leaves an open scene."""
from __future__ import annotations

import numpy as np

from raytrace.accel.accel import Accel, trace
from raytrace.numerics import radiosity_offset_points

from radiosity.form_factors import ScenePatches, patch_sizes
from radiosity.openness import in_contact


#: a solve whose energy balance (``stats["energy_relative_error"]``) is off by more than this
#: share of the emitted power, or, in a closed scene, a form-factor row sum of a patch not even partly
#: buried differs from 1 by more, says so in ``stats["warnings"]`` and one line on stderr. Sound bakes stay well inside: the
#: default Cornell box 0.4 %, its coarsest settings (136 patches, 1 sample) 2.7 %; a closed box with
#: a block inside at 204 patches and 1 sample 1.5 % (rows 3.4 %). (Single rows of an open scene
#: are not judged: Monte Carlo form factors with 1 sample reach 1.09 on the Cornell box while its
#: balance is within 0.12 %.)
BALANCE_TOLERANCE = 0.05


def balance_warnings(stats: dict, rows: np.ndarray, share: np.ndarray) -> list[str]:
    """The warnings for an energy balance or form-factor row sums off by more than
    :data:`BALANCE_TOLERANCE` (see there); at most one line."""
    tol = BALANCE_TOLERANCE
    # rows judged: the patches wholly open. Buried ones take no part (their rows are 0), and a
    # partly buried one's row is what its open sliver sees, which may be mostly the back of a
    # one-sided surface it nearly touches: the underside of a lamp housing 5 mm above a one-sided
    # panel, open through the slit for 1/18 … 1/9 of it, summed 0.30 in a closed room whose energy
    # balance was within 2.2e-3.
    seen = rows[share >= 1.0]
    problems = []
    emitted = np.asarray(stats["power_emitted"])
    kept = np.asarray(stats["power_absorbed"]) + np.asarray(stats["power_escaped"])
    if stats["energy_relative_error"] > tol:
        c = int(np.argmax(np.abs(emitted - kept) / np.maximum(emitted, 1e-300)))
        off = kept[c] / max(emitted[c], 1e-300) - 1
        problems.append(f"absorbed + escaped power differs from the emitted by {off:+.1%} (channel {'RGB'[c]})")
    if stats["closed"] and seen.size and np.abs(seen - 1).max() > tol:
        problems.append(f"the scene is closed but its form-factor rows sum to {seen.min():.3f} … {seen.max():.3f}")
    if not problems:
        return []
    hint = "" if stats["converged"] else "the solve did not converge; "
    return [f"energy balance off beyond {tol:.0%}: {'; '.join(problems)} ({hint}more --samples or a smaller "
            "--max-patch-area give more accurate form factors)"]


def reciprocity_total(F, areas) -> float:
    """Σ|A_i·F_ij − A_j·F_ji| / Σ A_i·F_ij: the share of exchanged energy that violates reciprocity."""
    G = areas[:, None] * F
    return float(np.abs(G - G.T).sum() / max(G.sum(), 1e-300))


def escape_fraction(scene, accel: Accel, pt: ScenePatches, rays: int = 20000, seed: int = 1,
                    share: np.ndarray | None = None) -> float:
    """Share of the power a uniformly emitting scene sends out of it (0: closed).

    Monte Carlo estimate of ``Σ_i A_i (1 − Σ_j F_ij) / Σ_i A_i`` with ``rays`` rays: each starts at a
    point uniform over the patches' area (a patch with probability ∝ area, then a uniform point on
    the triangle) and leaves in a cosine-distributed direction about the normal (Lambertian
    emission: ``n`` plus a uniform unit vector, normalised), and counts if it hits nothing.
    Its standard error is ``sqrt(f (1 − f) / rays)``. With ``share`` (each patch's openness) the
    patches are drawn ∝ share·A, and a ray that misses does not count when its start is covered
    (:func:`radiosity.openness.in_contact`: a cube's bottom on the floor, whose rays start below it).
    Rays start off the surface by the radiosity offset (``numerics.RADIOSITY_OFFSET_REL``).
    """
    rng = np.random.default_rng(seed)
    weight = pt.area if share is None else pt.area * share
    if weight.sum() <= 0:
        return 0.0
    cum = np.cumsum(weight)
    idx = np.minimum(np.searchsorted(cum, rng.random(rays) * cum[-1], side="right"), pt.count - 1)
    # a uniform point on each chosen triangle
    r1, r2 = np.sqrt(rng.random(rays))[:, None], rng.random(rays)[:, None]
    c = pt.corners[idx]
    p = (1 - r1) * c[:, 0] + r1 * (1 - r2) * c[:, 1] + r1 * r2 * c[:, 2]
    # cosine-distributed about the normal: n + (uniform on the unit sphere), normalised
    n = pt.normal[idx]
    u = rng.normal(size=(rays, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    d = n + u
    length = np.linalg.norm(d, axis=1, keepdims=True)
    d = np.where(length > 1e-6, d / np.maximum(length, 1e-300), n)
    size = patch_sizes(pt)[idx]
    o = radiosity_offset_points(p - accel.center, n, size) + accel.center
    miss = trace(scene, o, d, accel=accel)["triangle"] < 0
    if share is not None and miss.any():
        miss[miss] = ~in_contact(accel, p[miss], n[miss], size[miss])
    return float(miss.mean())
