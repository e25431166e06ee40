"""Integer isolines of per-vertex functions as polylines (for drawing, not meshing).

In every triangle the level ``f = k`` of a linear function is a segment between two
edges. Segments are oriented with the gradient on their left, so that neighbouring
triangles agree, then chained through their shared edge points into polylines; closed
isolines come out as closed polylines (first point repeated at the end).

Example: the integer levels of x - 1/2 on a grid, four straight lines across it

>>> import numpy as np
>>> import core
>>> x, y = np.meshgrid(np.arange(5.0), np.arange(5.0), indexing="ij")
>>> V = np.c_[x.ravel(), y.ravel(), np.zeros(25)]
>>> i, j = np.meshgrid(np.arange(4), np.arange(4), indexing="ij")
>>> a = (i * 5 + j).ravel()
>>> quads = list(np.c_[a, a + 5, a + 6, a + 1])
>>> grid = core.TriMesh(V, np.r_[np.c_[a, a + 5, a + 6], np.c_[a, a + 6, a + 1]])
>>> lines = core.isoline_polylines(grid.V, grid.F, grid.V[:, 0] - 0.5)
>>> sorted({round(float(x), 9) for line in lines for x in line[:, 0]})
[0.5, 1.5, 2.5, 3.5]
"""

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from ._trees import distance_to_end
from .errors import FieldError


def isoline_polylines(V, F, values, spacing=1.0):
    """Polylines of the levels ``values = k * spacing`` (k integer) on a triangle mesh.

    Parameters
    ----------
    V : (nV, 3) float64
    F : (nF, 3) int64
        Consistently oriented.
    values : (nV,) float64
        The function at the vertices.
    spacing : float
        Distance between drawn levels.

    Returns
    -------
    list of (m, 3) float64
        One polyline per isoline piece.
    """
    V, F = np.asarray(V, dtype=np.float64), np.asarray(F, dtype=np.int64)
    f = np.asarray(values, dtype=np.float64) / float(spacing)
    if f.shape != (len(V),) or not np.all(np.isfinite(f)):
        raise FieldError("Give one finite value per vertex.")
    # levels never pass exactly through a vertex: nudge values sitting on one
    f = np.where(np.abs(f - np.rint(f)) < 1e-9, f + 1e-9, f)
    # every corner-to-corner edge (a, b) of every triangle, and the levels it crosses
    a, b = F, np.roll(F, -1, axis=1)  # (nF, 3): edge k goes from corner k to corner k + 1
    lo, hi = np.minimum(f[a], f[b]), np.maximum(f[a], f[b])
    first, last = np.ceil(lo), np.floor(hi)
    tri_lo, tri_hi = np.ceil(f[F].min(axis=1)), np.floor(f[F].max(axis=1))
    count = np.maximum(tri_hi - tri_lo + 1, 0).astype(np.int64)
    tri = np.repeat(np.arange(len(F)), count)
    level = tri_lo[tri] + (np.arange(tri.size) - np.repeat(np.cumsum(count) - count, count))
    # in each (triangle, level), exactly two of the three edges cross the level
    crosses = (first[tri] <= level[:, None]) & (level[:, None] <= last[tri])  # (s, 3)
    keep = crosses.sum(axis=1) == 2
    tri, level, crosses = tri[keep], level[keep], crosses[keep]
    e0 = np.argmax(crosses, axis=1)
    e1 = 2 - np.argmax(crosses[:, ::-1], axis=1)
    va, vb = a[tri], b[tri]

    def point(e):
        i, j = va[np.arange(tri.size), e], vb[np.arange(tri.size), e]
        t = (level - f[i]) / (f[j] - f[i])
        return V[i] + t[:, None] * (V[j] - V[i]), np.minimum(i, j) * len(V) + np.maximum(i, j)

    p0, k0 = point(e0)
    p1, k1 = point(e1)
    # orient: the gradient on the left, i.e. (p1 - p0) x grad f along the normal
    c0, c1, c2 = V[F[tri, 0]], V[F[tri, 1]], V[F[tri, 2]]
    normal = np.cross(c1 - c0, c2 - c0)
    fa, fb, fc = f[F[tri, 0]], f[F[tri, 1]], f[F[tri, 2]]
    grad = (np.cross(normal, c2 - c1) * fa[:, None] + np.cross(normal, c0 - c2) * fb[:, None]
            + np.cross(normal, c1 - c0) * fc[:, None])
    flip = np.einsum("ij,ij->i", np.cross(normal, p1 - p0), grad) < 0
    p0, p1 = np.where(flip[:, None], p1, p0), np.where(flip[:, None], p0, p1)
    k0, k1 = np.where(flip, k1, k0), np.where(flip, k0, k1)
    if tri.size == 0:
        return []
    # chain: the next segment starts where this one ends (same edge, same level)
    levels = np.unique(level, return_inverse=True)[1]
    start_key, end_key = k0 * (levels.max() + 1) + levels, k1 * (levels.max() + 1) + levels
    order = np.argsort(start_key, kind="stable")
    pos = np.searchsorted(start_key[order], end_key)
    pos = np.minimum(pos, order.size - 1)
    nxt = np.where(start_key[order[pos]] == end_key, order[pos], -1)
    n = tri.size
    # break every closed chain once, at its smallest segment
    has = nxt >= 0
    graph = coo_matrix((np.ones(has.sum()), (np.flatnonzero(has), nxt[has])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    open_chain = np.zeros(label.max() + 1, dtype=bool)
    open_chain[label[~has]] = True
    smallest = np.full(label.max() + 1, n, dtype=np.int64)
    np.minimum.at(smallest, label, np.arange(n))
    closed = ~open_chain[label]
    cut = closed & has & (nxt == smallest[label])
    nxt = np.where(cut, -1, nxt)
    distance, end = distance_to_end(nxt)
    order = np.lexsort((-distance, end))
    breaks = np.flatnonzero(np.diff(end[order])) + 1
    lines = []
    for chain in np.split(order, breaks):
        points = np.concatenate([p0[chain], p1[chain[-1:]]])
        lines.append(points)
    return lines
