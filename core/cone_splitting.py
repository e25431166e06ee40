"""Splitting singularities of high positive index into neighbouring ones.

A quad mesh read off the integer isolines of an N = 4 field has a vertex of valence
4 - k at a singularity of index k/4: two quads around a +2/4 cone (a doublet), a single
quad folded around a +3/4 cone, which no polygon mesh can hold. Such cones appear
where a coarse mesh concentrates its curvature on one vertex. Here the excess index is
moved to neighbouring vertices, cancelling negative cones first, and the field is turned
by the smallest rotation that holds the new indices.

Example: splitting keeps the indices' sum and leaves no cone above +1/4

>>> import numpy as np
>>> import core
>>> knight = core.read_mesh("../shared/data/decimated-knight.off")
>>> mesh = core.TriMesh(knight.V, knight.F)
>>> faces, directions = core.edge_constraints(mesh, core.sharp_edges(mesh, np.radians(40)))
>>> field = core.principal_matching(core.power_field(core.FaceTangentBundle(mesh), 4, faces, directions).to_raw())
>>> split = core.split_cones(field)
>>> int(split.sing_indices.sum()) == int(field.sing_indices.sum()), int(split.sing_indices.max())
(True, 1)
"""

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from ._trees import spanning_forest, sum_to_root
from .errors import FieldError
from .field import CartesianField
from .index_prescription import IndexPrescriptionSolver
from .matching import matching_for_rotations, with_matching
from .trimesh import position_hash


def split_cones(field, max_index=1, cancel_within=None, prescription=None):
    """The field with every singularity of index above ``max_index / N`` split.

    Parameters
    ----------
    field : CartesianField on a FaceTangentBundle, matched (e.g. by principal matching),
        an N-RoSy.
    max_index : int
        Largest index numerator kept.
    cancel_within : float, optional
        Also cancel pairs of opposite cones closer than this (straight-line distance),
        nearest pairs first: below the grid spacing no quad mesh can hold them apart.
    prescription : IndexPrescriptionSolver, optional
        One on the field's bundle for its N, e.g. with its rotations' system factorized
        beforehand (:meth:`IndexPrescriptionSolver.prepare_rotations`).

    Returns
    -------
    CartesianField with its matching: every local cycle's index changed by whole units,
    the excess of a cone moved to inner neighbours of its vertex (the most negative
    first, then those of largest angle defect); the indices of boundary loops and
    generators are kept. A cone whose neighbours cannot take more is left as it is. The
    field turns by the rotation angles of least weighted norm that make the change,
    integrated from the face farthest from every moved cone (where it stays unchanged).
    The field itself is returned when nothing is to be split.
    """
    if field.cycle_indices is None:
        raise FieldError("Split cones of a matched field (run principal_matching first).")
    bundle, N = field.bundle, field.N
    if bundle.element_kind != "face":
        raise FieldError("Cones are split on face-based fields.")
    mesh = bundle.mesh
    n_local = bundle.n_local_cycles
    old = field.cycle_indices[:n_local]
    new = old.copy()
    row_of = bundle.element_to_local_cycle
    EV = mesh.EV
    A = sp.coo_matrix((np.ones(2 * len(EV)), (EV.ravel(), EV[:, ::-1].ravel())),
                      shape=(len(mesh.V), len(mesh.V))).tocsr()
    defect = mesh.angle_defects
    tie = position_hash(mesh, mesh.V)  # equal indices and defects: by position, not number
    high = np.flatnonzero(old > max_index)
    for r in high[np.lexsort((tie[bundle.local_cycle_elements[high]], -old[high]))]:
        v = bundle.local_cycle_elements[r]
        ring = A.indices[A.indptr[v]:A.indptr[v + 1]]
        rows = row_of[ring]
        ring, rows = ring[rows >= 0], rows[rows >= 0]
        while new[r] > max_index:
            room = new[rows] < max_index
            if not room.any():
                break
            order = np.lexsort((tie[ring[room]], -defect[ring[room]], new[rows[room]]))
            target = rows[room][order[0]]
            new[r] -= 1
            new[target] += 1
    if cancel_within:
        _cancel_close_pairs(new, bundle.local_cycle_elements, mesh.V, cancel_within)
    moved = np.flatnonzero(new != old)
    if moved.size == 0:
        return field
    change = np.zeros(bundle.n_cycles)
    change[:n_local] = 2 * np.pi * (new - old) / N
    if prescription is None:
        prescription = IndexPrescriptionSolver(bundle, N)
    elif prescription.bundle is not bundle or prescription.N != N:
        raise FieldError("The index prescription solver is for another bundle or N.")
    rotation = prescription.smallest_rotations(change)

    far, _ = cKDTree(mesh.V[bundle.local_cycle_elements[moved]]).query(bundle.sources)
    component = bundle.space_component
    roots = [np.flatnonzero(component == c)[np.argmax(far[component == c])] for c in np.unique(component[component >= 0])]
    parent, parent_edge = spanning_forest(bundle.n_spaces, bundle.adjacency, np.asarray(roots, dtype=np.int64))
    child = np.flatnonzero(parent >= 0)
    e = parent_edge[child]
    step = np.zeros(bundle.n_spaces)
    step[child] = np.where(bundle.adjacency[e, 1] == child, rotation[e], -rotation[e])
    turned = CartesianField.from_raw(bundle, field.raw * np.exp(1j * sum_to_root(parent, step))[:, None])
    # the old rotations plus the new ones, which may exceed pi / N: not principal matching
    return with_matching(turned, matching_for_rotations(turned, field.effort / N + rotation))


def _cancel_close_pairs(indices, elements, V, distance):
    """Zero pairs of opposite indices (in place) whose elements lie within ``distance``."""
    live = np.flatnonzero(indices)
    if live.size < 2:
        return
    pairs = cKDTree(V[elements[live]]).query_pairs(distance, output_type="ndarray")
    if len(pairs) == 0:
        return
    a, b = live[pairs[:, 0]], live[pairs[:, 1]]
    length = np.linalg.norm(V[elements[a]] - V[elements[b]], axis=1)
    for i in np.argsort(length, kind="stable"):
        x, y = a[i], b[i]
        if indices[x] * indices[y] < 0:
            step = min(abs(indices[x]), abs(indices[y]))
            indices[x] -= np.sign(indices[x]) * step
            indices[y] -= np.sign(indices[y]) * step
