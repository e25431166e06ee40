"""Nearest points on triangle surfaces: the covers, trees and frames that searches cache
on a mesh, and the searches themselves (on faces, and on chosen edges).

Example: the nearest point of a tilted square to a point above it

>>> import numpy as np
>>> import core
>>> square = core.TriMesh(np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.0]]), np.array([[0, 1, 2], [0, 2, 3]]))
>>> core.closest_points(square, [[0.25, 0.5, 2.0], [3.0, 0.5, 0.0]]).tolist()
[[0.25, 0.5, 0.0], [1.0, 0.5, 0.0]]
"""

from concurrent.futures import ThreadPoolExecutor
from functools import cached_property
import os

import numpy as np
from scipy.spatial import cKDTree


def _readonly(a):
    a.flags.writeable = False
    return a


class TriangleSearch:
    """What closest-point searches cache on triangles ``V`` (n, 3), ``F`` (m, 3): a base
    of TriMesh and of the quality metrics' polygon surfaces."""

    @cached_property
    def edge_frames(self):
        """See :func:`edge_frames`."""
        return edge_frames(self.V, self.F)

    @cached_property
    def face_cover(self):
        """See :class:`FaceCover`."""
        return FaceCover(self.V, self.F)


def edge_frames(V, F):
    """(a, ab, ac, gram) of triangles: (m, 3) float64 their first corners and the edges
    from them, and (m, 3) float64 the dots ab.ab, ab.ac, ac.ac (what closest-point
    searches reuse)."""
    a = V[F[:, 0]]
    ab, ac = V[F[:, 1]] - a, V[F[:, 2]] - a
    gram = np.c_[np.einsum("ij,ij->i", ab, ab), np.einsum("ij,ij->i", ab, ac), np.einsum("ij,ij->i", ac, ac)]
    return _readonly(a), _readonly(ab), _readonly(ac), _readonly(gram)


_MOST_STEPS = 64  # lattice steps along an edge in FaceCover
_LEVELS = 2  # of reach in FaceCover.levels: to twice the median, beyond


class FaceCover:
    """Points near every triangle such that every point of a triangle lies within a
    reach of one of its own, for nearest-face searches that a long, thin or large
    triangle cannot escape (its barycenter alone can lie far from most of it).

    A triangle whose corners lie no further than 3 h from its barycenter is covered by
    its barycenter; h is the median of that distance over the mesh, or the distance in
    an equilateral triangle of the same area if less (a thin triangle's is). A larger or
    thinner one is covered by the lattice spanned by its two shortest edges cut into
    steps of at most h (up to 64 steps), over every cell that meets the triangle: every
    point of a cell lies within half its longer diagonal of a corner.

    Attributes: points (p, 3) float64; owner (p,) int64 their triangles; reach (p,)
    float64 how far from each point its triangle's points it covers may lie.
    """

    def __init__(self, V, F):
        a, ab, ac, gram = edge_frames(V, F)
        aa, bc, cc = gram.T
        radius = np.sqrt(np.maximum.reduce([aa + 2 * bc + cc, 4 * aa - 4 * bc + cc, 4 * cc - 4 * bc + aa])) / 3
        area = 0.5 * np.sqrt(np.maximum(aa * cc - bc ** 2, 0.0))
        equilateral = np.sqrt(4 * area / (3 * np.sqrt(3)))  # its radius at the same area
        h = np.maximum(np.minimum(np.median(radius) if len(F) else 1.0, equilateral), 1e-300)
        small = radius <= 3 * h
        points, owner, reach = [a[small] + (ab[small] + ac[small]) / 3], [np.flatnonzero(small)], [radius[small]]
        large = np.flatnonzero(~small)
        if large.size:
            P = V[F[large]]
            lengths = np.linalg.norm(np.roll(P, -1, axis=1) - P, axis=2)  # edge k from corner k to k + 1
            corner = (np.argmax(lengths, axis=1) + 2) % 3  # opposite the longest edge
            rows = np.arange(large.size)
            origin = P[rows, corner]
            e1, e2 = P[rows, (corner + 1) % 3] - origin, P[rows, (corner + 2) % 3] - origin
            n1 = np.clip(np.ceil(np.linalg.norm(e1, axis=1) / h[large]), 1, _MOST_STEPS).astype(np.int64)
            n2 = np.clip(np.ceil(np.linalg.norm(e2, axis=1) / h[large]), 1, _MOST_STEPS).astype(np.int64)
            s1, s2 = e1 / n1[:, None], e2 / n2[:, None]
            cell = 0.5 * np.maximum(np.linalg.norm(s1 + s2, axis=1), np.linalg.norm(s1 - s2, axis=1))
            # lattice points i s1 + j s2 at the corners of the cells that meet the
            # triangle (i / n1 + j / n2 <= 1 + 1 / n1 + 1 / n2), over a grid per shape
            for m1, m2 in np.unique(np.c_[n1, n2], axis=0):
                faces = np.flatnonzero((n1 == m1) & (n2 == m2))
                i, j = np.meshgrid(np.arange(m1 + 1), np.arange(m2 + 1), indexing="ij")
                keep = i * m2 + j * m1 <= m1 * m2 + m1 + m2
                i, j = i[keep], j[keep]
                points.append((origin[faces, None] + i[:, None] * s1[faces, None] + j[:, None] * s2[faces, None])
                              .reshape(-1, 3))
                owner.append(np.repeat(large[faces], i.size))
                reach.append(np.repeat(cell[faces], i.size))
        self.points = np.concatenate(points)
        self.owner = np.concatenate(owner).astype(np.int64)
        self.reach = np.concatenate(reach)

    @cached_property
    def levels(self):
        """[(tree, owner, reach)] the points by their reach (up to twice the median, and
        beyond): cKDTree of the level's points, (q,) int64 their triangles, float the
        level's largest reach. Where triangles are small a search then needs no more
        points than their own reach asks, however large the triangles elsewhere."""
        typical = max(float(np.median(self.reach)) if len(self.reach) else 1.0, 1e-300)
        level = np.clip(np.floor(np.log2(np.maximum(self.reach, 1e-300) / typical)), 0, _LEVELS - 1).astype(np.int64)
        return [(cKDTree(self.points[level == k]), self.owner[level == k], float(self.reach[level == k].max()))
                for k in np.unique(level)]


def closest_points(mesh, points, candidates=16, exact=False):
    """The point of a triangle surface nearest to every point.

    The nearest faces are sought among those of the ``candidates`` nearest points of the
    mesh's :class:`FaceCover` (a nearest barycenter alone can lie across a thin part of a
    coarse mesh, or far from most of a long triangle).

    Parameters
    ----------
    mesh : TriMesh or TriangleSearch
    points : (k, 3) float64
    candidates : int
    exact : bool
        Widen the search until the nearest point is certain (slower; see :func:`_closest`).

    Returns
    -------
    (k, 3) float64
    """
    return _closest(mesh, np.asarray(points, dtype=np.float64), candidates, exact)[1]


def closest_faces_and_points(mesh, points, candidates=16, exact=False):
    """The face and point of a triangle surface nearest to every point.

    Parameters
    ----------
    mesh : TriMesh or TriangleSearch
    points : (k, 3) float64
    candidates : int
    exact : bool
        As for :func:`closest_points`.

    Returns
    -------
    ((k,) int64 faces, (k, 3) float64 points)
    """
    face, foot, _ = _closest(mesh, np.asarray(points, dtype=np.float64), candidates, exact)
    return face, foot


def closest_vertex_coordinates(mesh, points, candidates=16):
    """((k,) int64 faces, ((k,) float64 v, (k,) float64 w)): the nearest point to every
    point (k, 3), as ``a + v ab + w ac`` on its face (see :func:`edge_frames`)."""
    face, _, coordinates = _closest(mesh, np.asarray(points, dtype=np.float64), candidates)
    return face, coordinates


_CHUNK = 8192  # points per batch of the closest-point search (its arrays hold some 600 floats a point)
_PARALLEL_FROM = 1024  # points from which two threads share a search
_THREADS = min(2, os.cpu_count() or 1)
_PAIRS = _CHUNK * 16  # point-face pairs per batch when the search widens


def _closest(mesh, points, candidates, exact=False):
    """((k,) int64 faces, (k, 3) float64 points, ((k,) float64 v, (k,) float64 w)): the
    nearest point of a TriMesh to every point, ``a + v ab + w ac`` on its face (see
    :func:`edge_frames`), among the faces of the nearest points of every level of the
    mesh's :class:`FaceCover` (``candidates`` in all, at least 8 a level).

    With ``exact``, a face none of whose points in a level is among them can only be
    nearer if the farthest of those lies within the distance found plus the level's
    reach; where that may be, the search widens (four times as many points) until it
    cannot, so the nearest point is certain.

    Many points are searched in parts by two threads (the tree queries and numpy's array
    operations release the GIL): 1.9x as fast for 2,600 points on a 63k-face mesh."""
    n_parts = max(-(-len(points) // _CHUNK), 2 if len(points) >= _PARALLEL_FROM else 1)
    if n_parts == 1 or _THREADS == 1:
        return _closest_part(mesh, points, candidates, exact)
    mesh.face_cover.levels, mesh.edge_frames  # computed once, before the threads share them
    bounds = np.linspace(0, len(points), n_parts + 1).astype(np.int64)
    with ThreadPoolExecutor(max_workers=_THREADS) as pool:
        parts = list(pool.map(lambda ends: _closest_part(mesh, points[ends[0]:ends[1]], candidates, exact),
                              zip(bounds[:-1], bounds[1:])))
    return (np.concatenate([f for f, _, _ in parts]), np.concatenate([q for _, q, _ in parts]),
            tuple(np.concatenate([c[i] for _, _, c in parts]) for i in range(2)))


def _closest_part(mesh, points, candidates, exact):
    """:func:`_closest` of up to ``_CHUNK`` points, in the calling thread."""
    if len(points) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros((0, 3)), (np.zeros(0), np.zeros(0))
    levels = mesh.face_cover.levels
    first = max(8, candidates // len(levels))
    found = [tree.query(points, k=min(first, len(owner))) for tree, owner, _ in levels]
    near = np.concatenate([owner[i].reshape(len(points), -1) for (_, owner, _), (_, i) in zip(levels, found)], axis=1)
    face, foot, v, w, d2 = _nearest_candidates(mesh, points, near)
    if not exact:
        return face, foot, (v, w)
    for (tree, owner, reach), (reached, _) in zip(levels, found):
        k = min(first, len(owner))
        # faces whose points are all further than the k-th lie at least that far minus
        # the reach away
        open_ = np.flatnonzero(reached.reshape(len(points), k)[:, -1] - reach < np.sqrt(d2)) if k < len(owner) else []
        while len(open_):
            k = min(4 * k, len(owner))
            step = max(1, _PAIRS // k)
            still = []
            for i in range(0, len(open_), step):
                ids = open_[i:i + step]
                reached, near = tree.query(points[ids], k=k)
                _take_nearer(mesh, points, ids, owner[near.reshape(len(ids), k)], face, foot, v, w, d2)
                if k < len(owner):
                    still.append(ids[reached.reshape(len(ids), k)[:, -1] - reach < np.sqrt(d2[ids])])
            open_ = np.concatenate(still) if still else []
    return face, foot, (v, w)


def _take_nearer(mesh, points, ids, near, face, foot, v, w, d2):
    """Where a face of ``near`` ((len(ids), c) int64, repeats allowed) holds a nearer
    point for the points ``ids``, take it into face, foot, v, w, d2 (updated in place).
    Every distinct (point, face) pair is measured once."""
    near = np.sort(near, axis=1)
    distinct = np.ones(near.shape, dtype=bool)
    distinct[:, 1:] = near[:, 1:] != near[:, :-1]
    row, col = np.nonzero(distinct)
    f, q, vv, ww, dd = _nearest_candidates(mesh, points[ids[row]], near[row, col][:, None])
    order = np.lexsort((dd, row))
    first = order[np.r_[True, row[order][1:] != row[order][:-1]]]  # each point's nearest pair
    better = dd[first] < d2[ids[row[first]]]
    first = first[better]
    at = ids[row[first]]
    face[at], foot[at], v[at], w[at], d2[at] = f[first], q[first], vv[first], ww[first], dd[first]


def _nearest_candidates(mesh, points, near):
    """The nearest point to every point (k, 3) on its candidate faces ``near`` ((k, c)
    int64): (k,) int64 faces, (k, 3) float64 points, (k,) float64 v and w (the point is
    ``a + v ab + w ac``), (k,) float64 squared distances."""
    a, ab, ac, gram = mesh.edge_frames
    a, ab, ac = a[near], ab[near], ac[near]  # (k, c, 3)
    aa, bc, cc = (gram[near, i] for i in range(3))  # ab.ab, ab.ac, ac.ac: (k, c)
    ap = points[:, None, :] - a
    d1, d2 = np.einsum("ijk,ijk->ij", ab, ap), np.einsum("ijk,ijk->ij", ac, ap)
    # the foot's coordinates (v, w) along ab and ac by the Voronoi region of p (Ericson,
    # Real-Time Collision Detection, 5.1.5), regions listed first taking precedence;
    # d3..d6 are the same dots from corners b and c
    d3, d4, d5, d6 = d1 - aa, d2 - bc, d1 - bc, d2 - cc
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    total = va + vb + vc
    total = np.where(total > 0, total, 1.0)
    t_bc = (d4 - d3) / np.maximum((d4 - d3) + (d5 - d6), 1e-300)
    regions = [  # (where, v, w)
        ((d1 <= 0) & (d2 <= 0), 0.0, 0.0),
        ((d3 >= 0) & (d4 <= d3), 1.0, 0.0),
        ((vc <= 0) & (d1 >= 0) & (d3 <= 0), d1 / np.maximum(d1 - d3, 1e-300), 0.0),
        ((d6 >= 0) & (d5 <= d6), 0.0, 1.0),
        ((vb <= 0) & (d2 >= 0) & (d6 <= 0), 0.0, d2 / np.maximum(d2 - d6, 1e-300)),
        ((va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0), 1 - t_bc, t_bc),
    ]
    v, w = vb / total, vc / total  # inside
    for where, rv, rw in reversed(regions):
        v, w = np.where(where, rv, v), np.where(where, rw, w)
    offset = ap - v[:, :, None] * ab - w[:, :, None] * ac  # p minus its foot
    squared = np.einsum("ijk,ijk->ij", offset, offset)
    nearest = np.argmin(squared, axis=1)
    rows = np.arange(len(points))
    return (near[rows, nearest], points - offset[rows, nearest], v[rows, nearest], w[rows, nearest],
            squared[rows, nearest])



def closest_on_edges(mesh, chosen, points, candidates=8):
    """(k, 3) float64 the point of the chosen input edges ((nE,) bool) nearest to every
    point (k, 3), among the ``candidates`` chosen edges with the nearest midpoints."""
    ends = mesh.EV[chosen]
    a, b = mesh.V[ends[:, 0]], mesh.V[ends[:, 1]]
    k = min(candidates, len(ends))
    near = cKDTree(0.5 * (a + b)).query(points, k=k)[1].reshape(len(points), k)
    d = b[near] - a[near]  # (k_points, k, 3)
    t = np.einsum("pkx,pkx->pk", points[:, None, :] - a[near], d) / np.maximum(np.einsum("pkx,pkx->pk", d, d), 1e-300)
    feet = a[near] + np.clip(t, 0.0, 1.0)[..., None] * d
    best = np.argmin(np.linalg.norm(feet - points[:, None, :], axis=2), axis=1)
    return feet[np.arange(len(points)), best]
