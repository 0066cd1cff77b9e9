"""Closed-form (analytic) form factors, used as test oracles for the solver.

All functions work in numpy float64. Lengths may be in any unit (metres, say)
as long as one call uses the same unit for all its arguments: every form
factor depends only on ratios of lengths and is dimensionless, in [0, 1].

Convention: ``F_ij`` is the fraction of the diffuse power leaving surface i
that arrives at surface j. Reciprocity holds: ``A_i F_ij = A_j F_ji``.

References: J. R. Howell, *A Catalog of Radiation Heat Transfer Configuration
Factors* (factors B-11 / C-11 parallel rectangles, C-14 perpendicular
rectangles, C-41 coaxial disks); J. H. Lambert (1760) for the
point-to-polygon contour formula.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "parallel_rectangles",
    "perpendicular_rectangles",
    "coaxial_disks",
    "point_to_polygon",
    "furnace_radiosity",
]


def _result(x):
    """Return a Python float for 0-d input, else the float64 array."""
    x = np.asarray(x, dtype=np.float64)
    return float(x) if x.ndim == 0 else x


def parallel_rectangles(a, b, c):
    """Form factor between two equal, directly opposed, parallel rectangles.

    Parameters
    ----------
    a, b : float or array_like
        Side lengths of each rectangle [length unit].
    c : float or array_like
        Distance between the two rectangle planes [same length unit], > 0.

    Returns
    -------
    float or numpy.ndarray
        ``F_12 = F_21`` [dimensionless].

    Notes
    -----
    With ``X = a/c``, ``Y = b/c``::

        F = 2/(pi X Y) [ ln sqrt((1+X^2)(1+Y^2)/(1+X^2+Y^2))
                         + X sqrt(1+Y^2) atan(X/sqrt(1+Y^2))
                         + Y sqrt(1+X^2) atan(Y/sqrt(1+X^2))
                         - X atan(X) - Y atan(Y) ]
    """
    X = np.asarray(a, dtype=np.float64) / np.asarray(c, dtype=np.float64)
    Y = np.asarray(b, dtype=np.float64) / np.asarray(c, dtype=np.float64)
    X2, Y2 = X * X, Y * Y
    sx, sy = np.sqrt(1.0 + X2), np.sqrt(1.0 + Y2)
    bracket = (
        0.5 * np.log((1.0 + X2) * (1.0 + Y2) / (1.0 + X2 + Y2))
        + X * sy * np.arctan(X / sy)
        + Y * sx * np.arctan(Y / sx)
        - X * np.arctan(X)
        - Y * np.arctan(Y)
    )
    return _result(2.0 / (np.pi * X * Y) * bracket)


def perpendicular_rectangles(l, w, h):
    """Form factor between two perpendicular rectangles sharing an edge.

    Parameters
    ----------
    l : float or array_like
        Length of the common edge [length unit].
    w : float or array_like
        Width of the emitting rectangle 1, perpendicular to the edge [length unit].
    h : float or array_like
        Height of the receiving rectangle 2, perpendicular to the edge [length unit].

    Returns
    -------
    float or numpy.ndarray
        ``F_12`` from the w-rectangle to the h-rectangle [dimensionless].
        Swap ``w`` and ``h`` for ``F_21``.

    Notes
    -----
    With ``W = w/l``, ``H = h/l``, ``S = W^2 + H^2``::

        F_12 = 1/(pi W) [ W atan(1/W) + H atan(1/H) - sqrt(S) atan(1/sqrt(S))
               + 1/4 ln( (1+W^2)(1+H^2)/(1+S)
                         * (W^2 (1+S) / ((1+W^2) S))^(W^2)
                         * (H^2 (1+S) / ((1+H^2) S))^(H^2) ) ]

    The logarithm is expanded into a sum of logs so large W, H do not overflow.
    """
    l = np.asarray(l, dtype=np.float64)
    W = np.asarray(w, dtype=np.float64) / l
    H = np.asarray(h, dtype=np.float64) / l
    W2, H2 = W * W, H * H
    S = W2 + H2
    rS = np.sqrt(S)
    log_term = (
        np.log((1.0 + W2) * (1.0 + H2) / (1.0 + S))
        + W2 * np.log(W2 * (1.0 + S) / ((1.0 + W2) * S))
        + H2 * np.log(H2 * (1.0 + S) / ((1.0 + H2) * S))
    )
    bracket = (
        W * np.arctan(1.0 / W)
        + H * np.arctan(1.0 / H)
        - rS * np.arctan(1.0 / rS)
        + 0.25 * log_term
    )
    return _result(bracket / (np.pi * W))


def coaxial_disks(r_i, r_j, L):
    """Form factor between two parallel coaxial disks, facing each other.

    Parameters
    ----------
    r_i : float or array_like
        Radius of the emitting disk i [length unit], > 0.
    r_j : float or array_like
        Radius of the receiving disk j [length unit].
    L : float or array_like
        Distance between the disk planes [length unit], > 0.

    Returns
    -------
    float or numpy.ndarray
        ``F_ij`` [dimensionless].

    Notes
    -----
    With ``R_i = r_i/L``, ``R_j = r_j/L`` and ``S = 1 + (1 + R_j^2)/R_i^2``::

        F_ij = 1/2 [ S - sqrt(S^2 - 4 (r_j/r_i)^2) ]
    """
    r_i = np.asarray(r_i, dtype=np.float64)
    r_j = np.asarray(r_j, dtype=np.float64)
    L = np.asarray(L, dtype=np.float64)
    Ri, Rj = r_i / L, r_j / L
    S = 1.0 + (1.0 + Rj * Rj) / (Ri * Ri)
    return _result(0.5 * (S - np.sqrt(S * S - 4.0 * (r_j / r_i) ** 2)))


def point_to_polygon(p, n, polygon):
    """Differential-area-to-polygon form factor (Lambert's contour formula).

    Parameters
    ----------
    p : array_like, shape (3,)
        Position of the differential receiver/emitter area dA [length unit].
    n : array_like, shape (3,)
        Unit normal of dA (it is normalised here if it is not).
    polygon : array_like, shape (k, 3)
        Vertices of a planar polygon, in order (either winding) [length unit].

    Returns
    -------
    float
        ``F_dA->polygon`` [dimensionless], the absolute value of the signed
        contour sum, so the result does not depend on the winding.

    Notes
    -----
    With ``R_k = v_k - p`` and ``gamma_k`` the angle between ``R_k`` and
    ``R_{k+1}`` (indices cyclic)::

        F = | 1/(2 pi) sum_k gamma_k n . (R_k x R_{k+1}) / |R_k x R_{k+1}| |

    No occlusion is considered, and the polygon is assumed to lie entirely
    in front of dA (a polygon straddling the plane of dA needs clipping first).

    Degenerate edges: if ``R_k x R_{k+1}`` is zero (relative to
    ``|R_k| |R_{k+1}|``), i.e. the line of the edge passes through ``p``,
    or ``p`` is a vertex, that edge's term is taken as 0. This keeps the
    result finite, but it is a convention and not the limit value: for ``p``
    on the interior of an edge, the one-sided limit from a touching receiver
    includes a term of magnitude 1/2 that depends on which side ``p``
    approaches from. Evaluate at points strictly inside the receiver.
    """
    p = np.asarray(p, dtype=np.float64)
    n = np.asarray(n, dtype=np.float64)
    n = n / np.linalg.norm(n)
    R = np.asarray(polygon, dtype=np.float64) - p
    Rn = np.roll(R, -1, axis=0)
    c = np.cross(R, Rn)
    cl = np.linalg.norm(c, axis=1)
    scale = np.linalg.norm(R, axis=1) * np.linalg.norm(Rn, axis=1)
    ok = cl > 1e-12 * scale  # False also when p is a vertex (scale == 0)
    gamma = np.arctan2(cl, np.einsum("ij,ij->i", R, Rn))
    terms = np.where(ok, gamma * (c @ n) / np.where(ok, cl, 1.0), 0.0)
    return abs(float(terms.sum()) / (2.0 * np.pi))


def furnace_radiosity(rho, E):
    """Radiosity of a closed, uniform "white furnace" enclosure.

    Parameters
    ----------
    rho : float or array_like
        Uniform diffuse reflectance, in [0, 1) [dimensionless].
    E : float or array_like
        Uniform emitted exitance [W/m^2, or the caller's unit].

    Returns
    -------
    float or numpy.ndarray
        ``B = E / (1 - rho)`` [same unit as ``E``].
    """
    rho = np.asarray(rho, dtype=np.float64)
    return _result(np.asarray(E, dtype=np.float64) / (1.0 - rho))
