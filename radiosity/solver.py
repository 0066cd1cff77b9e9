"""Host-side (numpy float64) solvers of the radiosity system ``B = E + rho * (F B)``.

Conventions, for ``n`` patches and 3 colour channels solved independently:

* ``F`` -- dense (n, n) form factors; ``F[i, j]`` is the fraction of power
  leaving patch i that reaches patch j (each row sums to 1 in a closed scene).
  Reciprocity: ``A_i F_ij = A_j F_ji``.
* ``rho`` -- (n, 3) diffuse reflectance in [0, 1] [dimensionless].
* ``E`` -- (n, 3) emitted exitance [W/m^2, or whatever unit the caller uses];
  ``B`` comes back in the same unit.
* ``areas`` -- (n,) patch areas [length unit^2], needed only for the
  progressive solver (default: all 1) and for ``energy_balance``.

Residual (every method; "progressive" with only a ``row_provider`` excepted)::

    residual = max_{i,c} |E + rho * (F B) - B| / max(max E, tiny)

"progressive" shoots the patch with the most unshot radiosity ``U`` (Southwell)
and, after every shot, shoots an ambient term from all patches at once that
makes Cohen's ambient estimate part of ``B`` exactly (see ``_progressive``); at
rho = 0.99 that takes a few P shots where plain shooting needs ~100 P. With a
dense F it shoots along the columns F_ji of the F given (exact even when F is
not reciprocal), stops once the true residual is within ``tol`` (checked every
P shots, and implied by ``max |U|``), and reports the true residual; with only
a ``row_provider`` it takes F_ji = F_ij·A_i/A_j (reciprocity), stops when
``max_{i,c} |U| / max(max E, tiny) <= tol`` and reports that unshot measure
(the true residual ``rho F U`` is then at most about ``rho`` times it).
``converged`` means ``residual <= tol``.
When ``rho * F`` has row sums at most ``q < 1`` (closed scene, ``rho <= q``),
the error of ``B`` is at most ``residual * max E / (1 - q)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

__all__ = ["Solution", "solve", "energy_balance", "reciprocity_error", "row_sum_error", "row_sums"]

METHODS = ("direct", "jacobi", "gauss-seidel", "progressive")
_TINY = np.finfo(np.float64).tiny
_MAX_HISTORY = 10000  # residual_history keeps at most about this many entries


@dataclass
class Solution:
    """Result of :func:`solve`.

    Attributes
    ----------
    B : numpy.ndarray, shape (n, 3)
        Radiosity [unit of ``E``].
    iterations : int
        Sweeps (jacobi, gauss-seidel), shots (progressive) or 1 (direct).
    residual : float
        Final residual as defined in the module docstring [dimensionless].
    converged : bool
        ``residual <= tol``.
    method : str
    residual_history : list of float
        Residual after each iteration, subsampled to every k-th iteration
        when ``max_iters`` exceeds 10000; the last entry is always the final one.
    ambient : numpy.ndarray, shape (3,), or None
        Progressive only: Cohen et al. (1988) ambient estimate of what is still
        unshot at the end [unit of ``E``]; NOT included in ``B`` (the ambient
        correction already shot the rest of it into ``B``).
    """

    B: np.ndarray
    iterations: int
    residual: float
    converged: bool
    method: str
    residual_history: list = field(default_factory=list)
    ambient: np.ndarray | None = None


def _as_n3(x, n, name):
    a = np.asarray(x, dtype=np.float64)
    if a.ndim == 1:
        a = np.repeat(a[:, None], 3, axis=1)
    if a.shape != (n, 3):
        raise ValueError(f"{name} must have shape ({n}, 3), got {a.shape}")
    return a


def solve(
    F,
    rho,
    E,
    method: str = "gauss-seidel",
    tol: float = 1e-6,
    max_iters: int = 10000,
    areas=None,
    row_provider: Callable[[int], np.ndarray] | None = None,
    progress: Callable[[int, float], None] | None = None,
) -> Solution:
    """Solve ``B = E + rho * (F B)`` per RGB channel.

    Parameters
    ----------
    F : array_like, shape (n, n), or None
        Form factors ``F[i, j]`` from patch i to patch j. May be None only
        for ``method="progressive"`` with a ``row_provider``; may be a
        matrix-free operator (``shape``, ``@``, ``row_sums()``) for "jacobi".
    rho : array_like, shape (n, 3) or (n,)
        Diffuse reflectance [dimensionless].
    E : array_like, shape (n, 3) or (n,)
        Emitted exitance [caller's unit, e.g. W/m^2].
    method : {"direct", "jacobi", "gauss-seidel", "progressive"}
        "direct": ``numpy.linalg.solve`` of ``(I - diag(rho) F) B = E``.
        "jacobi": ``B <- E + rho * (F B)``, vectorised.
        "gauss-seidel": row-by-row sweeps using the newest values.
        "progressive": shooting (Cohen et al. 1988) of the patch with the most
        unshot power ``A_i * sum_c |U_i|``, using only column (or row) i of F,
        with an exact ambient correction after each shot (``_progressive``).
    tol : float
        Convergence threshold on the residual (module docstring).
    max_iters : int
        Iteration cap; hitting it gives ``converged=False``.
    areas : array_like, shape (n,), optional
        Patch areas [length^2]; used by "progressive" (default all 1).
    row_provider : callable(i) -> ndarray (n,), optional
        Returns row i of F on demand ("progressive" only); with it the solver
        stores O(n) data besides whatever the provider holds.
    progress : callable(iteration, residual), optional
        Called every ``max(1, min(50, max_iters // 100))`` iterations and once
        at the end.

    Returns
    -------
    Solution
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if F is None and not (method == "progressive" and row_provider is not None):
        raise ValueError("F may be None only for method='progressive' with a row_provider")
    if F is not None and _is_operator(F):
        if method != "jacobi":
            raise ValueError(f"method {method!r} needs the dense form-factor matrix; "
                             "a matrix-free operator (clustered form factors) is solved with 'jacobi'")
    elif F is not None:
        F = np.asarray(F, dtype=np.float64)
        if F.ndim != 2 or F.shape[0] != F.shape[1]:
            raise ValueError(f"F must be square, got shape {F.shape}")
    n = F.shape[0] if F is not None else np.asarray(E).shape[0]
    rho = _as_n3(rho, n, "rho")
    E = _as_n3(E, n, "E")
    scale = max(float(E.max(initial=0.0)), _TINY)
    every = max(1, min(50, max_iters // 100))
    stride = max(1, math.ceil(max_iters / _MAX_HISTORY))

    if method == "direct":
        B = np.empty_like(E)
        for ch in range(3):  # one (n, n) matrix at a time, to bound memory
            B[:, ch] = np.linalg.solve(np.eye(n) - rho[:, ch, None] * F, E[:, ch])
        res = float(np.abs(E + rho * (F @ B) - B).max(initial=0.0)) / scale
        if progress:
            progress(1, res)
        return Solution(B, 1, res, res <= tol, method, [res])

    if method == "progressive":
        return _progressive(F, rho, E, tol, max_iters, areas, row_provider, progress, scale, every, stride)

    B = E.copy()
    R = E + rho * (F @ B) - B
    res = float(np.abs(R).max(initial=0.0)) / scale
    history: list[float] = []
    it = 0
    if method == "gauss-seidel":
        diag = np.diagonal(F)[:, None]
        denom = 1.0 - rho * diag
    while res > tol and it < max_iters:
        if method == "jacobi":
            B += R
        else:
            for i in range(n):
                # B_i = (E_i + rho_i (sum_{j != i} F_ij B_j)) / (1 - rho_i F_ii)
                g = F[i] @ B - diag[i] * B[i]
                B[i] = (E[i] + rho[i] * g) / denom[i]
        it += 1
        R = E + rho * (F @ B) - B
        res = float(np.abs(R).max(initial=0.0)) / scale
        if it % stride == 0:
            history.append(res)
        if progress and it % every == 0:
            progress(it, res)
    if not history or it % stride != 0:
        history.append(res)
    if progress:
        progress(it, res)
    return Solution(B, it, res, res <= tol, method, history)


def _is_operator(F) -> bool:
    """True for a matrix-free stand-in for F (anything with ``shape``, ``@`` and ``row_sums()``,
    such as :class:`radiosity.clustered.ClusteredFormFactors`) rather than an array."""
    return hasattr(F, "row_sums") and not isinstance(F, np.ndarray)


def row_sums(F) -> np.ndarray:
    """``sum_j F_ij`` for a dense F or an operator."""
    return F.row_sums() if _is_operator(F) else np.asarray(F, dtype=np.float64).sum(axis=1)


def _progressive(F, rho, E, tol, max_iters, areas, row_provider, progress, scale, every, stride):
    """Southwell shooting with an exact ambient correction after every shot.

    Bookkeeping: ``S`` is the radiosity shot so far, ``B = E + rho * (F S)`` and the unshot
    radiosity ``U = B - S``; the true residual is ``E + rho F B - B = rho F U``, so ``U = 0`` is the
    solution. A shot of patch i moves ``U_i`` into ``S_i`` and adds ``rho * F[:, i] * U_i`` to B and U
    (Cohen et al. 1988, with the patch of largest ``A_i sum_c |U_i|``: Gortler et al. 1993's Southwell
    iteration, which lets ``U`` go negative). Pure shooting is slow where rho is high: the unshot power
    loses only the share ``1 - rho`` per bounce (300 patches at rho = 0.99: residual 0.87 after 20 P shots), most of it
    in the slowly decaying "ambient" mode. So after each shot a multiple ``alpha`` of the vector ``w``
    (all patches, or those whose column is known) is shot at once: ``S += alpha w``,
    ``B += alpha rho (F w)``, ``U += alpha g`` with ``g = rho (F w) - w``, and ``alpha`` minimises
    ``sum_i A_i U_i^2`` per channel -- Cohen's ambient term, made part of B exactly (a one-vector
    coarse-grid correction, cf. Feda and Purgathofer 1992's overshooting). It costs O(n) per shot.

    Stopping, with a dense F: when ``q max|U| <= tol * scale`` (``q = max_i rho_i sum_j |F_ij|``
    bounds the true residual ``rho F U``), or when the true residual, computed every n shots, is
    within tol; the residual returned is the true one. With only a ``row_provider``: when
    ``max|U| / scale <= tol``, and that measure is returned.
    """
    n = E.shape[0]
    A = np.ones(n) if areas is None else np.asarray(areas, dtype=np.float64).reshape(n)
    B = E.copy()
    U = E.copy()
    if F is not None:
        w = np.ones(n)
        Fw = F @ w                                   # F w = row sums
        q = float((rho * np.abs(F).sum(axis=1)[:, None]).max(initial=0.0))
        check = max(n, 1)                            # a true residual costs about n shots
    else:
        w = np.zeros(n)                              # grows with the columns fetched
        Fw = np.zeros(n)
        q, check = 1.0, 0
    unknown = 0 if F is not None else n             # columns not yet fetched
    history: list[float] = []

    def measure():
        return float(np.abs(U).max(initial=0.0)) / scale

    res = measure()
    g = gg = None
    it = 0
    while it < max_iters:
        if F is not None:
            if q * res <= tol:
                break
            if it and it % check == 0:
                if float(np.abs(E + rho * (F @ B) - B).max(initial=0.0)) / scale <= tol:
                    break
        elif res <= tol:
            break
        # shoot the patch with the most unshot power (with only rows at hand: the most among those
        # not yet shot, until all have been, so that the correction reaches every patch)
        power = A * np.abs(U).sum(axis=1)
        i = int(np.argmax(power if F is not None or unknown == 0 else np.where(w == 0.0, power, -1.0)))
        if F is not None:
            col = F[:, i]  # F_ji exactly: the system for the F given, reciprocal or not
        else:
            # only rows are at hand: F_ji = F_ij * A_i / A_j by reciprocity
            col = np.asarray(row_provider(i), dtype=np.float64) * (A[i] / A)
            if w[i] == 0.0:
                w[i] = 1.0
                Fw += col
                unknown -= 1
                g = None
        shot = U[i].copy()
        U[i] = 0.0
        delta = rho * col[:, None] * shot[None, :]
        B += delta
        U += delta
        # ambient correction: shoot alpha * w, alpha minimising sum A U^2
        if g is None:   # w and F w change only while columns are being fetched
            g = rho * Fw[:, None] - w[:, None]
            gg = (A[:, None] * g * g).sum(axis=0)
        alpha = np.where(gg > 0, -(A[:, None] * U * g).sum(axis=0) / np.where(gg > 0, gg, 1.0), 0.0)
        B += alpha * (rho * Fw[:, None])
        U += alpha * g
        it += 1
        res = measure()
        if it % stride == 0:
            history.append(res)
        if progress and it % every == 0:
            progress(it, res)
    if not history or it % stride != 0:
        history.append(res)
    if progress:
        progress(it, res)
    # Cohen et al. 1988: ambient = (sum A U / sum A) / (1 - sum A rho / sum A), of what is left unshot
    At = A.sum()
    R_ov = 1.0 / (1.0 - (A[:, None] * rho).sum(axis=0) / At)
    ambient = (A[:, None] * U).sum(axis=0) / At * R_ov
    if F is not None:
        # judge convergence by the true residual of the system, not by the unshot radiosity
        res = float(np.abs(E + rho * (F @ B) - B).max(initial=0.0)) / scale
        history[-1] = res
    return Solution(B, it, res, res <= tol, "progressive", history, ambient)


def energy_balance(F, rho, E, B, areas) -> dict:
    """Compare emitted and absorbed power for a solution.

    Parameters
    ----------
    F : array_like, shape (n, n)
    rho, E, B : array_like, shape (n, 3)
        Reflectance [-], emitted exitance and radiosity [caller's unit, W/m^2].
    areas : array_like, shape (n,)
        Patch areas [m^2, or the caller's length unit squared].

    Returns
    -------
    dict
        ``power_emitted`` (3,) = ``sum_i A_i E_i``; ``power_absorbed`` (3,) =
        ``sum_i A_i (1 - rho_i) H_i`` with irradiance ``H = F B`` [unit of E
        times area, e.g. W]; ``relative_error`` = ``max_c |emitted - absorbed|
        / max(max emitted, tiny)``. For a closed, reciprocal F at the exact
        solution the two powers are equal.
    """
    if not _is_operator(F):
        F = np.asarray(F, dtype=np.float64)
    n = F.shape[0]
    rho, E, B = (_as_n3(x, n, name) for x, name in ((rho, "rho"), (E, "E"), (B, "B")))
    A = np.asarray(areas, dtype=np.float64).reshape(n, 1)
    H = F @ B
    emitted = (A * E).sum(axis=0)
    absorbed = (A * (1.0 - rho) * H).sum(axis=0)
    err = float(np.abs(emitted - absorbed).max()) / max(float(emitted.max()), _TINY)
    return {"power_emitted": emitted, "power_absorbed": absorbed, "relative_error": err}


def reciprocity_error(F, areas) -> float:
    """``max_ij |A_i F_ij - A_j F_ji| / max_ij (A_i F_ij)`` [dimensionless]."""
    F = np.asarray(F, dtype=np.float64)
    AF = np.asarray(areas, dtype=np.float64).reshape(-1, 1) * F
    return float(np.abs(AF - AF.T).max()) / max(float(AF.max()), _TINY)


def row_sum_error(F) -> float:
    """``max_i |sum_j F_ij - 1|`` [dimensionless]; 0 for a closed scene."""
    return float(np.abs(row_sums(F) - 1.0).max())
