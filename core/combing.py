"""Combing a matched field, and cutting a mesh to a disc through its singularities.

Example: combed, bumpy's field matches identically off the seams; cut, its mesh is a disc

>>> import numpy as np
>>> import core
>>> bumpy = core.read_mesh("../shared/data/bumpy.off")
>>> mesh = core.TriMesh(bumpy.V, bumpy.F)
>>> bundle = core.FaceTangentBundle(mesh)
>>> field = core.CartesianField.from_extrinsic(bundle, core.read_raw_field("../shared/data/bumpy.rawfield")[1])
>>> matched = core.principal_matching(field)
>>> combed, seams = core.combing(matched)
>>> bool(np.all(combed.matching[~seams] == 0))
True
>>> cut = core.cut_mesh_with_field_singularities(matched)
>>> core.TriMesh(cut.V, cut.F).euler_characteristic
1
"""

from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components, dijkstra

from ._trees import edge_ids, minimum_spanning_forest, spanning_forest, sum_to_root
from .errors import FieldError, UnsupportedError
from .matching import principal_matching
from .trimesh import position_hash


def combing(field, preferred=None, tree=None):
    """Re-index the vectors of every tangent space so that the matching vanishes on a
    spanning forest of the spaces; what remains non-zero are the seams.

    Parameters
    ----------
    field : CartesianField
        Raw (or convertible) field; matched with :func:`principal_matching` if it has no
        matching yet.
    preferred : (nA,) bool, optional
        Adjacencies to keep off the seams where possible (e.g. ``PolygonGroups.internal``).
    tree : (nA,) bool, optional
        The spanning forest to comb along. By default, for a face-based field, the dual
        forest of :func:`cut_graph` through the field's singularities, so that the seams
        lie on :func:`cut_mesh_with_field_singularities`' cut; breadth-first otherwise.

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
    if tree is None and bundle.element_kind == "face":
        keep = None
        if preferred is not None:
            keep = np.zeros(bundle.mesh.n_edges, dtype=bool)
            keep[bundle.inner_edges[np.asarray(preferred, dtype=bool)]] = True
        tree = cut_graph(bundle.mesh, field.sing_local_cycles, keep)[1][bundle.inner_edges]
    parent, parent_edge = spanning_forest(bundle.n_spaces, adjacency, preferred=preferred if tree is None else tree)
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
    dual_tree : (nE,) bool or None
                              inner edges crossed by the dual spanning forest the cut
                              complements (combing along it puts every seam on the cut);
                              None for cuts made otherwise (subdivided ones).
    """

    V: np.ndarray
    F: np.ndarray
    to_original: np.ndarray
    cut_edges: np.ndarray
    dual_tree: np.ndarray = None


def cut_graph(mesh, singular_vertices, keep_edges=None):
    """Where to cut a mesh into discs through the given vertices, chosen by length.

    The terminals are the singular vertices and the boundary (a component with neither
    gets the vertex nearest its centroid). A shortest-path forest T grows from them; the
    dual forest is a maximum spanning forest over the edges off T, weighted by the length
    of the path through each edge back to the terminals. The edges left off both join
    the terminals' regions as briefly as the mesh allows (a Steiner tree in the manner
    of Mehlhorn) and close the shortest loops around the handles (in the manner of
    Erickson and Whittlesey); with T's paths from their ends they are the cut. Nothing
    depends on how the faces or vertices are numbered: lengths that tie (on regular
    meshes) are told apart by a tiny perturbation that depends on the edge's position.

    Parameters
    ----------
    mesh : TriMesh
    singular_vertices : (k,) int64
    keep_edges : (nE,) bool, optional
        Inner edges not to cut where possible (e.g. the diagonals inside polygons).

    Returns
    -------
    cut : (nE,) bool
        Inner edges to cut along.
    dual_tree : (nE,) bool
        Inner edges the dual forest crosses; every other inner edge is cut or dangles
        from the cut without reaching a terminal.
    """
    singular_vertices = np.asarray(singular_vertices, dtype=np.int64).ravel()
    nV, nE = len(mesh.V), mesh.n_edges
    if singular_vertices.size and (singular_vertices.min() < 0 or singular_vertices.max() >= nV):
        raise FieldError(f"Singular vertices must be in 0..{nV - 1}.")
    EV = mesh.EV
    length = np.linalg.norm(mesh.V[EV[:, 1]] - mesh.V[EV[:, 0]], axis=1)
    cost = length * (1.0 + 1e-7 * position_hash(mesh, 0.5 * (mesh.V[EV[:, 0]] + mesh.V[EV[:, 1]])))
    keep = np.zeros(nE, dtype=bool) if keep_edges is None else np.asarray(keep_edges, dtype=bool)
    if np.any(keep):
        cost = cost + keep * length.sum()  # crossed only where nothing else reaches

    terminal = np.zeros(nV, dtype=bool)
    terminal[singular_vertices] = True
    terminal[mesh.is_boundary_vertex] = True
    terminal &= mesh.is_referenced
    comp = mesh.vertex_component
    n_comp = mesh.n_components
    lacking = np.bincount(comp[terminal], minlength=n_comp) == 0
    if np.any(lacking):
        terminal[nearest_to_centroids(mesh, lacking[comp])[lacking]] = True
    graph = sp.csr_matrix((cost, (EV[:, 0], EV[:, 1])), shape=(nV, nV))
    distance, predecessor, _ = dijkstra(graph, directed=False, indices=np.flatnonzero(terminal),
                                        return_predecessors=True, min_only=True)
    parent = np.where(predecessor >= 0, predecessor, -1).astype(np.int64)
    parent_edge = np.full(nV, -1, dtype=np.int64)
    child = np.flatnonzero(parent >= 0)
    parent_edge[child] = edge_ids(EV, child, parent[child], nV)
    on_paths = np.zeros(nE, dtype=bool)
    on_paths[parent_edge[child]] = True

    inner = mesh.inner_edges
    through = distance[EV[inner, 0]] + distance[EV[inner, 1]] + cost[inner]
    # the dual forest takes the kept edges first, then the longest paths through; never T
    weight = np.where(on_paths[inner], 4.0, np.where(keep[inner], 1.0, 3.0 - through / through.max(initial=1.0)))
    crossed = minimum_spanning_forest(mesh.n_faces, mesh.EF[inner], weight)
    dual_tree = np.zeros(nE, dtype=bool)
    dual_tree[inner[crossed]] = True
    left_off = np.zeros(nE, dtype=bool)
    left_off[inner[~crossed & ~on_paths[inner]]] = True

    ends = terminal.copy()
    ends[EV[left_off].ravel()] = True
    # A closed genus-0 component with one terminal would be left uncut: cut it along the
    # path to the vertex farthest from that terminal.
    n_ends = np.bincount(comp[ends], minlength=n_comp)
    for c in np.flatnonzero(n_ends <= 1):
        nodes = np.flatnonzero((comp == c) & mesh.is_referenced)
        ends[nodes[np.argmax(distance[nodes])]] = True
    cut = left_off
    cut[parent_edge[_edges_towards_terminals(parent, ends)]] = True
    return cut, dual_tree


def nearest_to_centroids(mesh, candidates):
    """(n_components,) int64: per component, the candidate vertex ((nV,) bool) nearest
    the centroid of its vertices; -1 where a component has no candidate."""
    comp = mesh.vertex_component
    used = np.flatnonzero(mesh.is_referenced)
    count = np.bincount(comp[used], minlength=mesh.n_components)
    centroid = np.stack([np.bincount(comp[used], mesh.V[used, i], mesh.n_components) for i in range(3)], axis=1)
    centroid /= np.maximum(count, 1)[:, None]
    ids = np.flatnonzero(candidates & mesh.is_referenced)
    gap = np.linalg.norm(mesh.V[ids] - centroid[comp[ids]], axis=1)
    order = np.lexsort((gap, comp[ids]))
    first = np.r_[True, comp[ids][order][1:] != comp[ids][order][:-1]] if ids.size else np.zeros(0, bool)
    nearest = np.full(mesh.n_components, -1, dtype=np.int64)
    nearest[comp[ids][order][first]] = ids[order][first]
    return nearest


def cut_mesh_with_singularities(mesh, singular_vertices, keep_edges=None):
    """The mesh cut into topological discs, one per component.

    The cut is :func:`cut_graph`'s: short paths joining the singularities (and boundaries),
    and short loops around the handles.

    Parameters
    ----------
    mesh : TriMesh
    singular_vertices : (k,) int64
    keep_edges : (nE,) bool, optional
        Edges never cut.

    Returns
    -------
    CutMesh
    """
    cut, dual_tree = cut_graph(mesh, singular_vertices, keep_edges)
    return _cut_along(mesh, cut, dual_tree)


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


def _cut_along(mesh, cut, dual_tree):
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
    return CutMesh(mesh.V[to_original], F_cut, to_original, cut, dual_tree)


def cut_mesh_with_field_singularities(field, keep_edges=None):
    """The mesh of a face-based field cut into discs through the field's singularities.

    Parameters
    ----------
    field : CartesianField on a FaceTangentBundle
    keep_edges : (nE,) bool, optional
        Edges never cut (see :func:`cut_graph`).

    Returns
    -------
    CutMesh
    """
    if field.bundle.element_kind != "face":
        raise UnsupportedError("Cutting through singularities needs a face-based field.")
    if field.sing_local_cycles is None:
        field = principal_matching(field)
    return cut_mesh_with_singularities(field.bundle.mesh, field.sing_local_cycles, keep_edges)
