"""Discrete tangent bundles: graphs of 2D tangent spaces with a connection.

A tangent bundle has ``n_spaces`` tangent spaces, each with a local orthonormal
basis; a tangent vector is a complex number ``x + i y`` in that basis.

``adjacency`` (nA, 2) int64 lists the graph edges between spaces, oriented
``adjacency[a, 0] -> adjacency[a, 1]``. ``connection`` (nA,) complex128 holds unit
complex numbers: a field ``z`` is parallel across adjacency ``a`` when
``z[adjacency[a, 1]] == connection[a] * z[adjacency[a, 0]]``.

Cycles are closed chains of adjacencies. Row ``c`` of the cycle matrix ``H``
(n_cycles, nA) has +1 / -1 for the adjacencies the cycle crosses along / against
their orientation. Rows come in three blocks: local cycles (the small loops
around a mesh element, where singularities live), then one row per boundary
loop, then the 2g homology generators of every component. ``cycle_curvature``
holds the curvature enclosed by every cycle as an angle (not reduced modulo
2 pi), chosen so that the holonomy ``prod(connection ** H[c])`` equals
``exp(i cycle_curvature[c])``. For local cycles and boundary loops the
curvatures add up to 2 pi chi (discrete Gauss-Bonnet), so indices on local
cycles plus boundary loops add up to N chi for an N-field.

Example: vectors in a face's plane go to its local basis and back unchanged

>>> import numpy as np
>>> import core
>>> bumpy = core.read_mesh("../shared/data/bumpy.off")
>>> mesh = core.TriMesh(bumpy.V, bumpy.F)
>>> bundle = core.FaceTangentBundle(mesh)
>>> e = mesh.V[mesh.F[:, 1]] - mesh.V[mesh.F[:, 0]]
>>> z = bundle.to_intrinsic(np.arange(mesh.n_faces), e)
>>> bool(np.allclose(bundle.to_extrinsic(np.arange(mesh.n_faces), z), e))
True
"""

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import minimum_spanning_tree

from ._trees import spanning_forest, tree_path
from .errors import FieldError, UnsupportedError
from .trimesh import TriMesh


def _wrap(angle):
    """Angles mapped to [-pi, pi)."""
    return (angle + np.pi) % (2 * np.pi) - np.pi


class TangentBundle:
    """Interface shared by :class:`FaceTangentBundle` and :class:`VertexTangentBundle`.

    Attributes
    ----------
    mesh : TriMesh
    n_spaces : int
    sources : (n_spaces, 3) float64       points the tangent spaces sit at.
    normals : (n_spaces, 3) float64       unit normals.
    basis_x, basis_y : (n_spaces, 3) float64   extrinsic local basis.
    adjacency : (nA, 2) int64
    connection : (nA,) complex128
    connection_weights : (nA,) float64    weights of the Dirichlet energy per adjacency.
    masses : (n_spaces,) float64          tangent-space masses (areas).
    space_component : (n_spaces,) int64   connected component of every space (-1: isolated).
    cycles : (n_cycles, nA) scipy.sparse.csr_matrix of float64, the matrix H.
    cycle_curvature : (n_cycles,) float64
    n_local_cycles, n_boundary_cycles, n_generator_cycles : int
    local_cycle_elements : (n_local_cycles,) int64   mesh element of every local cycle.
    element_to_local_cycle : (n_elements,) int64     inverse map, -1 where none.
    cycle_sources : (n_local_cycles, 3) float64      where singularities are drawn.
    """

    element_kind = ""

    # ----------------------------------------------------------- projections
    def to_intrinsic(self, spaces, vectors):
        """Project extrinsic vectors into the local bases.

        spaces : (k,) int64; vectors : (k, 3) or (k, N, 3) float64.
        Returns (k,) or (k, N) complex128. The normal component is dropped.
        """
        spaces = np.asarray(spaces, dtype=np.int64)
        vectors = np.asarray(vectors, dtype=np.float64)
        bx, by = self.basis_x[spaces], self.basis_y[spaces]
        if vectors.ndim == 3:
            x = np.einsum("ikj,ij->ik", vectors, bx)
            y = np.einsum("ikj,ij->ik", vectors, by)
        else:
            x = np.einsum("ij,ij->i", vectors, bx)
            y = np.einsum("ij,ij->i", vectors, by)
        out = np.empty(x.shape, dtype=np.complex128)
        out.real, out.imag = x, y
        return out

    def to_extrinsic(self, spaces, z):
        """Inverse of :meth:`to_intrinsic`: (k,) or (k, N) complex -> (k, 3) or (k, N, 3)."""
        spaces = np.asarray(spaces, dtype=np.int64)
        z = np.asarray(z)
        bx, by = self.basis_x[spaces], self.basis_y[spaces]
        if z.ndim == 2:
            bx, by = bx[:, None, :], by[:, None, :]
        return z.real[..., None] * bx + z.imag[..., None] * by

    # ----------------------------------------------------------------- cycles
    @property
    def n_cycles(self):
        return self.cycles.shape[0]

    @property
    def local_cycle_rows(self):
        return np.arange(self.n_local_cycles)

    @property
    def boundary_cycle_rows(self):
        return self.n_local_cycles + np.arange(self.n_boundary_cycles)

    @property
    def generator_cycle_rows(self):
        start = self.n_local_cycles + self.n_boundary_cycles
        return start + np.arange(self.n_generator_cycles)

    def holonomy(self):
        """(n_cycles,) float64: holonomy angle of every cycle, in [-pi, pi)."""
        return _wrap(self.cycles @ np.angle(self.connection))

    def _finish_cycles(self, rows, curvature, n_local, n_boundary):
        self.cycles = rows.tocsr()
        self.cycles.sum_duplicates()
        self.cycles.eliminate_zeros()
        self.n_local_cycles = int(n_local)
        self.n_boundary_cycles = int(n_boundary)
        self.n_generator_cycles = int(self.cycles.shape[0] - n_local - n_boundary)
        generators = self.generator_cycle_rows
        holonomy = self.cycles[generators] @ np.angle(self.connection)
        self.cycle_curvature = np.r_[curvature, _wrap(holonomy)]

    def _generator_rows(self, candidate):
        """Homology generators as rows over the adjacencies (tree-cotree).

        candidate : (nA,) bool, adjacencies that do not cross the other tree. A spanning
        forest of the spaces is grown through them; every candidate left out of it closes
        one generator cycle.
        """
        ids = np.flatnonzero(candidate)
        parent, parent_edge = spanning_forest(self.n_spaces, self.adjacency[ids])
        in_tree = np.zeros(ids.size, dtype=bool)
        in_tree[parent_edge[parent_edge >= 0]] = True
        rows, cols, vals = [], [], []
        for k, a in enumerate(ids[~in_tree]):
            f, g = self.adjacency[a]
            path, leaving = tree_path(parent, parent_edge, g, f)
            path = ids[path]
            sign = np.where(self.adjacency[path, 0] == leaving, 1.0, -1.0)
            rows.append(np.full(path.size + 1, k))
            cols.append(np.r_[a, path])
            vals.append(np.r_[1.0, sign])
        n = len(rows)
        if n == 0:
            return sp.csr_matrix((0, len(self.adjacency)))
        return sp.coo_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
            shape=(n, len(self.adjacency)),
        )

    # ------------------------------------------------------- cochain complex
    @property
    def has_cochain_complex(self):
        return False

    def gradient_matrix(self):
        raise UnsupportedError(
            f"{type(self).__name__} has no gradient operator; use FaceTangentBundle."
        )

    def curl_matrix(self):
        raise UnsupportedError(
            f"{type(self).__name__} has no curl operator; use FaceTangentBundle."
        )

    def check_field_shape(self, data):
        data = np.asarray(data)
        if data.shape[0] != self.n_spaces:
            raise FieldError(
                f"The field has {data.shape[0]} tangent spaces but the "
                f"{self.element_kind}-based bundle has {self.n_spaces}."
            )
        return data


class FaceTangentBundle(TangentBundle):
    """One tangent space per triangle (the triangle's plane), adjacent across inner edges.

    - basis: ``basis_x`` along edge ``F[f,0] -> F[f,1]``, ``basis_y = normal x basis_x``;
    - adjacency: the inner edges of the mesh, ``adjacency[a] = EF[inner_edges[a]]``;
    - connection: ratio of the edge's complex coordinates in the two faces;
    - connection weights: Brandt et al.'s harmonic weights ``3 |e|^2 / (A_f + A_g)``;
    - masses: face areas;
    - local cycles: one per interior vertex (its one-ring of faces, counter-clockwise),
      curvature the angle defect. Boundary loops: the ring of faces along the loop,
      curvature the sum of ``pi - angle sum`` over its vertices;
    - generators: tree-cotree loops, curvature the holonomy;
    - cochain complex: piecewise-linear gradient (vertex functions -> face vectors) and
      the curl across inner edges, ``curl @ gradient == 0``.

    Parameters
    ----------
    mesh : TriMesh
    """

    element_kind = "face"

    def __init__(self, mesh):
        if not isinstance(mesh, TriMesh):
            mesh = TriMesh(*mesh)
        self.mesh = mesh
        V, F = mesh.V, mesh.F
        self.n_spaces = len(F)
        self.normals = mesh.face_normals
        bx = V[F[:, 1]] - V[F[:, 0]]
        self.basis_x = bx / np.linalg.norm(bx, axis=1, keepdims=True)
        self.basis_y = np.cross(self.normals, self.basis_x)
        self.sources = mesh.barycenters
        self.masses = mesh.face_areas
        self.space_component = mesh.face_component

        inner = mesh.inner_edges
        self.inner_edges = inner
        self.adjacency = np.ascontiguousarray(mesh.EF[inner])
        self._edge_coordinates = None
        ef, eg = self.edge_coordinates()
        c = eg * np.conj(ef)
        self.connection = c / np.abs(c)
        length2 = (ef * np.conj(ef)).real
        self.connection_weights = 3.0 * length2 / (
            self.masses[self.adjacency[:, 0]] + self.masses[self.adjacency[:, 1]]
        )
        self._build_cycles()

    def edge_coordinates(self):
        """Each inner edge's vector ``EV0 -> EV1`` in the bases of its two faces.

        Returns ``(ef, eg)``, two (nA,) complex128 arrays (faces ``adjacency[:, 0]`` and
        ``adjacency[:, 1]``). Computed once.
        """
        if self._edge_coordinates is None:
            V, F = self.mesh.V, self.mesh.F
            coords = np.empty((len(F), 3), dtype=np.complex128)  # half-edge 3f+k in face f
            for k in range(3):
                he = V[F[:, (k + 1) % 3]] - V[F[:, k]]
                coords[:, k].real = np.einsum("ij,ij->i", he, self.basis_x)
                coords[:, k].imag = np.einsum("ij,ij->i", he, self.basis_y)
            coords = coords.ravel()
            EH = self.mesh.EH[self.inner_edges]
            self._edge_coordinates = (coords[EH[:, 0]], -coords[EH[:, 1]])
        return self._edge_coordinates

    def _build_cycles(self):
        mesh = self.mesh
        nV, nA = len(mesh.V), len(self.adjacency)
        EV = mesh.EV[self.inner_edges]
        # Around EV[e, 1] the dual edge EF0 -> EF1 turns counter-clockwise, around EV[e, 0] clockwise.
        vertex_rows = sp.coo_matrix(
            (np.r_[-np.ones(nA), np.ones(nA)], (np.r_[EV[:, 0], EV[:, 1]], np.r_[0:nA, 0:nA])),
            shape=(nV, nA),
        ).tocsr()
        interior = np.flatnonzero(mesh.is_referenced & ~mesh.is_boundary_vertex)
        defects = mesh.angle_defects
        loops = mesh.boundary_loops
        if loops:
            loop_id = np.concatenate([np.full(len(l), i) for i, l in enumerate(loops)])
            loop_vertices = np.concatenate(loops)
            collect = sp.coo_matrix(
                (np.ones(loop_id.size), (loop_id, loop_vertices)), shape=(len(loops), nV)
            )
            boundary_rows = collect @ vertex_rows
            boundary_curvature = np.bincount(loop_id, weights=defects[loop_vertices])
        else:
            boundary_rows = sp.csr_matrix((0, nA))
            boundary_curvature = np.zeros(0)

        # Tree-cotree: a primal spanning forest that holds every boundary loop but one
        # edge, then a dual forest across the inner edges it does not cross.
        weight = np.where(mesh.is_boundary_edge, 1.0, 2.0)
        if loops:
            weight[self._first_boundary_edges()] = 2.0
        primal = self._primal_forest_edges(weight)
        candidate = ~primal[self.inner_edges]
        generators = self._generator_rows(candidate)

        self.local_cycle_elements = interior
        self.element_to_local_cycle = np.full(nV, -1, dtype=np.int64)
        self.element_to_local_cycle[interior] = np.arange(interior.size)
        self.cycle_sources = mesh.V[interior]
        self.cycle_normals = mesh.vertex_normals[interior]
        self._finish_cycles(
            sp.vstack([vertex_rows[interior], boundary_rows, generators]),
            np.r_[defects[interior], boundary_curvature],
            interior.size,
            len(loops),
        )

    def _first_boundary_edges(self):
        mesh = self.mesh
        b = np.flatnonzero(mesh.is_boundary_edge)
        start_to_edge = np.full(len(mesh.V), -1, dtype=np.int64)
        start_to_edge[mesh.EV[b, 0]] = b
        return np.array([start_to_edge[loop[0]] for loop in mesh.boundary_loops])

    def _primal_forest_edges(self, weight):
        """(nE,) bool: edges of a minimum spanning forest of the vertex graph under ``weight``."""
        mesh = self.mesh
        nV = len(mesh.V)
        EV = mesh.EV
        g = sp.coo_matrix((weight, (EV[:, 0], EV[:, 1])), shape=(nV, nV)).tocsr()
        tree = minimum_spanning_tree(g).tocoo()
        row, col = tree.row.astype(np.int64), tree.col.astype(np.int64)
        key = np.minimum(EV[:, 0], EV[:, 1]) * nV + np.maximum(EV[:, 0], EV[:, 1])
        tree_key = np.minimum(row, col) * nV + np.maximum(row, col)
        return np.isin(key, tree_key)

    # ------------------------------------------------------- cochain complex
    @property
    def has_cochain_complex(self):
        return True

    def gradient_matrix(self, corners=None, n_values=None):
        """Gradient of piecewise-linear vertex functions.

        ``corners`` ((nF, 3) int64, default the faces) numbers the values at the faces'
        corners instead, e.g. the faces of a cut copy of the mesh with ``n_values`` vertices.

        Returns (2 nF, nV or n_values) scipy.sparse.csr_matrix: rows ``2 f`` and ``2 f + 1``
        hold the x and y components of the (constant) gradient in face f's basis.
        """
        mesh = self.mesh
        V, F = mesh.V, mesh.F
        nF = len(F)
        if corners is None:
            corners, n_values = F, len(V)
        # grad of the hat function of corner k = J (opposite edge) / (2 A), J = rotation by 90 deg
        opposite = V[F[:, [2, 0, 1]]] - V[F[:, [1, 2, 0]]]
        z = self.to_intrinsic(np.repeat(np.arange(nF), 3), opposite.reshape(-1, 3))
        z = 1j * z / np.repeat(2 * self.masses, 3)
        rows = np.repeat(2 * np.arange(nF), 3)
        cols = np.asarray(corners).ravel()
        return sp.coo_matrix(
            (np.r_[z.real, z.imag], (np.r_[rows, rows + 1], np.r_[cols, cols])),
            shape=(2 * nF, n_values),
        ).tocsr()

    def curl_matrix(self):
        """Curl across inner edges: ``<u_g - u_f, e>`` with e the edge vector EV0 -> EV1.

        Returns (nA, 2 nF) scipy.sparse.csr_matrix acting on vectors laid out as in
        :meth:`gradient_matrix`.
        """
        nA = len(self.adjacency)
        f, g = self.adjacency[:, 0], self.adjacency[:, 1]
        ef, eg = self.edge_coordinates()
        rows = np.tile(np.arange(nA), 4)
        cols = np.r_[2 * f, 2 * f + 1, 2 * g, 2 * g + 1]
        vals = np.r_[-ef.real, -ef.imag, eg.real, eg.imag]
        return sp.coo_matrix((vals, (rows, cols)), shape=(nA, 2 * self.n_spaces)).tocsr()
