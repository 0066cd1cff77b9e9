"""Small triangles merged into patches: a finely tessellated object becomes patches of bounded size.

:func:`radiosity.patches.subdivide` cuts a triangle larger than the patch area into k² patches;
a triangle no larger than it stays whole (k = 1). Here those whole triangles (*elements*) of one
object are gathered into patches by greedy region growing over the mesh's edge adjacency
(:func:`merge_labels`): a seed takes its nearest neighbours first, as long as the patch's area
stays ≤ the patch area and every element's normal is within :data:`MAX_GROUP_ANGLE_DEG` of the
seed's. A 20,480-triangle icosphere becomes about (its area / the patch area) patches instead of
20,480; a flat scene of big triangles keeps exactly the patches it had (nothing is merged unless
two elements of one object share an edge and fit together).

The elements are kept for the geometry (``ScenePatches.elements``, ``ScenePatches.element_patch``):

* sample points are drawn area-weighted over a patch's elements (:func:`sample_points`), each with
  its own element's normal (:func:`point_elements`);
* Monte Carlo rays that land on an element count for its patch; a curved patch may see itself
  (F_ii > 0 inside a sphere), so a merged patch keeps its diagonal;
* the bake and the two-pass render draw the elements, each with its patch's value
  (:func:`element_view`), so a vertex gets the radiosity of the patches around it as before; the
  point, spot and directional lights' first bounce is each element's own (computed per element,
  ``RadiositySolution.element_radiance``), so their shading stays smooth across a curved patch.

A merged patch's ``corners``, ``triangle`` are those of its largest element (its ray offset scales
with that element's size), ``normal`` the area-weighted mean, ``centroid`` the area centroid.
"""
from __future__ import annotations

import heapq

import numpy as np

#: Every element of a merged patch has its normal within this angle of the patch's first element.
MAX_GROUP_ANGLE_DEG = 30.0
#: Only triangles of at most this share of the patch area are merged (finely tessellated
#: surfaces: a merged patch holds about 1/share triangles or more). A few big triangles stay
#: patches with analytic form factors: merged, the classic box's lamp at 20,000 mm² patches (two
#: triangles) became one shot row and its energy balance 12.5 % off, and the sides of a lamp
#: housing (0.6 × 0.1 m, two triangles each at 0.2 m² patches) left the nearly buried face beside
#: them a row sum of 0.03 (its one open point's shot row, against the analytic kernel's 1).
MERGE_MAX_SHARE = 0.125
#: An object is merged only where it has at least this many such triangles: a few small ones gain
#: a few patches at most, and a merged patch's entries from unmerged ones come from shot rays,
#: which a small patch far from most of them rarely receives (a 1e-2 square on the edge of a unit
#: plate, merged into one patch, got A·F = 0 from the plate against 5e-5 back).
MERGE_MIN_ELEMENTS = 16
#: Vertex positions are matched on this grid (relative to the bounding-box diagonal) to find the
#: edges two triangles share (meshes split their vertices at UV seams and creases).
_QUANT = 1e-9

# R2 low-discrepancy sequence, as radiosity.patches.Patches.sample_points draws it
_PLASTIC = 1.324717957244746025960908854
_R2_ALPHA = np.array([1.0 / _PLASTIC, 1.0 / _PLASTIC ** 2])


def _neighbours(corners: np.ndarray):
    """CSR ``(start, adjacent)`` of the elements (E, 3, 3) that share an edge with each."""
    E = len(corners)
    pos = corners.reshape(-1, 3)
    lo = pos.min(axis=0)
    diag = float(np.linalg.norm(pos.max(axis=0) - lo)) or 1.0
    _, vid = np.unique(np.round((pos - lo) / (diag * _QUANT)).astype(np.int64), axis=0, return_inverse=True)
    vid = vid.reshape(E, 3)
    a = vid.reshape(-1)
    b = np.roll(vid, -1, axis=1).reshape(-1)
    key = np.minimum(a, b) * (int(vid.max()) + 1) + np.maximum(a, b)
    owner = np.repeat(np.arange(E), 3)
    order = np.argsort(key, kind="stable")
    key, owner = key[order], owner[order]
    same = np.flatnonzero(key[1:] == key[:-1])            # consecutive edges with one key: shared
    src = np.concatenate([owner[same], owner[same + 1]])
    dst = np.concatenate([owner[same + 1], owner[same]])
    keep = src != dst
    src, dst = src[keep], dst[keep]
    order = np.argsort(src, kind="stable")
    start = np.concatenate([[0], np.cumsum(np.bincount(src, minlength=E))])
    return start, dst[order]


def mergeable(triangle, area, max_area: float) -> np.ndarray:
    """(E,) bool: elements that may merge: a whole scene triangle (``triangle`` (E,) its id, shared
    by the k² parts of a cut one) of area ≤ ``MERGE_MAX_SHARE`` × ``max_area``."""
    whole = np.bincount(triangle, minlength=int(triangle.max()) + 1)[triangle] == 1
    return whole & (np.asarray(area) <= MERGE_MAX_SHARE * float(max_area))


def merge_labels(corners, normals, areas, mergeable, max_area: float,
                 max_angle_deg: float = MAX_GROUP_ANGLE_DEG) -> np.ndarray:
    """(E,) patch label of each element (labels 0…P−1, numbered by each patch's first element).

    Elements ``mergeable`` (E,) bool (whole triangles of one object) grow into patches: each
    unlabelled element in index order seeds a patch, which takes unlabelled mergeable neighbours
    (shared edge) nearest to the seed's centroid first, while the patch's area stays ≤
    ``max_area`` and the neighbour's unit normal is within ``max_angle_deg`` of the seed's. The
    other elements are a patch each.
    """
    corners = np.asarray(corners, np.float64)
    E = len(corners)
    label = np.full(E, -1, np.int64)
    if E == 0:
        return label
    start, adj = _neighbours(corners)
    cen = corners.mean(axis=1)
    cos_max = np.cos(np.radians(max_angle_deg)) - 1e-12
    limit = float(max_area) * (1.0 + 1e-9)
    n = 0
    for seed in range(E):
        if label[seed] >= 0:
            continue
        label[seed] = n
        if mergeable[seed]:
            total = areas[seed]
            heap = [(float(((cen[e] - cen[seed]) ** 2).sum()), int(e)) for e in adj[start[seed]:start[seed + 1]]]
            heapq.heapify(heap)
            while heap:
                _, e = heapq.heappop(heap)
                if (label[e] >= 0 or not mergeable[e] or total + areas[e] > limit
                        or float(normals[e] @ normals[seed]) < cos_max):
                    continue
                label[e] = n
                total += areas[e]
                for f in adj[start[e]:start[e + 1]]:
                    if label[f] < 0:
                        heapq.heappush(heap, (float(((cen[f] - cen[seed]) ** 2).sum()), int(f)))
        n += 1
    return _absorb_leftovers(label, adj, start, areas, normals, mergeable, limit, cos_max)


def _absorb_leftovers(label, adj, start, areas, normals, mergeable, limit, cos_max):
    """A mergeable element left alone (its neighbours' patches were full when it seeded) joins the
    smallest neighbouring patch it fits in (area, and normal within the angle of that patch's
    first element); labels renumbered by first element."""
    n = int(label.max()) + 1
    total = np.bincount(label, weights=areas, minlength=n)
    size = np.bincount(label, minlength=n)
    first = np.full(n, -1)
    first[label[::-1]] = np.arange(len(label))[::-1]
    for e in np.flatnonzero(mergeable & (size[label] == 1)):
        best = -1
        for f in adj[start[e]:start[e + 1]]:
            g = label[f]
            if (g != label[e] and mergeable[f] and total[g] + areas[e] <= limit
                    and float(normals[e] @ normals[first[g]]) >= cos_max and (best < 0 or total[g] < total[best])):
                best = g
        if best >= 0:
            total[best] += areas[e]
            size[label[e]] -= 1
            label[e] = best
    _, label = np.unique(label, return_inverse=True)
    order = np.full(int(label.max()) + 1, -1)
    order[label[::-1]] = np.arange(len(label))[::-1]          # first element of each label
    rank = np.empty_like(order)
    rank[np.argsort(order, kind="stable")] = np.arange(len(order))
    return rank[label.reshape(-1)]


def grouped(el, label):
    """The patches of elements ``el`` (a ``ScenePatches``) merged by ``label`` (E,): a
    ``ScenePatches`` of the same type with ``elements`` = ``el`` and ``element_patch`` = ``label``
    (module docstring for what its fields hold)."""
    P = int(label.max()) + 1
    area = np.bincount(label, weights=el.area, minlength=P)
    wsum = lambda x: np.stack([np.bincount(label, weights=el.area * x[:, c], minlength=P)  # noqa: E731
                               for c in range(x.shape[1])], 1)
    normal = wsum(el.normal)
    normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-300)
    # the largest element of each patch: sort by (patch, -area), first of each patch
    order = np.lexsort((-el.area, label))
    first = order[np.concatenate([[True], label[order][1:] != label[order][:-1]])]
    return type(el)(corners=el.corners[first], area=area, normal=normal, centroid=wsum(el.centroid) / area[:, None],
                    object=el.object[first], material=el.material[first], triangle=el.triangle[first],
                    max_area=el.max_area, elements=el, element_patch=label)


def _members(pt):
    """CSR ``(start, members)`` of each patch's elements, in element order."""
    order = np.argsort(pt.element_patch, kind="stable")
    start = np.concatenate([[0], np.cumsum(np.bincount(pt.element_patch, minlength=pt.count))])
    return start, order


def sample_points(pt, n: int, rng, elements: bool = False):
    """(P, n, 3) points uniform by area over each merged patch's elements: the R2 sequence with a
    random rotation per patch (as ``radiosity.patches.Patches.sample_points``), its first
    coordinate choosing the element by the patch's cumulative area and then reused, rescaled, on
    that element (so a patch of one element gets the points that function gives). With
    ``elements``, ``(points, ids)``: also the (P, n) element each point was drawn on, which
    :func:`point_elements` would otherwise search for."""
    start, members = _members(pt)
    el = pt.elements
    base = np.arange(int(n))[:, None] * _R2_ALPHA
    r = np.mod(base[None] + rng.random((pt.count, 1, 2)), 1.0)          # (P, n, 2)
    a = el.area[members]
    cum = np.cumsum(a)
    lo = cum[start[:-1]] - a[start[:-1]]                                  # the area before each patch
    pick = lo[:, None] + r[..., 0] * pt.area[:, None]                     # (P, n) in cum's scale
    k = np.searchsorted(cum, pick, side="right")
    k = np.clip(k, start[:-1, None], start[1:, None] - 1)
    r0 = np.clip((pick - (cum[k] - a[k])) / np.maximum(a[k], 1e-300), 0.0, 1.0)
    s = np.sqrt(r0)
    u, v = 1.0 - s, r[..., 1] * s
    ids = members[k]
    c = el.corners[ids]                                                   # (P, n, 3, 3)
    pts = u[..., None] * c[..., 0, :] + v[..., None] * c[..., 1, :] + (1.0 - u - v)[..., None] * c[..., 2, :]
    return (pts, ids) if elements else pts


def point_elements(pt, points: np.ndarray) -> np.ndarray:
    """(P, s) the element each sample point (P, s, 3) of a merged patch lies on (the nearest of
    its patch's elements: plane distance plus how far outside the triangle)."""
    points = np.asarray(points, np.float64)
    P, s = points.shape[:2]
    start, members = _members(pt)
    out = np.repeat(members[start[:-1], None], s, axis=1)                # one element: that one
    many = np.flatnonzero(np.diff(start) > 1)
    if len(many) == 0:
        return out
    M = int(np.diff(start)[many].max())
    step = max(1, (1 << 20) // (s * M))
    for c in range(0, len(many), step):
        rows = many[c:c + step]
        out[rows] = _nearest(pt.elements, points[rows], start[rows], start[rows + 1], members, M)
    return out


def _nearest(el, points, first, stop, members, M):
    """(m, s) the nearest element to each point among members[first:stop] of its row."""
    s = points.shape[1]
    ids = members[np.minimum(first[:, None] + np.arange(M)[None], stop[:, None] - 1)]   # (m, M), padded
    tri = el.corners[ids]                                                 # (m, M, 3, 3)
    a, e1, e2 = tri[..., 0, :], tri[..., 1, :] - tri[..., 0, :], tri[..., 2, :] - tri[..., 0, :]
    d = points[:, :, None, :] - a[:, None]                                # (m, s, M, 3)
    d11, d12, d22 = (e1 * e1).sum(-1), (e1 * e2).sum(-1), (e2 * e2).sum(-1)
    det = np.maximum(d11 * d22 - d12 * d12, 1e-300)[:, None]
    p1, p2 = (d * e1[:, None]).sum(-1), (d * e2[:, None]).sum(-1)
    v = (d22[:, None] * p1 - d12[:, None] * p2) / det
    w = (d11[:, None] * p2 - d12[:, None] * p1) / det
    u = 1.0 - v - w
    size = np.sqrt(np.maximum(d11, d22))[:, None]
    plane = np.abs((d * el.normal[ids][:, None]).sum(-1))
    score = plane + size * (np.maximum(-u, 0) + np.maximum(-v, 0) + np.maximum(-w, 0))
    best = np.argmin(score, axis=2)                                       # (m, s)
    return np.take_along_axis(np.repeat(ids[:, None, :], s, 1), best[..., None], axis=2)[..., 0]


def point_normals(pt, points: np.ndarray) -> np.ndarray:
    """(P, s, 3) the unit normal at each sample point: its patch's, or for merged patches its
    element's (:func:`point_elements`)."""
    points = np.asarray(points)
    if getattr(pt, "elements", None) is None:
        return np.repeat(pt.normal[:, None], points.shape[1], axis=1)
    return pt.elements.normal[point_elements(pt, points)]


def element_view(pt, *per_patch):
    """``(elements, arrays…, share)``: the triangles to draw a solution on and each per-patch
    array (P, …) given per element, with ``share`` (E,) each element's part of its patch's area;
    ``(pt, arrays…, ones)`` when nothing is merged."""
    if getattr(pt, "elements", None) is None:
        return (pt, *per_patch, np.ones(pt.count))
    ep = pt.element_patch
    return (pt.elements, *[np.asarray(x)[ep] for x in per_patch], pt.elements.area / pt.area[ep])
