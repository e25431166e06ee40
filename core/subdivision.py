"""Subdivision of integrable directional fields (in the spirit of Custers and Vaxman 2020,
"Subdivision directional fields").

A curl-free N-field is, away from its singularities, the gradient of N seamless
functions; the route taken here subdivides those functions instead of the vectors.
The coarse field is integrated once (permutationally seamless: rotations across the
cuts, real translations), the functions are refined with Loop's scheme on the mesh cut
open along the seams, and the fine field is their gradient. Along a cut, Loop's
boundary rules use only vertices of the cut and weights that sum to one, so a relation
``F_g = P F_f + t`` between the two sides holds for the refined values exactly as for the
coarse ones: the fine functions are seamless with the same rotations and translations,
their gradient is curl-free across every fine edge, and the singularities stay on the
coarse singular vertices (which keep their ids). The geometry itself is refined by
Loop's scheme on the uncut mesh (or linearly, keeping the coarse surface).

Example: loop subdivision averages: every row of its matrix sums to 1

>>> import numpy as np
>>> import core
>>> bumpy = core.read_mesh("../shared/data/bumpy.off")
>>> mesh = core.TriMesh(bumpy.V, bumpy.F)
>>> bundle = core.FaceTangentBundle(mesh)
>>> L = core.loop_matrix(mesh)
>>> L.shape == (mesh.n_vertices + mesh.n_edges, mesh.n_vertices), bool(np.allclose(L.sum(axis=1), 1))
(True, True)
"""

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .combing import CutMesh
from .errors import FieldError
from .field import CartesianField
from .matching import principal_matching, with_matching
from .seamless import seamless_integration
from .tangent_bundle import FaceTangentBundle
from .trimesh import TriMesh


def loop_matrix(mesh, smooth=True, corners=None):
    """One step of Loop subdivision of vertex values, as a matrix.

    Rows 0..nV-1 are the old vertices, row nV + e the new vertex on edge e. Boundary
    vertices and edges follow the boundary curve only (1/8, 3/4, 1/8 and 1/2, 1/2).

    Parameters
    ----------
    mesh : TriMesh
    smooth : bool
        False: linear refinement (old vertices kept, edge midpoints).
    corners : (nV,) bool, optional
        Boundary vertices that keep their value.

    Returns
    -------
    (nV + nE, nV) sparse float64
    """
    nV, nE = len(mesh.V), mesh.n_edges
    EV, EF, F, FE = mesh.EV, mesh.EF, mesh.F, mesh.FE
    rows, cols, vals = [], [], []
    edge_rows = nV + np.arange(nE)
    if not smooth:
        rows += [np.arange(nV), edge_rows, edge_rows]
        cols += [np.arange(nV), EV[:, 0], EV[:, 1]]
        vals += [np.ones(nV), np.full(nE, 0.5), np.full(nE, 0.5)]
        return sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                             shape=(nV + nE, nV)).tocsr()
    boundary = mesh.is_boundary_edge
    inner = ~boundary
    # edge vertices: 3/8 ends + 1/8 opposite corners inside, 1/2 ends on the boundary
    w_end = np.where(inner, 3 / 8, 1 / 2)
    rows += [edge_rows, edge_rows]
    cols += [EV[:, 0], EV[:, 1]]
    vals += [w_end, w_end]
    corner_of_edge = np.argmax(FE[EF[inner]] == np.flatnonzero(inner)[:, None, None], axis=2)  # (k, 2)
    opposite = np.stack([F[EF[inner, s], (corner_of_edge[:, s] + 2) % 3] for s in (0, 1)], axis=1)
    for s in (0, 1):
        rows.append(edge_rows[inner])
        cols.append(opposite[:, s])
        vals.append(np.full(inner.sum(), 1 / 8))
    # old vertices
    is_boundary_vertex = mesh.is_boundary_vertex
    valence = np.bincount(EV.ravel(), minlength=nV).astype(np.float64)
    k = np.maximum(valence, 1)
    beta = (5 / 8 - (3 / 8 + np.cos(2 * np.pi / k) / 4) ** 2) / k
    for a, b in ((0, 1), (1, 0)):
        # interior vertex a gets beta of every neighbour b
        keep = ~is_boundary_vertex[EV[:, a]]
        rows.append(EV[keep, a])
        cols.append(EV[keep, b])
        vals.append(beta[EV[keep, a]])
        # boundary vertex a gets 1/8 of its boundary neighbours
        on_boundary = boundary & is_boundary_vertex[EV[:, a]]
        rows.append(EV[on_boundary, a])
        cols.append(EV[on_boundary, b])
        vals.append(np.full(on_boundary.sum(), 1 / 8))
    centre = np.where(is_boundary_vertex, 3 / 4, 1 - valence * beta)
    centre = np.where(mesh.is_referenced, centre, 1.0)
    rows.append(np.arange(nV))
    cols.append(np.arange(nV))
    vals.append(centre)
    S = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(nV + nE, nV)).tocsr()
    if corners is not None and np.any(corners):
        keep = sp.diags(np.r_[~corners, np.ones(nE, dtype=bool)].astype(np.float64))
        S = (keep @ S + sp.coo_matrix((np.ones(corners.sum()), (np.flatnonzero(corners), np.flatnonzero(corners))),
                                      shape=S.shape)).tocsr()
    return S


def _seam_corners(cut_mesh, to_original, mesh, cut_edges, singular):
    """(nVc,) bool: boundary vertices of the cut mesh where the boundary rule would mix
    values across different transitions - ends and branch points of the cut, singular
    vertices, and where the cut meets the mesh boundary."""
    nV = len(mesh.V)
    seam = cut_edges | mesh.is_boundary_edge
    valence = np.bincount(mesh.EV[seam].ravel(), minlength=nV)
    on_cut = np.bincount(mesh.EV[cut_edges].ravel(), minlength=nV) > 0
    mixed = on_cut & mesh.is_boundary_vertex
    special = (valence != 2) | mixed
    special[np.asarray(singular, dtype=np.int64)] = True
    boundary = cut_mesh.is_boundary_vertex
    # the two boundary neighbours of a cut vertex are copies of one vertex at a cut's end
    b = cut_mesh.EV[cut_mesh.is_boundary_edge]
    ends = to_original[b]
    first = np.full(len(to_original), -1, dtype=np.int64)
    tip = np.zeros(len(to_original), dtype=bool)
    for v, w in ((b[:, 0], ends[:, 1]), (b[:, 1], ends[:, 0])):
        seen = first[v]
        tip[v[(seen >= 0) & (seen == w)]] = True
        first[v] = np.where(seen < 0, w, seen)
    return boundary & (special[to_original] | tip)


def split_faces(mesh):
    """(4 nF, 3) int64 faces after one subdivision step, numbered as :func:`loop_matrix`:
    face f becomes faces 4f..4f+3 (three corners, then the middle one)."""
    nV = len(mesh.V)
    F, m = mesh.F, nV + mesh.FE  # m[f, k]: the new vertex on edge F[f,k] -> F[f,k+1]
    corners = [np.stack([F[:, k], m[:, k], m[:, (k + 2) % 3]], axis=1) for k in range(3)]
    middle = m
    return np.stack(corners + [middle], axis=1).reshape(-1, 3)


@dataclass(frozen=True, eq=False)
class SubdividedField:
    """Result of :func:`subdivide_field`.

    Attributes
    ----------
    mesh : TriMesh                 the fine mesh; coarse vertex v keeps id v.
    field : CartesianField         raw fine N-field (gradients of the fine functions).
    cut : CutMesh                  the fine cut mesh the functions live on.
    functions : (nVc, n) float64   the fine independent functions.
    reduction : (N, n) float64     F = reduction @ f, as in the coarse integration.
    coarse : SeamlessIntegration   the coarse integration that was refined.
    """

    mesh: TriMesh
    field: CartesianField
    cut: CutMesh
    functions: np.ndarray
    reduction: np.ndarray
    coarse: object


def subdivide_integration(integration, mesh, singular_vertices, levels=1, smooth=True):
    """Refine a seamless integration ``levels`` times.

    Parameters
    ----------
    integration : SeamlessIntegration
        Of a field on ``mesh`` (any rounding).
    mesh : TriMesh
    singular_vertices : (k,) int64
        The integrated field's singular vertices (they keep their values, as do the ends
        and branch points of the cut).
    levels : int
    smooth : bool
        Loop-smooth the geometry (else refine it linearly).

    Returns
    -------
    SubdividedField
    """
    if int(levels) < 1:
        raise FieldError("Subdivide at least once.")
    cut = integration.cut
    values = integration.functions
    V, F = mesh.V, mesh.F
    to_original = cut.to_original
    cut_mesh = TriMesh(cut.V, cut.F)
    # the seam matching per edge (face EF0 -> EF1), 0 off the cut, carried to the children
    N = integration.reduction.shape[0]
    edge_matching = np.zeros(mesh.n_edges, dtype=np.int64)
    edge_matching[integration.cut_edges] = integration.cut_matching
    edge_is_cut = np.zeros(mesh.n_edges, dtype=bool)
    edge_is_cut[integration.cut_edges] = True
    for _ in range(int(levels)):
        # geometry on the uncut mesh, functions on the cut one
        coarse_mesh = TriMesh(V, F)
        fine_V = loop_matrix(coarse_mesh, smooth) @ V
        fine_F = split_faces(coarse_mesh)
        corners = _seam_corners(cut_mesh, to_original, coarse_mesh, edge_is_cut, singular_vertices)
        values = loop_matrix(cut_mesh, True, corners) @ values
        cut_F = split_faces(cut_mesh)
        # fine cut vertices: old ones map as before, new ones to the edge of the uncut mesh
        nVo = len(V)
        cut_EV = to_original[cut_mesh.EV]
        key = np.minimum(coarse_mesh.EV[:, 0], coarse_mesh.EV[:, 1]) * nVo + np.maximum(*coarse_mesh.EV.T)
        order = np.argsort(key)
        wanted = np.minimum(cut_EV[:, 0], cut_EV[:, 1]) * nVo + np.maximum(cut_EV[:, 0], cut_EV[:, 1])
        edge = order[np.searchsorted(key[order], wanted)]
        to_original = np.r_[to_original, nVo + edge]
        fine_mesh = TriMesh(fine_V, fine_F)
        parent, same = _parent_edges(coarse_mesh, fine_mesh)
        on_edge = parent >= 0
        fine_is_cut = np.zeros(fine_mesh.n_edges, dtype=bool)
        fine_is_cut[on_edge] = edge_is_cut[parent[on_edge]]
        fine_matching = np.zeros(fine_mesh.n_edges, dtype=np.int64)
        fine_matching[on_edge] = np.where(same[on_edge], 1, -1) * edge_matching[parent[on_edge]] % N
        edge_is_cut, edge_matching = fine_is_cut, fine_matching
        V, F = fine_V, fine_F
        cut_mesh = TriMesh(V[to_original], cut_F)
    fine = TriMesh(V, F)
    bundle = FaceTangentBundle(fine)
    G = FaceTangentBundle(cut_mesh).gradient_matrix()
    grads = G @ values  # (2 nF, n)
    z = grads[0::2] + 1j * grads[1::2]
    raw = z @ integration.reduction.T  # (nF, N)
    fine_cut = CutMesh(cut_mesh.V, cut_mesh.F, to_original, edge_is_cut)
    field = with_matching(CartesianField.from_raw(bundle, raw), edge_matching[bundle.inner_edges])
    return SubdividedField(fine, field, fine_cut, values, integration.reduction, integration)


def _parent_edges(coarse, fine):
    """For every fine edge, the coarse edge it lies on (-1 inside a coarse face) and
    whether it runs the same way (its face EF0 a child of the coarse edge's EF0)."""
    nV = len(coarse.V)
    a, b = fine.EV[:, 0], fine.EV[:, 1]
    on_edge = (a < nV) ^ (b < nV)  # one old vertex, one edge vertex
    parent = np.where(on_edge, np.where(a >= nV, a, b) - nV, -1)
    old = np.where(a < nV, a, b)
    # the fine edge runs EV0 -> EV1 in its EF0; the coarse edge EV0 -> EV1 in its EF0
    same = (a == old) == (coarse.EV[np.maximum(parent, 0), 0] == old)
    return parent, same


def subdivide_field(field, levels=1, smooth=True, scale=1.0):
    """Subdivide a (curl-free) face field: integrate it on its coarse mesh (rotationally
    seamless, no rounding), refine the functions, and take their gradient.

    Parameters
    ----------
    field : CartesianField on a FaceTangentBundle
    levels : int
    smooth : bool
        Loop-smooth the geometry (else refine it linearly).
    scale : float
        Gradient length of the integration (the fine vectors have about that length).

    Returns
    -------
    SubdividedField
        Its ``field`` carries the seam matching, is curl-free across every fine edge and has
        the coarse field's singularities.
    """
    if field.bundle.element_kind != "face":
        raise FieldError("Subdivision fields need a face-based field.")
    matched = principal_matching(field) if field.matching is None else field
    integration = seamless_integration(matched, scale=scale, integral=False, lengths=True)
    return subdivide_integration(integration, field.bundle.mesh, matched.sing_local_cycles, levels, smooth)
