"""Vertex-based intrinsic tangent bundle: one tangent space per vertex (its cone).

Example: one tangent space per vertex; Poincare-Hopf holds on it too

>>> import numpy as np
>>> import core
>>> bumpy = core.read_mesh("../shared/data/bumpy.off")
>>> mesh = core.TriMesh(bumpy.V, bumpy.F)
>>> bundle = core.VertexTangentBundle(mesh)
>>> bundle.n_spaces == mesh.n_vertices
True
>>> field = core.principal_matching(core.power_field(bundle, 4).to_raw())
>>> int(field.cycle_indices.sum()) == 4 * mesh.euler_characteristic
True
"""

import numpy as np
import scipy.sparse as sp

from ._trees import spanning_forest
from .tangent_bundle import TangentBundle
from .trimesh import TriMesh


class VertexTangentBundle(TangentBundle):
    """One tangent space per vertex, parameterising the cone of its one-ring.

    - angles around a vertex are rescaled so that they sum to 2 pi (pi on the boundary);
      angle 0 is the first outgoing edge of the counter-clockwise one-ring (a boundary
      edge for boundary vertices);
    - adjacency: every mesh edge, ``adjacency = EV``; the connection carries a vector
      along an edge at one end to the same edge direction at the other end;
    - connection weights: cotangent weights ``(cot a + cot b) / 2``; masses: a third of
      the area of the incident faces;
    - local cycles: the faces (counter-clockwise), curvature the rescaled angle excess
      ``sum over corners of (s_v - 1) theta``; boundary loops (traversed against the
      boundary half-edges, curvature 0 since the rescaled boundary is geodesic); then the
      2g generators (tree-cotree), curvature their holonomy;
    - extrinsic vectors are projected into the plane of the area-weighted vertex normal,
      with ``basis_x`` the first outgoing edge projected into that plane.

    Unreferenced vertices are isolated tangent spaces (no adjacency).

    Parameters
    ----------
    mesh : TriMesh

    Attributes
    ----------
    The :class:`TangentBundle` attributes, with ``n_spaces = nV`` and ``element_kind``
    "vertex".
    """

    element_kind = "vertex"

    def __init__(self, mesh):
        if not isinstance(mesh, TriMesh):
            mesh = TriMesh(*mesh)
        self.mesh = mesh
        V, F = mesh.V, mesh.F
        nV = len(V)
        self.n_spaces = nV
        self.sources = V.copy()
        self.space_component = mesh.vertex_component
        self.normals = mesh.vertex_normals
        self.masses = np.bincount(F.ravel(), weights=np.repeat(mesh.face_areas / 3, 3), minlength=nV)

        theta = mesh.corner_angles.ravel()
        corner_vertex = F.ravel()
        indptr, corners = mesh.vertex_one_rings()
        total = np.bincount(corner_vertex, weights=theta, minlength=nV)
        full = np.where(mesh.is_boundary_vertex, np.pi, 2 * np.pi)
        scale = np.divide(full, total, out=np.ones(nV), where=total > 0)
        self.angle_scale = scale
        sorted_theta = theta[corners]
        cumulative = np.cumsum(sorted_theta) - sorted_theta
        cumulative -= np.repeat(cumulative[indptr[:-1]] if corners.size else 0, np.diff(indptr))
        # angle of the outgoing edge of every corner (= half-edge) in its vertex's space
        phi = np.empty(corners.size)
        phi[corners] = cumulative * scale[corner_vertex[corners]]
        self.halfedge_angle = phi

        EV, EH = mesh.EV, mesh.EH
        self.adjacency = np.ascontiguousarray(EV)
        phi_start = phi[EH[:, 0]]
        phi_end = np.where(EH[:, 1] >= 0, phi[np.maximum(EH[:, 1], 0)], np.pi)
        self.connection = np.exp(1j * (phi_end + np.pi - phi_start))
        cot = 1.0 / np.tan(mesh.corner_angles)
        # corner opposite half-edge 3f+k is corner 3f+(k+2)%3
        opposite = lambda h: cot.ravel()[3 * (h // 3) + (h % 3 + 2) % 3]
        w = 0.5 * opposite(EH[:, 0])
        w += np.where(EH[:, 1] >= 0, 0.5 * opposite(np.maximum(EH[:, 1], 0)), 0.0)
        self.connection_weights = w

        # extrinsic basis: first outgoing edge projected onto the normal plane
        first = np.full(nV, -1, dtype=np.int64)
        has = np.diff(indptr) > 0
        first[has] = corners[indptr[:-1][has]]
        nxt = 3 * (first // 3) + (first % 3 + 1) % 3
        direction = np.zeros((nV, 3))
        direction[has] = V[F.ravel()[nxt[has]]] - V[has]
        n = self.normals
        direction -= np.sum(direction * n, axis=1, keepdims=True) * n
        length = np.linalg.norm(direction, axis=1, keepdims=True)
        bx = np.divide(direction, length, out=np.zeros_like(direction), where=length > 0)
        bx[~has] = [1.0, 0.0, 0.0]
        self.basis_x = bx
        self.basis_y = np.cross(n, bx)
        self._build_cycles(theta, scale)

    def _build_cycles(self, theta, scale):
        mesh = self.mesh
        F, EV, FE = mesh.F, mesh.EV, mesh.FE
        nF, nE = len(F), mesh.n_edges
        sign = np.where(EV[FE.ravel(), 0] == F.ravel(), 1.0, -1.0)
        face_rows = sp.coo_matrix(
            (sign, (np.repeat(np.arange(nF), 3), FE.ravel())), shape=(nF, nE)
        )
        face_curvature = np.bincount(
            np.repeat(np.arange(nF), 3), weights=(scale[F.ravel()] - 1) * theta, minlength=nF
        )
        b = np.flatnonzero(mesh.is_boundary_edge)
        loops = mesh.boundary_loops
        if loops:
            start_to_edge = np.full(len(mesh.V), -1, dtype=np.int64)
            start_to_edge[EV[b, 0]] = b
            rows = np.concatenate([np.full(len(l), i) for i, l in enumerate(loops)])
            cols = start_to_edge[np.concatenate(loops)]
            boundary_rows = sp.coo_matrix((-np.ones(cols.size), (rows, cols)), shape=(len(loops), nE))
        else:
            boundary_rows = sp.csr_matrix((0, nE))

        # Tree-cotree: a dual forest over faces and one cap per boundary loop, then the
        # primal generators among the edges it does not cross.
        cap_of_edge = np.full(nE, -1, dtype=np.int64)
        if loops:
            cap_of_edge[cols] = nF + rows
        dual_edges = np.where(
            (mesh.EF[:, 1] >= 0)[:, None], mesh.EF, np.stack([mesh.EF[:, 0], cap_of_edge], axis=1)
        )
        _, dual_parent_edge = spanning_forest(nF + len(loops), dual_edges)
        crossed = np.zeros(nE, dtype=bool)
        crossed[dual_parent_edge[dual_parent_edge >= 0]] = True
        generators = self._generator_rows(~crossed)

        self.local_cycle_elements = np.arange(nF)
        self.element_to_local_cycle = np.arange(nF)
        self.cycle_sources = mesh.barycenters
        self.cycle_normals = mesh.face_normals
        self._finish_cycles(
            sp.vstack([face_rows, boundary_rows, generators]),
            np.r_[face_curvature, np.zeros(len(loops))],
            nF,
            len(loops),
        )
