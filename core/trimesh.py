"""Triangle meshes with the topology that directional-field algorithms need.

Array conventions used throughout the core
------------------------------------------
``V``   (nV, 3) float64   vertex positions.
``F``   (nF, 3) int64     triangles, counter-clockwise seen from the outside.
Half-edge ``h = 3 f + k`` runs from ``F[f, k]`` to ``F[f, (k + 1) % 3]``; it is
also the id of the corner ``(f, k)`` at its start vertex.
``EV``  (nE, 2) int64     edge end points.
``EF``  (nE, 2) int64     ``EF[e, 0]`` is the face in which the edge runs
                          ``EV[e, 0] -> EV[e, 1]``, ``EF[e, 1]`` the face in which it
                          runs back; -1 where there is no such face (boundary).
                          ``EF[e, 0]`` is never -1.
``FE``  (nF, 3) int64     ``FE[f, k]`` is the edge of half-edge ``3 f + k``.
Inner edges are the edges with two faces; they are the adjacencies (dual edges)
of the face tangent bundle, oriented ``EF[e, 0] -> EF[e, 1]``.

Vertices that no face references are kept (indices stay as given) but take no
part in the topology: they are not counted in the Euler characteristic and
belong to no component.

Example: A tetrahedron: Euler characteristic 2, genus 0, no boundary

>>> import numpy as np
>>> import core
>>> tetrahedron = core.TriMesh(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]]),
...                            np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]))
>>> tetrahedron.euler_characteristic, tetrahedron.genus, len(tetrahedron.boundary_loops)
(2, 0, 0)
"""

from functools import cached_property

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from ._trees import distance_to_end
from .surface_search import TriangleSearch
from .errors import (
    DegenerateFaceError,
    MeshError,
    NonManifoldError,
    NonOrientableError,
    OrientationError,
)

# A face whose doubled area is below this fraction of its longest edge squared
# has an angle of about 1e-12 radians or less: no tangent plane can be trusted.
_DEGENERATE_RATIO = 1e-12
_LARGEST_COORDINATE = 1e75  # to the fourth power (products of areas in the solvers) it still fits a float64


def flat_faces(V, F):
    """(nF,) bool: triangles ((nF, 3) int64 into (nV, 3) float64) too flat to have a
    tangent plane (see ``_DEGENERATE_RATIO``), coincident corners included."""
    e0, e1, e2 = V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 1]]
    double_area = np.linalg.norm(np.cross(e0, e1), axis=1)
    longest = np.max(np.stack([np.einsum("ij,ij->i", e, e) for e in (e0, e1, e2)], axis=1), axis=1)
    return ~(double_area > _DEGENERATE_RATIO * longest)


def refuse_overflowing(V):
    """Raise MeshError for vertex coordinates ((n, 3) float64) too large for areas."""
    largest = np.abs(V[np.isfinite(V)]).max(initial=0.0)
    if largest > _LARGEST_COORDINATE:
        raise MeshError(f"Vertex coordinates reach {largest:.3g}: areas and angles overflow at that size; "
                        "scale the mesh down.")


def _readonly(a):
    a.flags.writeable = False
    return a


def _examples(ids, limit=5):
    ids = np.asarray(ids).ravel()
    shown = ", ".join(str(int(i)) for i in ids[:limit])
    return shown + (f" and {ids.size - limit} more" if ids.size > limit else "")


class TriMesh(TriangleSearch):
    """An oriented 2-manifold triangle mesh, possibly with boundary and several components.

    Parameters
    ----------
    V : (nV, 3) array_like of float
    F : (nF, 3) array_like of int

    Raises
    ------
    MeshError
        Empty mesh, wrong shapes, indices out of range, NaN or infinite coordinates.
    DegenerateFaceError
        A face repeats a vertex or has zero area.
    NonManifoldError
        An edge shared by more than two faces, or a vertex whose faces form several fans.
    OrientationError
        Adjacent faces with opposite orientation on an orientable surface.
    NonOrientableError
        A surface that admits no consistent orientation.

    Attributes
    ----------
    V, F, EV, EF, FE : see the module docstring.
    twin : (3 nF,) int64
        Opposite half-edge of every half-edge, -1 on the boundary.
    EH : (nE, 2) int64
        Half-edge running ``EV[e, 0] -> EV[e, 1]`` (in face ``EF[e, 0]``) and the one
        running back (-1 on the boundary).
    inner_edges : (nI,) int64
        Ids of edges with two faces, ascending.
    is_boundary_edge : (nE,) bool
    is_boundary_vertex : (nV,) bool
    is_referenced : (nV,) bool
        Whether some face uses the vertex.
    boundary_loops : list of (k,) int64 arrays
        Vertex ids of every boundary loop, in the order the boundary half-edges run.
    face_component : (nF,) int64
        Connected-component id of every face (components are connected through edges).
    vertex_component : (nV,) int64
        Component id of every referenced vertex, -1 for unreferenced ones.
    n_components : int
    """

    def __init__(self, V, F):
        try:
            V = np.array(V, dtype=np.float64)  # a copy: the caller's array stays theirs, and writable
            F = np.asarray(F)
        except (TypeError, ValueError) as error:
            raise MeshError(f"Vertex positions and face indices must be numbers: {error}.") from None
        if F.size == 0:
            raise MeshError("The mesh is empty: it has no faces.")
        if V.size == 0:
            raise MeshError(f"The mesh has {len(F)} faces but no vertex positions.")
        if V.ndim != 2 or V.shape[1] != 3:
            raise MeshError(f"Vertex positions must be an (n, 3) array, got shape {V.shape}.")
        refuse_overflowing(V)
        if F.ndim != 2 or F.shape[1] != 3:
            raise MeshError(
                f"Faces must be an (n, 3) array of vertex indices (triangles), got shape {F.shape}."
            )
        if not np.issubdtype(F.dtype, np.integer):
            fractional = np.flatnonzero(np.any(np.mod(F, 1) != 0, axis=1))
            if fractional.size:
                raise MeshError("Face indices must be whole numbers (positions in the vertex list); faces {faces} "
                                "have fractional ones.", faces=fractional)
        F = F.astype(np.int64)
        bad = np.flatnonzero(np.any((F < 0) | (F >= len(V)), axis=1))
        if bad.size:
            raise MeshError(
                f"Faces {{faces}} use vertex indices outside 0..{len(V) - 1}.", faces=bad
            )
        self.V = _readonly(np.ascontiguousarray(V))
        self.F = _readonly(np.ascontiguousarray(F))
        self.is_referenced = np.zeros(len(V), dtype=bool)
        self.is_referenced[F.ravel()] = True
        _readonly(self.is_referenced)
        bad = np.flatnonzero(~np.all(np.isfinite(V[self.is_referenced]), axis=1))
        if bad.size:
            raise MeshError(
                f"Vertices {_examples(np.flatnonzero(self.is_referenced)[bad])} have "
                "NaN or infinite coordinates."
            )
        self._check_faces()
        self._build_edges()
        self._check_vertex_fans()
        self._build_boundary_loops()
        self._build_components()

    # ------------------------------------------------------------------ checks
    def _check_faces(self):
        F, V = self.F, self.V
        repeated = np.flatnonzero(
            (F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 2] == F[:, 0])
        )
        if repeated.size:
            raise DegenerateFaceError(
                "Faces {faces} use the same vertex twice; remove them "
                "(in Blender: Mesh > Clean Up > Degenerate Dissolve).", faces=repeated
            )
        flat = np.flatnonzero(flat_faces(V, F))
        if flat.size:
            raise DegenerateFaceError(
                "Faces {faces} have zero area (collinear or coincident "
                "vertices); remove them (in Blender: Mesh > Clean Up > Degenerate Dissolve).", faces=flat
            )

    def _build_edges(self):
        F = self.F
        nF, nV = len(F), len(self.V)
        he_from = F.ravel()
        he_to = F[:, [1, 2, 0]].ravel()
        lo = np.minimum(he_from, he_to)
        hi = np.maximum(he_from, he_to)
        key = lo * nV + hi
        order = np.argsort(key, kind="stable")
        sorted_key = key[order]
        starts = np.flatnonzero(np.r_[True, sorted_key[1:] != sorted_key[:-1]])
        counts = np.diff(np.r_[starts, len(key)])
        if np.any(counts > 2):
            e = np.flatnonzero(counts > 2)
            pairs = ", ".join(
                f"({lo[order[starts[i]]]}, {hi[order[starts[i]]]})" for i in e[:5]
            )
            raise NonManifoldError(
                f"{e.size} edge(s) are shared by more than two faces, e.g. the edges "
                f"between vertices {pairs}. Directional fields need a 2-manifold surface "
                "(in Blender: Select > Select All by Trait > Non Manifold)."
            )
        n_edges = len(starts)
        he_edge = np.empty(3 * nF, dtype=np.int64)
        he_edge[order] = np.repeat(np.arange(n_edges), counts)
        first = order[starts]
        inner = counts == 2
        second = np.full(n_edges, -1, dtype=np.int64)
        second[inner] = order[starts[inner] + 1]

        forward_first = he_from[first] < he_to[first]
        same_direction = inner & (forward_first == (he_from[second] < he_to[second]))
        if np.any(same_direction):
            self._raise_orientation(first, second, inner, same_direction)

        # Inner edges: EV = (lo, hi); the half-edge running lo -> hi gives EF[:, 0].
        # Boundary edges: EV follows the only half-edge, so EF[:, 0] is its face.
        run_forward = np.where(inner & ~forward_first, second, first)
        run_back = np.where(inner & ~forward_first, first, second)
        EV = np.stack([he_from[run_forward], he_to[run_forward]], axis=1)
        EF = np.stack([run_forward // 3, np.where(run_back >= 0, run_back // 3, -1)], axis=1)
        twin = np.full(3 * nF, -1, dtype=np.int64)
        twin[first[inner]] = second[inner]
        twin[second[inner]] = first[inner]

        self.EV = _readonly(EV)
        self.EF = _readonly(EF)
        self.EH = _readonly(np.stack([run_forward, run_back], axis=1))
        self.FE = _readonly(he_edge.reshape(nF, 3))
        self.twin = _readonly(twin)
        self.is_boundary_edge = _readonly(~inner)
        self.inner_edges = _readonly(np.flatnonzero(inner))
        is_bv = np.zeros(nV, dtype=bool)
        is_bv[EV[~inner].ravel()] = True
        self.is_boundary_vertex = _readonly(is_bv)

    def _raise_orientation(self, first, second, inner, same_direction):
        nF = len(self.F)
        f1 = first[inner] // 3
        f2 = second[inner] // 3
        flip = same_direction[inner]
        # Orientable iff the orientation double cover has twice the components.
        n_base, _ = connected_components(
            sp.coo_matrix((np.ones(f1.size), (f1, f2)), shape=(nF, nF)), directed=False
        )
        a = np.r_[f1, f1 + nF]
        b = np.where(np.r_[flip, flip], np.r_[f2 + nF, f2], np.r_[f2, f2 + nF])
        n_cover, _ = connected_components(
            sp.coo_matrix((np.ones(a.size), (a, b)), shape=(2 * nF, 2 * nF)), directed=False
        )
        culprit = np.flatnonzero(flip)[0]
        if n_cover == 2 * n_base:
            raise OrientationError(
                f"Faces {f1[culprit]} and {f2[culprit]} (and {flip.sum() - 1} other pairs) "
                "share an edge but have opposite orientations. Make the normals consistent "
                "(in Blender: Mesh > Normals > Recalculate Outside)."
            )
        raise NonOrientableError(
            "The surface is not orientable (like a Moebius strip): no choice of face "
            "orientations agrees across every edge, so tangent directions cannot be "
            "compared consistently."
        )

    def _check_vertex_fans(self):
        # Corners at the same vertex are linked across inner edges; a manifold
        # vertex has all its corners in one fan (one linked group).
        nF = len(self.F)
        h = np.flatnonzero(self.twin >= 0)
        t = self.twin[h]
        next_in_twin = 3 * (t // 3) + (t % 3 + 1) % 3
        # Corner h (start of h) is at the same vertex as corner next(twin(h)).
        graph = sp.coo_matrix((np.ones(h.size), (h, next_in_twin)), shape=(3 * nF, 3 * nF))
        _, fan = connected_components(graph, directed=False)
        corner_vertex = self.F.ravel()
        pairs = np.unique(corner_vertex * (3 * nF) + fan)
        fans_per_vertex = np.bincount(pairs // (3 * nF), minlength=len(self.V))
        bad = np.flatnonzero(fans_per_vertex > 1)
        if bad.size:
            raise NonManifoldError(
                f"Vertices {_examples(bad)} are non-manifold: the faces around each of them "
                "form separate fans (surfaces touching at a point). Split them apart "
                "(in Blender: Mesh > Split > Faces by Edges, or Rip)."
            )

    def _build_boundary_loops(self):
        b = np.flatnonzero(self.is_boundary_edge)
        loops = []
        if b.size:
            start, end = self.EV[b, 0], self.EV[b, 1]
            successor = np.full(len(self.V), -1, dtype=np.int64)
            successor[start] = end
            unvisited = np.zeros(len(self.V), dtype=bool)
            unvisited[start] = True
            # Walk each loop once: linear in the number of boundary vertices.
            for s in start:
                if not unvisited[s]:
                    continue
                loop = []
                v = s
                while unvisited[v]:
                    unvisited[v] = False
                    loop.append(v)
                    v = successor[v]
                loops.append(_readonly(np.asarray(loop, dtype=np.int64)))
        self.boundary_loops = loops

    def _build_components(self):
        nF = len(self.F)
        e = self.inner_edges
        graph = sp.coo_matrix(
            (np.ones(e.size), (self.EF[e, 0], self.EF[e, 1])), shape=(nF, nF)
        )
        n, labels = connected_components(graph, directed=False)
        self.n_components = int(n)
        self.face_component = _readonly(labels.astype(np.int64))
        vc = np.full(len(self.V), -1, dtype=np.int64)
        vc[self.F.ravel()] = np.repeat(labels, 3)
        self.vertex_component = _readonly(vc)

    # -------------------------------------------------------------- properties
    @property
    def n_vertices(self):
        """Number of vertices used by faces (int)."""
        return int(self.is_referenced.sum())

    @property
    def n_faces(self):
        return len(self.F)

    @property
    def n_edges(self):
        return len(self.EV)

    @property
    def euler_characteristic(self):
        """V - E + F over referenced vertices (int); the sum over components."""
        return self.n_vertices - self.n_edges + self.n_faces

    def component_euler_characteristics(self):
        """(n_components,) int64: V - E + F of every component."""
        n = self.n_components
        v = np.bincount(self.vertex_component[self.is_referenced], minlength=n)
        e = np.bincount(self.face_component[self.EF[:, 0]], minlength=n)
        f = np.bincount(self.face_component, minlength=n)
        return v - e + f

    def component_boundary_counts(self):
        """(n_components,) int64: number of boundary loops of every component."""
        counts = np.zeros(self.n_components, dtype=np.int64)
        for loop in self.boundary_loops:
            counts[self.vertex_component[loop[0]]] += 1
        return counts

    def component_genera(self):
        """(n_components,) int64: genus of every component, (2 - chi - b) / 2."""
        return (
            2 - self.component_euler_characteristics() - self.component_boundary_counts()
        ) // 2

    @property
    def genus(self):
        """Sum of the genera of the components (int)."""
        return int(self.component_genera().sum())

    # -------------------------------------------------------------- geometry
    # Computed once and cached; the arrays are read-only.
    @cached_property
    def _cross(self):
        V, F = self.V, self.F
        return _readonly(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]))

    @cached_property
    def _double_areas(self):
        c = self._cross
        return _readonly(np.sqrt(np.einsum("ij,ij->i", c, c)))

    @cached_property
    def face_normals(self):
        """(nF, 3) float64 unit normals."""
        return _readonly(self._cross / self._double_areas[:, None])

    @cached_property
    def face_areas(self):
        """(nF,) float64."""
        return _readonly(0.5 * self._double_areas)

    @cached_property
    def barycenters(self):
        """(nF, 3) float64."""
        V, F = self.V, self.F
        return _readonly((V[F[:, 0]] + V[F[:, 1]] + V[F[:, 2]]) / 3.0)

    @cached_property
    def barycenter_tree(self):
        """cKDTree of the barycenters (closest-point searches query it many times)."""
        return cKDTree(self.barycenters)

    @cached_property
    def vertex_normals(self):
        """(nV, 3) float64 area-weighted unit normals (zero for unreferenced vertices)."""
        c = self._cross
        n = np.stack(
            [np.bincount(self.F.ravel(), weights=np.repeat(c[:, k], 3), minlength=len(self.V))
             for k in range(3)], axis=1)
        length = np.linalg.norm(n, axis=1, keepdims=True)
        return _readonly(np.divide(n, length, out=np.zeros_like(n), where=length > 0))

    @cached_property
    def corner_angles(self):
        """(nF, 3) float64 interior angle at every corner."""
        V, F = self.V, self.F
        e0 = V[F[:, 1]] - V[F[:, 0]]
        e1 = V[F[:, 2]] - V[F[:, 1]]
        e2 = V[F[:, 0]] - V[F[:, 2]]
        # every corner's sine part is the doubled area; the cosine part is a dot product
        dots = np.stack(
            [-np.einsum("ij,ij->i", e0, e2), -np.einsum("ij,ij->i", e1, e0),
             -np.einsum("ij,ij->i", e2, e1)], axis=1)
        return _readonly(np.arctan2(self._double_areas[:, None], dots))

    @property
    def angle_defects(self):
        """(nV,) float64: 2 pi minus the angle sum at interior vertices, pi minus it on the boundary."""
        total = np.bincount(self.F.ravel(), weights=self.corner_angles.ravel(), minlength=len(self.V))
        full = np.where(self.is_boundary_vertex, np.pi, 2 * np.pi)
        return np.where(self.is_referenced, full - total, 0.0)

    @property
    def bounding_box_diagonal(self):
        P = self.V[self.is_referenced]
        return float(np.linalg.norm(P.max(axis=0) - P.min(axis=0)))

    # -------------------------------------------------------------- one-rings
    def vertex_faces(self):
        """Faces around every vertex as CSR arrays ``(indptr, faces)``: faces of vertex v are
        ``faces[indptr[v]:indptr[v + 1]]`` (unordered)."""
        v = self.F.ravel()
        order = np.argsort(v, kind="stable")
        indptr = np.r_[0, np.cumsum(np.bincount(v, minlength=len(self.V)))]
        return indptr, order // 3

    def corner_ccw_successor(self):
        """(3 nF,) int64: for corner ``3 f + k``, the next corner counter-clockwise around the
        same vertex, -1 where the fan ends at the boundary."""
        h_in = 3 * (np.arange(3 * len(self.F)) // 3) + (np.arange(3 * len(self.F)) % 3 + 2) % 3
        return self.twin[h_in]

    def vertex_one_rings(self):
        """Counter-clockwise ordered corners around every vertex.

        Returns
        -------
        indptr : (nV + 1,) int64
        corners : (3 nF,) int64
            Corners of vertex v, ``corners[indptr[v]:indptr[v + 1]]``, in counter-clockwise
            order; for boundary vertices the first corner is the one whose outgoing edge
            is a boundary edge. The corner id is also the id of its outgoing half-edge, so
            ``F.ravel()[(c // 3) * 3 + (c % 3 + 1) % 3]`` are the one-ring neighbours.
        """
        n = 3 * len(self.F)
        succ = self.corner_ccw_successor()
        vertex = self.F.ravel()
        has_pred = np.zeros(n, dtype=bool)
        has_pred[succ[succ >= 0]] = True
        # Cyclic fans (interior vertices) are broken before their smallest corner.
        smallest = np.full(len(self.V), n, dtype=np.int64)
        np.minimum.at(smallest, vertex, np.arange(n))
        is_start = ~has_pred | (
            (np.arange(n) == smallest[vertex]) & ~self.is_boundary_vertex[vertex]
        )
        nxt = np.where((succ >= 0) & ~is_start[np.maximum(succ, 0)], succ, -1)
        # rank from the head of the fan = fan length - 1 - distance to its tail
        to_tail, tail = distance_to_end(nxt)
        is_head = np.ones(n, dtype=bool)
        is_head[nxt[nxt >= 0]] = False
        length = np.zeros(n, dtype=np.int64)
        length[tail[is_head]] = to_tail[is_head]
        rank = length[tail] - to_tail
        indptr = np.r_[0, np.cumsum(np.bincount(vertex, minlength=len(self.V)))]
        position = indptr[vertex] + rank
        corners = np.empty(n, dtype=np.int64)
        corners[position] = np.arange(n)
        return indptr, corners


def position_hash(mesh, points):
    """(k,) float64 in [0, 1): a hash of where ``points`` (k, 3) lie in the mesh's
    bounding box, to break ties (between equal lengths, equal indices) by position
    rather than by numbering."""
    lo = mesh.V[mesh.is_referenced].min(axis=0)
    u = (points - lo) / max(mesh.bounding_box_diagonal, 1e-300)
    return np.mod(u @ np.array([np.sqrt(2.0), np.sqrt(3.0), np.sqrt(5.0)]) * 7919.0, 1.0)
