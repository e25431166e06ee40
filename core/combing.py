"""Combing a matched field, and cutting a mesh to a disc through its singularities."""

from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from ._trees import spanning_forest, sum_to_root
from .errors import FieldError, UnsupportedError
from .matching import principal_matching


def combing(field, preferred=None):
    """Re-index the vectors of every tangent space so that the matching vanishes on a
    spanning forest of the spaces; what remains non-zero are the seams.

    Parameters
    ----------
    field : CartesianField
        Raw (or convertible) field; matched with :func:`principal_matching` if it has no
        matching yet.
    preferred : (nA,) bool, optional
        Adjacencies to keep off the seams where possible (e.g. ``PolygonGroups.internal``).

    Returns
    -------
    combed : CartesianField
        Raw field, vectors still counter-clockwise, with the new matching in [0, N) and
        the same effort and singularities.
    seams : (nA,) bool
        Adjacencies whose matching is not zero (for face bundles,
        ``bundle.inner_edges[seams]`` are the mesh edges).
    """
    if field.matching is None:
        field = principal_matching(field)
    bundle = field.bundle
    N = field.N
    adjacency = bundle.adjacency
    parent, parent_edge = spanning_forest(bundle.n_spaces, adjacency, preferred=preferred)
    child = np.flatnonzero(parent >= 0)
    e = parent_edge[child]
    forward = adjacency[e, 1] == child
    increment = np.zeros(bundle.n_spaces, dtype=np.int64)
    increment[child] = np.where(forward, field.matching[e], -field.matching[e])
    shift = sum_to_root(parent, increment) % N
    index = (np.arange(N)[None, :] + shift[:, None]) % N
    raw = np.take_along_axis(field.raw, index, axis=1)
    matching = (field.matching + shift[adjacency[:, 0]] - shift[adjacency[:, 1]]) % N
    combed = replace(field, kind="raw", data=raw, matching=matching)
    return combed, matching != 0


@dataclass(frozen=True, eq=False)
class CutMesh:
    """A mesh cut open along some edges.

    Attributes
    ----------
    V : (nVc, 3) float64      positions of the cut mesh's vertices.
    F : (nF, 3) int64         faces, one for one with the original faces.
    to_original : (nVc,) int64 original vertex of every cut vertex.
    cut_edges : (nE,) bool    original edges along which the mesh was cut.
    """

    V: np.ndarray
    F: np.ndarray
    to_original: np.ndarray
    cut_edges: np.ndarray


def cut_mesh_with_singularities(mesh, singular_vertices, keep_edges=None):
    """Cut a mesh into topological discs, one per component, through the given vertices.

    The cut graph is the complement of a dual spanning forest, pruned of every dangling
    branch that does not end at a singular vertex or a boundary; so each component is
    cut along its homology loops plus paths joining its singularities (and boundaries).

    Parameters
    ----------
    mesh : TriMesh
    singular_vertices : (k,) int64
    keep_edges : (nE,) bool, optional
        Inner edges not to cut where possible (e.g. the diagonals inside polygons).

    Returns
    -------
    CutMesh
    """
    singular_vertices = np.asarray(singular_vertices, dtype=np.int64).ravel()
    nV = len(mesh.V)
    if singular_vertices.size and (singular_vertices.min() < 0 or singular_vertices.max() >= nV):
        raise FieldError(f"Singular vertices must be in 0..{nV - 1}.")
    inner = mesh.inner_edges
    nF = mesh.n_faces
    preferred = None if keep_edges is None else np.asarray(keep_edges, dtype=bool)[inner]
    parent, parent_edge = spanning_forest(nF, mesh.EF[inner], preferred=preferred)
    crossed = np.zeros(mesh.n_edges, dtype=bool)
    crossed[inner[parent_edge[parent_edge >= 0]]] = True
    candidate = np.flatnonzero(~crossed)  # inner edges off the dual forest, plus boundary edges

    terminal = np.zeros(nV, dtype=bool)
    terminal[singular_vertices] = True
    terminal[mesh.is_boundary_vertex] = True
    EV = mesh.EV[candidate]
    tree_parent, tree_edge = spanning_forest(nV, EV, roots=np.flatnonzero(terminal))
    in_tree = np.zeros(candidate.size, dtype=bool)
    in_tree[tree_edge[tree_edge >= 0]] = True
    closing = ~in_tree
    terminal[EV[closing].ravel()] = True
    # A closed genus-0 component with fewer than two terminals would get no cut (or one
    # edge, which splits no vertex): cut a path of at least two edges from its root.
    comp = mesh.vertex_component
    n_terminals = np.bincount(comp[terminal & mesh.is_referenced], minlength=mesh.n_components)
    if np.any(n_terminals <= 1):
        depth = sum_to_root(tree_parent, np.ones(nV, dtype=np.int64))
        for c in np.flatnonzero(n_terminals <= 1):
            nodes = np.flatnonzero(comp == c)
            terminal[nodes[tree_parent[nodes] < 0]] = True
            terminal[nodes[np.argmax(depth[nodes])]] = True

    keep_tree = _edges_towards_terminals(tree_parent, terminal)
    keep = closing.copy()
    child = np.flatnonzero(keep_tree)
    keep[tree_edge[child]] = True
    cut = np.zeros(mesh.n_edges, dtype=bool)
    cut[candidate[keep]] = True
    cut &= ~mesh.is_boundary_edge
    return _cut_along(mesh, cut)


def _edges_towards_terminals(parent, terminal):
    """(n,) bool: whether the tree edge above each node leads to a terminal below it
    (the node or one of its descendants is a terminal). Level by level, deepest first."""
    depth = sum_to_root(parent, np.ones(parent.size, dtype=np.int64))
    order = np.argsort(-depth, kind="stable")
    below = terminal.copy()
    sorted_depth = depth[order]
    starts = np.flatnonzero(np.r_[True, sorted_depth[1:] != sorted_depth[:-1]])
    ends = np.r_[starts[1:], order.size]
    for s, t in zip(starts, ends):
        nodes = order[s:t]
        nodes = nodes[below[nodes] & (parent[nodes] >= 0)]
        below[parent[nodes]] = True
    return below & (parent >= 0)


def _cut_along(mesh, cut):
    """Split the vertices of ``mesh`` along the edges where ``cut`` is True."""
    nF = mesh.n_faces
    h = np.flatnonzero(mesh.twin >= 0)
    h = h[~cut[mesh.FE.ravel()[h]]]
    t = mesh.twin[h]
    next_in_twin = 3 * (t // 3) + (t % 3 + 1) % 3
    graph = sp.coo_matrix((np.ones(h.size), (h, next_in_twin)), shape=(3 * nF, 3 * nF))
    _, wedge = connected_components(graph, directed=False)
    used, F_cut = np.unique(wedge, return_inverse=True)
    F_cut = F_cut.reshape(nF, 3).astype(np.int64)
    to_original = np.empty(used.size, dtype=np.int64)
    to_original[F_cut.ravel()] = mesh.F.ravel()
    return CutMesh(mesh.V[to_original], F_cut, to_original, cut)


def cut_mesh_with_field_singularities(field, keep_edges=None):
    """:func:`cut_mesh_with_singularities` through the singularities of a face-based field."""
    if field.bundle.element_kind != "face":
        raise UnsupportedError("Cutting through singularities needs a face-based field.")
    if field.sing_local_cycles is None:
        field = principal_matching(field)
    return cut_mesh_with_singularities(field.bundle.mesh, field.sing_local_cycles, keep_edges)
