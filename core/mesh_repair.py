"""Repair of triangle soups (scans, exports, boolean results) into oriented 2-manifolds.

:func:`repair_mesh` takes vertex positions and triangles that :class:`TriMesh` refuses and
returns a mesh it accepts, saying in plain words what it changed. In order, it removes

- faces with indices out of range, non-finite corners, a repeated vertex or zero area
  (holes where they were);
- all but the first copy of faces on the same three vertices;
- faces beyond two at an edge: of the faces at such an edge it keeps the two whose other
  edges are shared too (a sheet rather than a fin), the larger ones among equals;

then orients every part consistently, closed parts outward (faces flipped so the volume
they enclose is positive), others as most of their area already was; gives every fan of
faces around a vertex its own copy of the vertex (surfaces touching at a point, or along
an edge where they cannot be oriented alike, are pulled apart); removes parts under
``smallest_part`` of the total area and the vertices no face uses. Holes stay as
boundaries.

Example: a fin on a tetrahedron (a fifth face on one of its edges) is removed

>>> import numpy as np
>>> import core
>>> V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1.0]])
>>> F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3], [1, 2, 4]])
>>> repair = core.repair_mesh(V, F, smallest_part=0.0)
>>> repair.mesh.n_faces, repair.mesh.euler_characteristic
(4, 2)
>>> repair.changes
['removed 1 face so that no edge has more than two (at 1 edge)', 'removed 1 vertex that no face uses']
"""

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import breadth_first_order, connected_components

from .errors import MeshError
from .trimesh import TriMesh, flat_faces, refuse_overflowing


@dataclass
class MeshRepair:
    """A repaired mesh and what was done to get it.

    Attributes
    ----------
    mesh : TriMesh
    face_origin : (nF,) int64
        The input face each face of ``mesh`` is (possibly flipped).
    vertex_origin : (nV,) int64
        The input vertex each vertex of ``mesh`` is a copy of.
    flipped : (nF,) bool
        Faces whose orientation was reversed.
    changes : list of str
        What was changed, in plain words; empty when the input was already valid.
    """

    mesh: TriMesh
    face_origin: np.ndarray
    vertex_origin: np.ndarray
    flipped: np.ndarray
    changes: list

    @property
    def message(self):
        """One sentence for a person."""
        if not self.changes:
            return "The mesh needed no repair."
        return "Repaired the mesh: " + "; ".join(self.changes) + "."


def _plural(count, word, plural=None):
    return f"{count} {word if count == 1 else (plural or word + 's')}"


def repair_mesh(V, F, smallest_part=1e-3):
    """Make an oriented 2-manifold triangle mesh of a triangle soup (see the module).

    Parameters
    ----------
    V : (nV, 3) array_like of float
    F : (nF, 3) array_like of int
    smallest_part : float
        Connected parts whose area is below this fraction of the whole are removed (scan
        debris); 0 keeps every part.

    Returns
    -------
    MeshRepair

    Raises
    ------
    MeshError
        The arrays are not vertex positions and triangles, or nothing is left.
    """
    try:
        V = np.array(V, dtype=np.float64)
        F = np.array(F)
    except (TypeError, ValueError) as error:
        raise MeshError(f"Vertex positions and face indices must be numbers: {error}.") from None
    if V.ndim != 2 or V.shape[1] != 3 or (F.size and (F.ndim != 2 or F.shape[1] != 3)):
        raise MeshError(f"Expected (n, 3) vertex positions and (m, 3) triangles, got shapes {V.shape} and {F.shape}.")
    if F.size and not np.issubdtype(F.dtype, np.integer) and not np.all(np.mod(F, 1) == 0):
        raise MeshError("Face indices must be whole numbers (positions in the vertex list); some faces have "
                        "fractional ones.")
    F = F.reshape(-1, 3).astype(np.int64)
    refuse_overflowing(V)
    changes = []
    origin = np.arange(len(F))

    def remove(bad, what):
        nonlocal F, origin
        if bad.any():
            changes.append(f"removed {_plural(int(bad.sum()), 'face')} {what}")
            F, origin = F[~bad], origin[~bad]

    remove(np.any((F < 0) | (F >= len(V)), axis=1), "with vertex indices out of range")
    finite = np.all(np.isfinite(V), axis=1)
    remove(~np.all(finite[F], axis=1), "at vertices with NaN or infinite coordinates")
    remove((F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 2] == F[:, 0]), "that use a vertex twice")
    remove(flat_faces(V, F), "of zero area")
    remove(_repeats(F), "that repeat another face")
    if not len(F):
        raise MeshError("Nothing is left of the mesh after removing its invalid faces: " + "; ".join(changes) + ".")
    edges = _Edges(F)
    crowded, words = _beyond_two_per_edge(V, edges)
    edges = edges.without(crowded)
    remove(crowded, words)

    for _ in range(8):
        if not len(F):
            raise MeshError("Nothing is left of the mesh after cutting it where it cannot be oriented.")
        flip = _orientation(V, edges)
        oriented = edges.flipped(flip)
        conflicts = _conflicting_faces(oriented)
        if not conflicts.size:
            break
        # a part that cannot be oriented: cut open at the faces a spanning tree's
        # orientation turns against a neighbour, then oriented again
        bad = np.zeros(len(F), dtype=bool)
        bad[conflicts] = True
        edges = edges.without(bad)
        remove(bad, "where the surface cannot be oriented (a Moebius-like twist)")
    else:
        raise MeshError("The surface could not be oriented consistently by removing faces.")
    edges = oriented
    if flip.any():
        changes.append(f"flipped {_plural(int(flip.sum()), 'face')} to agree with their neighbours "
                       "(closed parts facing outward)")

    F, V_origin, n_split = _split_fans(edges, len(V))
    if n_split:
        changes.append(f"split {_plural(n_split, 'vertex', 'vertices')} where separate surfaces touched")
    if smallest_part > 0:
        small = _small_parts(V, edges, smallest_part)
        if small.any():
            n_parts = len(np.unique(edges.parts[1][small]))
            changes.append(f"removed {_plural(n_parts, 'small part')} ({_plural(int(small.sum()), 'face')}, "
                           f"under {smallest_part:.2%} of the area each)")
            F, origin, flip = F[~small], origin[~small], flip[~small]
    if not len(F):
        raise MeshError("Nothing is left of the mesh after removing its small parts: " + "; ".join(changes) + ".")

    used = np.unique(F)
    unused = len(V) - len(np.unique(V_origin[used]))
    if unused:
        changes.append(f"removed {_plural(unused, 'vertex', 'vertices')} that no face uses")
    index = np.full(len(V_origin), -1, dtype=np.int64)
    index[used] = np.arange(len(used))
    vertex_origin = V_origin[used]
    mesh = TriMesh(V[vertex_origin], index[F])
    return MeshRepair(mesh, origin, vertex_origin, flip, changes)


def _repeats(F):
    """(nF,) bool: faces on the same three vertices as an earlier face."""
    S = np.sort(F, axis=1)
    n = int(F.max(initial=0)) + 1
    if n ** 3 < 2 ** 63:
        _, first = np.unique((S[:, 0] * n + S[:, 1]) * n + S[:, 2], return_index=True)
    else:
        _, first = np.unique(S, axis=0, return_index=True)
    repeat = np.ones(len(F), dtype=bool)
    repeat[first] = False
    return repeat


class _Edges:
    """The undirected edges of a list of triangles, per half-edge ``3 f + k``.

    Attributes
    ----------
    F : (nF, 3) int64
    edge : (3 nF,) int64
        Edge id of every half-edge.
    forward : (3 nF,) bool
        Whether the half-edge runs from its lower vertex id to its higher one.
    counts : (nE,) int64
        Half-edges of every edge id (0 for ids no face uses any more).
    """

    def __init__(self, F, edge=None):
        self.F = F
        start, end = F.ravel(), F[:, [1, 2, 0]].ravel()
        if edge is None:
            n = int(F.max(initial=0)) + 1
            _, edge = np.unique(np.minimum(start, end) * n + np.maximum(start, end), return_inverse=True)
        self.edge = edge.ravel()
        self.forward = start < end
        self.counts = np.bincount(self.edge)

    def without(self, faces):
        """The edges once the faces marked in ``faces`` ((nF,) bool) are removed."""
        return _Edges(self.F[~faces], self.edge.reshape(-1, 3)[~faces].ravel())

    def flipped(self, faces):
        """The edges once the faces marked in ``faces`` ((nF,) bool) are reversed."""
        F = np.where(faces[:, None], self.F[:, ::-1], self.F)
        # reversing (a, b, c) to (c, b, a) turns half-edges 0, 1, 2 into the old 1, 0, 2
        per_face = self.edge.reshape(-1, 3)
        return _Edges(F, np.where(faces[:, None], per_face[:, [1, 0, 2]], per_face).ravel())

    @cached_property
    def twins(self):
        """(k,) and (k,): the two half-edges of every edge that has exactly two faces."""
        order = np.argsort(self.edge, kind="stable")
        starts = np.r_[0, np.cumsum(self.counts)[:-1]]
        pair = np.flatnonzero(self.counts == 2)
        return order[starts[pair]], order[starts[pair] + 1]

    @cached_property
    def adjacency(self):
        """Faces across every edge with exactly two faces: (k,) first face, second face,
        and whether the two run the edge the same way (disagree on orientation)."""
        a, b = self.twins
        return a // 3, b // 3, self.forward[a] == self.forward[b]

    @cached_property
    def parts(self):
        """(number of parts, (nF,) part of every face): faces connected across edges with
        two faces."""
        f, g, _ = self.adjacency
        nF = len(self.F)
        n, labels = connected_components(sp.coo_matrix((np.ones(f.size), (f, g)), shape=(nF, nF)), directed=False)
        return n, labels


def _beyond_two_per_edge(V, edges):
    """(nF,) bool of the faces to remove so that no edge has more than two, and the words
    for it."""
    F, edge, counts = edges.F, edges.edge, edges.counts
    crowded = np.flatnonzero(counts > 2)
    remove = np.zeros(len(F), dtype=bool)
    if not crowded.size:
        return remove, ""
    area = _double_areas(V, F)
    # a face whose other edges are shared is part of a sheet; a fin's are not
    shared = np.sum((counts[edge] >= 2).reshape(-1, 3), axis=1) - 1
    h = np.flatnonzero(np.isin(edge, crowded))
    h = h[np.lexsort((-area[h // 3], -shared[h // 3], edge[h]))]  # per edge, the best face first
    bounds = np.flatnonzero(np.r_[True, edge[h][1:] != edge[h][:-1], True])
    for a, b in zip(bounds[:-1], bounds[1:]):
        faces = h[a:b] // 3
        remove[np.setdiff1d(faces, faces[:2])] = True
    # a face kept at one crowded edge may be removed at another: removing faces only
    # lowers the counts, so every edge ends with two faces at most
    return remove, f"so that no edge has more than two (at {_plural(crowded.size, 'edge')})"


def _double_areas(V, F):
    return np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1)


def _orientation(V, edges):
    """(nF,) bool: the faces to flip so that every part is oriented consistently, closed
    parts outward and open ones as most of their area was. Where a part cannot be
    oriented the flips of a spanning tree of it are returned (see
    :func:`_conflicting_faces`)."""
    F = edges.F
    nF = len(F)
    f, g, disagree = edges.adjacency
    # the orientation double cover: face f as it is (f) and flipped (f + nF)
    a = np.r_[f, f + nF]
    b = np.where(np.r_[disagree, disagree], np.r_[g + nF, g], np.r_[g, g + nF])
    _, cover = connected_components(sp.coo_matrix((np.ones(a.size), (a, b)), shape=(2 * nF, 2 * nF)), directed=False)
    n_parts, part = edges.parts
    root = np.zeros(n_parts, dtype=np.int64)
    root[part[::-1]] = np.arange(nF)[::-1]  # the first face of every part
    flip = cover[:nF] != cover[root[part]]
    orientable = cover[root] != cover[root + nF]
    for p in np.flatnonzero(~orientable):
        flip[part == p] = _tree_flips(f, g, disagree, nF, root[p])[part == p]
    # closed parts outward, open ones as most of their area
    P = V[np.where(flip[:, None], F[:, ::-1], F)]
    volume = np.bincount(part, np.einsum("ij,ij->i", P[:, 0], np.cross(P[:, 1], P[:, 2])), n_parts)
    area = _double_areas(V, F)
    kept_area = np.bincount(part, np.where(flip, -area, area), n_parts)
    open_part = np.zeros(n_parts, dtype=bool)
    open_part[part[np.flatnonzero(edges.counts[edges.edge] == 1) // 3]] = True
    turn = np.where(open_part, kept_area < 0, volume < 0) & orientable
    return flip ^ turn[part]


def _tree_flips(f, g, disagree, nF, root):
    """Flips that orient a breadth-first spanning tree from ``root`` consistently."""
    graph = sp.coo_matrix((np.r_[disagree, disagree].astype(float) + 1.0, (np.r_[f, g], np.r_[g, f])),
                          shape=(nF, nF)).tocsr()
    order, parent = breadth_first_order(graph, root, directed=False)
    flip = np.zeros(nF, dtype=bool)
    for face in order[1:]:
        flip[face] = flip[parent[face]] ^ (graph[face, parent[face]] == 2.0)
    return flip


def _conflicting_faces(edges):
    """Faces that run an edge the same way as their neighbour across it, one per such
    edge (the later one)."""
    f, g, disagree = edges.adjacency
    return np.unique(np.maximum(f, g)[disagree])


def _split_fans(edges, nV):
    """Give every fan of faces around a vertex its own vertex.

    Returns
    -------
    F : (nF, 3) int64
        With the new vertices.
    origin : (nV', ) int64
        The input vertex of every vertex (the first nV are the input's own).
    n_split : int
        Input vertices that were split.
    """
    F = edges.F
    nF = len(F)
    h, t = edges.twins
    # corner h (start of h) is at the same vertex as the corner after twin t, and back
    after = lambda x: 3 * (x // 3) + (x % 3 + 1) % 3  # noqa: E731
    rows, cols = np.r_[h, t], np.r_[after(t), after(h)]
    _, fan = connected_components(sp.coo_matrix((np.ones(rows.size), (rows, cols)), shape=(3 * nF, 3 * nF)),
                                  directed=False)
    corner_vertex = F.ravel()
    key = corner_vertex.astype(np.int64) * (3 * nF) + fan
    unique_keys, which = np.unique(key, return_inverse=True)
    vertex_of_fan = unique_keys // (3 * nF)
    is_first = np.r_[True, vertex_of_fan[1:] != vertex_of_fan[:-1]]
    new_id = np.where(is_first, vertex_of_fan, nV + np.cumsum(~is_first) - 1)
    origin = np.r_[np.arange(nV), vertex_of_fan[~is_first]]
    n_split = len(np.unique(vertex_of_fan[~is_first]))
    return new_id[which.ravel()].reshape(nF, 3), origin, n_split


def _small_parts(V, edges, fraction):
    """(nF,) bool: faces of parts under ``fraction`` of the total area."""
    area = _double_areas(V, edges.F)
    _, part = edges.parts
    return (np.bincount(part, area) < fraction * area.sum())[part]
