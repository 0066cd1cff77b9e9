"""Links between elements and their refinement (host side; the kernel is in ``link_kernels``).

A link (r, s) says that element r gathers from element s: r's radiosity gains ρ_r·F_rs·B_s, F_rs
the form factor from r to s with visibility (:func:`evaluate`). Every pair of roots that may see
each other starts linked; :func:`refine` replaces a link whose estimated error is above the
threshold by four links to or from the children of the larger of its two elements (Hanrahan,
Salzman and Aupperle's BF refinement), down to ``min_area``. Storage: two int32 ids and two
float32 figures per link, so memory grows with the links, not with elements².
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import warp as wp

from raytrace.accel.accel import Accel
from raytrace.parallel import chunk_size, launch_chunked

from radiosity.hierarchy.elements import Elements
from radiosity.hierarchy.link_kernels import link_kernel

#: bytes a link takes besides its terms: receiver and source ids (int32), F, its spread and its
#: visible share (float32)
LINK_BYTES = 20


@dataclass
class Links:
    recv: np.ndarray     # (L,) int64 receiver element
    src: np.ndarray      # (L,) int64 source element
    F: np.ndarray        # (L,) float64 form factor from recv to src, with visibility
    spread: np.ndarray   # (L,) largest minus smallest point-to-element term over recv's sample points
    terms: np.ndarray    # (L, s + 3) float32 the terms at recv's sample points and corners
    seen: np.ndarray     # (L,) float32 the visible share: F over F unoccluded (1 where that is 0)

    @property
    def count(self) -> int:
        return len(self.recv)

    @property
    def nbytes(self) -> int:
        return LINK_BYTES * self.count + self.terms.nbytes

    def keep(self, mask) -> "Links":
        return Links(self.recv[mask], self.src[mask], self.F[mask], self.spread[mask], self.terms[mask],
                     self.seen[mask])

    @staticmethod
    def join(parts) -> "Links":
        return Links(*(np.concatenate([getattr(p, k) for p in parts]) for k in ("recv", "src", "F", "spread", "terms", "seen")))


def facing_pairs(el: Elements, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(recv, src) of every ordered pair of ``ids`` where some corner of each lies in front of the
    other's plane (one-sided elements; a pair that fails cannot exchange light)."""
    ids = np.asarray(ids, np.int64)
    c, n = el.corners[ids], el.normal[ids]
    off = np.einsum("ix,ix->i", c[:, 0], n)
    tol = 1e-9 * float(el.size[ids].max()) if len(ids) else 0.0
    front = np.zeros((len(ids), len(ids)), bool)        # front[i, j]: a corner of j is in front of i
    step = max(1, (1 << 22) // max(len(ids), 1))
    for s0 in range(0, len(ids), step):
        rows = slice(s0, s0 + step)
        d = np.einsum("jkx,ix->ijk", c, n[rows]) - off[rows, None, None]
        front[rows] = (d > tol).any(axis=2)
    both = front & front.T
    np.fill_diagonal(both, False)
    r, s = np.nonzero(both)
    return ids[r], ids[s]


def evaluate(el: Elements, recv: np.ndarray, src: np.ndarray, points: np.ndarray, targets: np.ndarray,
             accel: Accel, visibility: bool = True) -> Links:
    """Links (recv, src) with F and spread from :func:`link_kernel` (``points`` (N, s, 3): every
    element's sample points on its open part, where rays start; ``targets``: its sample points
    spread over all of it, where rays aim)."""
    dev = accel.device
    n = len(recv)
    if n == 0:
        z = np.zeros(0)
        return Links(np.zeros(0, np.int64), np.zeros(0, np.int64), z, z, np.zeros((0, points.shape[1] + 3), np.float32),
                     np.zeros(0, np.float32))
    local = lambda x: wp.array(accel.to_local(x), dtype=wp.vec3, device=dev)  # noqa: E731
    corners, pts, tgts = local(el.corners), local(points), local(targets)
    normals = wp.array(el.normal.astype(np.float32), dtype=wp.vec3, device=dev)
    sizes = wp.array(el.size.astype(np.float32), dtype=float, device=dev)
    r = wp.array(np.asarray(recv, np.int32), dtype=wp.int32, device=dev)
    s = wp.array(np.asarray(src, np.int32), dtype=wp.int32, device=dev)
    F = wp.zeros(n, dtype=float, device=dev)
    spread = wp.zeros(n, dtype=float, device=dev)
    terms = wp.zeros((n, points.shape[1] + 3), dtype=float, device=dev)
    seen = wp.zeros(n, dtype=float, device=dev)
    vis = int(visibility)

    def inputs(off, cnt):
        return [accel.bvh, corners, normals, pts, tgts, sizes, r, s, off, vis, F, spread, terms, seen]
    launch_chunked(link_kernel, n, inputs, dev, chunk=chunk_size(n, 64, 1024, 1 << 18))
    return Links(np.asarray(recv, np.int64), np.asarray(src, np.int64), F.numpy().astype(np.float64),
                 spread.numpy().astype(np.float64), terms.numpy(), seen.numpy())


def link_error(links: Links, rho: np.ndarray, B: np.ndarray) -> np.ndarray:
    """(L,) the oracle: ρ_r · B_s · spread, the largest channel; the radiosity by which the
    gathered light may vary over r (form-factor variation, partial visibility)."""
    return (rho[links.recv] * B[links.src] * links.spread[:, None]).max(axis=1)


def receiver_variation(el: Elements, links: Links, rho: np.ndarray, B: np.ndarray) -> np.ndarray:
    """(N,) how much the radiosity an element gathers over its own links varies over it: ρ × (the
    largest minus the smallest, over its sample points and corners, of Σ_links term·B_s), ρ·B_s
    taken as the mean of the three channels'. Links whose terms each vary little can still add up to a large variation
    (many small sources near an edge): this catches it."""
    if links.count == 0:
        return np.zeros(el.count)
    w = (rho[links.recv] * B[links.src]).mean(axis=1)       # one figure for the three channels
    G = np.stack([np.bincount(links.recv, weights=links.terms[:, j] * w, minlength=el.count)
                  for j in range(links.terms.shape[1])], 1)
    return G.max(axis=1) - G.min(axis=1)


def refine(el: Elements, links: Links, err: np.ndarray, threshold: float, min_area: float,
           receivers: np.ndarray | None = None):
    """Split the links whose ``err`` exceeds ``threshold``: each into four, to or from the children of
    the larger of its two elements (the other one when the larger is at ``min_area``; links whose
    both elements are at it stay); and every link of the elements flagged in ``receivers`` (N,)
    bool, whose ``err`` is at least the mean of that element's links', to its children. Returns
    ``(kept links, new (recv, src), refined count)``; the
    children needed are created in ``el``."""
    at_r = np.zeros(links.count, bool)
    if receivers is not None:
        # at a flagged receiver, the links whose own figure is above the mean of its links'
        cand = receivers[links.recv] & (el.area[links.recv] > min_area)
        mean = np.bincount(links.recv, weights=err, minlength=el.count) / np.maximum(
            np.bincount(links.recv, minlength=el.count), 1)
        at_r = cand & (err >= mean[links.recv])
    big = (err > threshold) | at_r
    r, s = links.recv[big], links.src[big]
    ar, as_ = el.area[r], el.area[s]
    can_r, can_s = ar > min_area, as_ > min_area
    split_r = can_r & ((ar >= as_) | ~can_s | at_r[big])
    split_s = can_s & ~split_r
    go = split_r | split_s
    el.split(np.concatenate([r[split_r], s[split_s]]))
    kr = el.children(r[split_r])                          # (n, 4)
    ks = el.children(s[split_s])
    new_r = np.concatenate([kr.ravel(), np.repeat(r[split_s], 4)])
    new_s = np.concatenate([np.repeat(s[split_r], 4), ks.ravel()])
    drop = np.zeros(links.count, bool)
    drop[np.flatnonzero(big)[go]] = True
    return links.keep(~drop), (new_r, new_s), int(go.sum())
