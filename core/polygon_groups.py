"""Triangles grouped into polygons that carry one field each.

Blender meshes are mostly quads and n-gons, while the core works on their
triangulation. A polygon holds a single set of vectors: its triangles' vectors are
related by exact parallel transport across the polygon's internal diagonals, so a
field stored once per polygon round-trips without loss.

Example: two triangles per square, grouped back into the 16 squares

>>> import numpy as np
>>> import core
>>> x, y = np.meshgrid(np.arange(5.0), np.arange(5.0), indexing="ij")
>>> V = np.c_[x.ravel(), y.ravel(), np.zeros(25)]
>>> i, j = np.meshgrid(np.arange(4), np.arange(4), indexing="ij")
>>> a = (i * 5 + j).ravel()
>>> quads = list(np.c_[a, a + 5, a + 6, a + 1])
>>> grid = core.TriMesh(V, np.r_[np.c_[a, a + 5, a + 6], np.c_[a, a + 6, a + 1]])
>>> groups = core.polygon_groups(core.FaceTangentBundle(grid), np.r_[np.arange(16), np.arange(16)])
>>> len(groups.reference), int(groups.internal.sum())
(16, 16)
"""

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ._trees import spanning_forest, sum_to_root
from .errors import FieldError


@dataclass(frozen=True, eq=False)
class PolygonGroups:
    """Grouping of a face bundle's triangles into polygons.

    Attributes
    ----------
    triangle_polygon : (nT,) int64   polygon of every triangle.
    reference : (nP,) int64          the polygon's first triangle, whose basis it uses.
    transport : (nT,) complex128     unit complex carrying a vector of the reference
                                     triangle to the triangle, across internal diagonals.
    internal : (nA,) bool            adjacencies inside a polygon.
    """

    triangle_polygon: np.ndarray
    reference: np.ndarray
    transport: np.ndarray
    internal: np.ndarray

    @property
    def n_polygons(self):
        return len(self.reference)

    def expansion(self, N):
        """(nT, nP) sparse matrix taking per-polygon power fields to triangles: y_t = tau_t^N y_p."""
        nT = len(self.triangle_polygon)
        return sp.csr_matrix(
            (self.transport ** N, (np.arange(nT), self.triangle_polygon)), shape=(nT, self.n_polygons)
        )

    def expand(self, raw_reference):
        """Per-polygon raw vectors (nP, N) in the reference triangles' bases -> (nT, N)."""
        return self.transport[:, None] * np.asarray(raw_reference)[self.triangle_polygon]

    def restrict(self, raw):
        """Triangle raw vectors (nT, N) -> those of each polygon's reference triangle (nP, N)."""
        return np.asarray(raw)[self.reference]


def polygon_groups(bundle, triangle_polygon):
    """Group the triangles of a face bundle by polygon.

    Parameters
    ----------
    bundle : FaceTangentBundle
    triangle_polygon : (nT,) int64
        Polygon ids 0..nP-1 (every id used). The triangles of one polygon must form a
        connected strip across inner edges.

    Returns
    -------
    PolygonGroups
    """
    tp = np.asarray(triangle_polygon, dtype=np.int64).ravel()
    if tp.shape != (bundle.n_spaces,):
        raise FieldError(f"Expected a polygon id per triangle ({bundle.n_spaces}), got {tp.size}.")
    n_poly = int(tp.max()) + 1 if tp.size else 0
    reference = np.full(n_poly, tp.size, dtype=np.int64)
    np.minimum.at(reference, tp, np.arange(tp.size))
    if np.any(reference == tp.size):
        raise FieldError("Polygon ids must be 0..nP-1, each used by at least one triangle.")
    adj = bundle.adjacency
    internal = tp[adj[:, 0]] == tp[adj[:, 1]]
    ids = np.flatnonzero(internal)
    parent, parent_edge = spanning_forest(bundle.n_spaces, adj[ids], roots=reference)
    if np.any((parent < 0) & (np.arange(tp.size) != reference[tp])):
        raise FieldError("The triangles of a polygon are not connected across its diagonals.")
    child = np.flatnonzero(parent >= 0)
    a = ids[parent_edge[child]]
    step = np.angle(bundle.connection[a])
    increment = np.zeros(tp.size)
    increment[child] = np.where(adj[a, 1] == child, step, -step)
    transport = np.exp(1j * sum_to_root(parent, increment))
    return PolygonGroups(tp, reference, transport, internal)
