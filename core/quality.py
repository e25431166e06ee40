"""Quality metrics of polygon (quad) meshes, against the surface they approximate.

Example: A grid of squares measured against itself: right angles, no distance

>>> import numpy as np
>>> import core
>>> x, y = np.meshgrid(np.arange(5.0), np.arange(5.0), indexing="ij")
>>> V = np.c_[x.ravel(), y.ravel(), np.zeros(25)]
>>> i, j = np.meshgrid(np.arange(4), np.arange(4), indexing="ij")
>>> a = (i * 5 + j).ravel()
>>> quads = list(np.c_[a, a + 5, a + 6, a + 1])
>>> grid = core.TriMesh(V, np.r_[np.c_[a, a + 5, a + 6], np.c_[a, a + 6, a + 1]])
>>> q = core.mesh_quality(V, quads, grid, samples=1000)
>>> q.n_faces, q.quad_fraction, q.irregular_vertices, q.mean_angle_deviation, q.hausdorff_symmetric < 1e-12
(16, 1.0, 0, 0.0, True)
"""

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from .errors import DirectionalError
from .mesh_io import PolygonMesh
from .sampling import sample_uniform
from .surface_search import TriangleSearch, closest_points, closest_vertex_coordinates
from .trimesh import TriMesh


@dataclass(frozen=True)
class MeshQuality:
    """Figures of a polygon mesh, measured against a reference surface by :func:`mesh_quality`.

    Distances are fractions of the reference's bounding-box diagonal; angles in degrees.

    Attributes
    ----------
    n_faces : int
    quad_fraction : float
        Share of the faces that are quads.
    irregular_vertices : int
        Vertices whose polygons are not as many as a regular quad mesh has there (see
        :func:`irregular_vertices`): inner ones with other than four, boundary ones with
        other than their boundary angle in right angles (two on a straight boundary,
        one at a right-angled corner).
    mean_angle_deviation, max_angle_deviation : float
        Deviation of the quads' corner angles from 90 degrees.
    min_scaled_jacobian, mean_scaled_jacobian : float
        Scaled Jacobian of the quads' corners (1 for a square, negative where one folds).
    hausdorff_to_reference, hausdorff_symmetric : float
        Largest distance from the mesh (its quads as bilinear patches) to the reference,
        and in both directions.
    hausdorff_flat : float
        The same in both directions, with every polygon flat: split into triangles from
        its first corner, as an exporter or a renderer splits it.
    flipped_faces : int
        Faces whose normal points against the reference's.
    jacobian_flips : int
        Quads with a corner of negative scaled Jacobian (folded, or not convex).
    manifold : bool
        Whether the polygons themselves make an oriented 2-manifold: no corner twice in
        a polygon, every edge in at most two polygons, run in opposite directions, and
        the polygons around every vertex one fan.
    euler_characteristic, genus, boundary_loops : int
    """

    n_faces: int
    quad_fraction: float
    irregular_vertices: int
    mean_angle_deviation: float       # degrees, over quad corners
    max_angle_deviation: float
    min_scaled_jacobian: float
    mean_scaled_jacobian: float
    hausdorff_to_reference: float     # one-sided: mesh -> reference
    hausdorff_symmetric: float
    hausdorff_flat: float
    flipped_faces: int
    jacobian_flips: int
    manifold: bool
    euler_characteristic: int
    genus: int
    boundary_loops: int


def mesh_quality(V, faces, reference, samples=200_000, seed=0):
    """Measure a polygon mesh against a reference surface.

    Hausdorff distances are the largest distances from ``samples`` area-uniform points of
    each surface and from its vertices to the nearest point of the other surface (to its
    nearest vertex or sample when the polygon mesh is not manifold). Quads are measured as
    the bilinear patches over their corners (a bent quad's two splits into triangles can
    stray from a curved surface by distances 10% apart, and which one a fan takes depends
    on where the quad's vertex list starts), other polygons as fans from their first
    vertex.

    Parameters
    ----------
    V : (n, 3) float64
    faces : list of (k,) int64
    reference : TriMesh
    samples : int
    seed : int

    Returns
    -------
    MeshQuality
    """
    V = np.asarray(V, dtype=np.float64)
    faces = [np.asarray(f, dtype=np.int64) for f in faces]
    degrees = np.array([len(f) for f in faces])
    polygons = PolygonMesh(V, faces)
    manifold = polygons_are_manifold(faces)
    try:
        tri = TriMesh(polygons.V, polygons.F)
        chi, genus, loops = tri.euler_characteristic, tri.genus, len(tri.boundary_loops)
    except DirectionalError:
        tri, manifold, chi, genus, loops = None, False, 0, 0, 0
    irregular = int(irregular_vertices(V, faces).sum())
    quads = np.array([f for f in faces if len(f) == 4], dtype=np.int64).reshape(-1, 4)
    if len(quads):
        P = V[quads]
        a = np.roll(P, -1, axis=1) - P
        b = np.roll(P, 1, axis=1) - P
        la, lb = np.linalg.norm(a, axis=2), np.linalg.norm(b, axis=2)
        normal = np.cross(P[:, 2] - P[:, 0], P[:, 3] - P[:, 1])
        normal /= np.linalg.norm(normal, axis=1, keepdims=True)
        jac = np.einsum("ijk,ik->ij", np.cross(a, b), normal) / (la * lb)
        dev = np.abs(np.degrees(corner_angles(P)) - 90.0)
        mean_dev, max_dev = float(dev.mean()), float(dev.max())
        min_j, mean_j = float(jac.min()), float(jac.mean())
        jacobian_flips = int(np.sum(jac.min(axis=1) < 0))
    else:
        mean_dev = max_dev = min_j = mean_j = float("nan")
        jacobian_flips = 0
    diagonal = reference.bounding_box_diagonal
    # the reference's own vertices too: spike tips and corners are where it strays farthest
    ref_points = np.vstack([sample_uniform(reference, samples, seed)[1], reference.V[reference.is_referenced]])
    surface = _bilinear_surface(V, faces) if tri is not None else None
    own_points = np.vstack([sample_uniform(surface, samples, seed + 1)[1], V]) if tri is not None else V
    d_to_ref = np.linalg.norm(own_points - closest_points(reference, own_points, exact=True), axis=1).max()
    if tri is not None:
        d_from_ref = np.linalg.norm(ref_points - closest_points(surface, ref_points, exact=True), axis=1).max()
        flat = _Triangles(V, polygons.F)
        flat_points = np.vstack([sample_uniform(flat, samples, seed + 2)[1], V])
        d_flat = max(np.linalg.norm(flat_points - closest_points(reference, flat_points, exact=True), axis=1).max(),
                     np.linalg.norm(ref_points - closest_points(flat, ref_points, exact=True), axis=1).max())
    else:
        d_from_ref = d_flat = cKDTree(own_points).query(ref_points)[0].max()
    flipped = int(flipped_polygons(V, faces, reference).sum())
    return MeshQuality(
        n_faces=len(faces), quad_fraction=float(np.mean(degrees == 4)) if len(faces) else 0.0,
        irregular_vertices=irregular, mean_angle_deviation=mean_dev, max_angle_deviation=max_dev,
        min_scaled_jacobian=min_j, mean_scaled_jacobian=mean_j,
        hausdorff_to_reference=float(d_to_ref / diagonal),
        hausdorff_symmetric=float(max(d_to_ref, d_from_ref) / diagonal), hausdorff_flat=float(d_flat / diagonal),
        flipped_faces=flipped, jacobian_flips=jacobian_flips, manifold=manifold, euler_characteristic=int(chi), genus=int(genus),
        boundary_loops=int(loops),
    )


def polygon_edges(faces):
    """((e, 2) int64 directed edges of every polygon, corner to next corner, (e,) int64
    the polygon of each)."""
    if not len(faces):
        return np.zeros((0, 2), dtype=np.int64), np.zeros(0, dtype=np.int64)
    start = np.concatenate(faces)
    end = np.concatenate([np.roll(f, -1) for f in faces])
    return np.stack([start, end], axis=1), np.repeat(np.arange(len(faces)), [len(f) for f in faces])


def polygon_boundary_edges(faces):
    """(b, 2) int64 the edges only one polygon has, each end to end, smaller vertex first."""
    edges, _ = polygon_edges(faces)
    undirected, counts = np.unique(np.sort(edges, axis=1), axis=0, return_counts=True)
    return undirected[counts == 1]


def polygons_are_manifold(faces):
    """Whether polygons make an oriented 2-manifold by themselves (see
    :attr:`MeshQuality.manifold`), judged on their own edges, not a triangulation's."""
    if not len(faces):
        return False
    if any(len(np.unique(f)) != len(f) for f in faces):
        return False
    edges, owner = polygon_edges(faces)
    if len(np.unique(edges, axis=0)) != len(edges):  # an edge run twice the same way
        return False
    undirected = np.sort(edges, axis=1)
    _, counts = np.unique(undirected, axis=0, return_counts=True)
    if counts.max() > 2:
        return False
    # one fan per vertex: the corners at it, linked across shared edges, form one group
    n = int(edges.max()) + 1
    key, reverse = edges[:, 0] * n + edges[:, 1], edges[:, 1] * n + edges[:, 0]
    order = np.argsort(key)
    at = order[np.minimum(np.searchsorted(key[order], reverse), len(key) - 1)]
    twin = np.where(key[at] == reverse, at, -1)
    sizes = np.array([len(f) for f in faces])
    starts = np.r_[0, np.cumsum(sizes)[:-1]]
    after = starts[owner] + (np.arange(len(edges)) - starts[owner] + 1) % sizes[owner]
    # the corner starting edge h is the one starting the edge after h's twin
    h = np.flatnonzero(twin >= 0)
    graph = sp.coo_matrix((np.ones(h.size), (h, after[twin[h]])), shape=(len(edges), len(edges)))
    _, fan = connected_components(graph, directed=False)
    fans = np.bincount(np.unique(edges[:, 0] * len(edges) + fan) // len(edges), minlength=n)
    return bool(fans.max() <= 1)


def irregular_vertices(V, faces):
    """(n,) bool: vertices around which the polygons are not as many as in a regular
    quad mesh: four inside; on the boundary, the angle the polygons span there in right
    angles (two on a straight stretch, one at a right-angled corner, three at a
    reflex one), at least one. Vertices no polygon uses are not irregular.

    Parameters
    ----------
    V : (n, 3) float64
    faces : list of (k,) int64

    Returns
    -------
    (n,) bool
    """
    V = np.asarray(V, dtype=np.float64)
    irregular = np.zeros(len(V), dtype=bool)
    if not len(faces):
        return irregular
    count = np.bincount(np.concatenate(faces), minlength=len(V))
    boundary = np.zeros(len(V), dtype=bool)
    boundary[polygon_boundary_edges(faces).ravel()] = True
    angle = np.zeros(len(V))
    for _, corners in polygons_by_degree(faces):
        np.add.at(angle, corners.ravel(), corner_angles(V[corners]).ravel())
    expected = np.where(boundary, np.maximum(np.rint(angle / (np.pi / 2)), 1), 4)
    return (count > 0) & (count != expected)


class _Triangles(TriangleSearch):
    """Triangles (V (n, 3) float64, F (m, 3) int64), not necessarily connected, with the
    attributes that closest-point search and sampling use."""

    def __init__(self, V, F):
        self.V, self.F = V, F
        self.n_faces = len(F)
        P = V[F]
        self.face_areas = 0.5 * np.linalg.norm(np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]), axis=1)


def _bilinear_surface(V, faces, steps=4):
    """_Triangles of the polygons: every quad as its bilinear patch, in ``steps`` x
    ``steps`` cells of two triangles (which follow the patch to 1 / steps^2 of its bend);
    the others as fans from their first vertex."""
    parts_V, parts_F, count = [], [], 0
    for _, corners in polygons_by_degree(faces):
        d = corners.shape[1]
        if d == 4:
            s, t = np.meshgrid(np.linspace(0, 1, steps + 1), np.linspace(0, 1, steps + 1), indexing="ij")
            s, t = s.ravel(), t.ravel()
            weights = np.c_[(1 - s) * (1 - t), s * (1 - t), s * t, (1 - s) * t]  # (g, 4)
            points = np.einsum("gc,qcx->qgx", weights, V[corners]).reshape(-1, 3)
            i, j = np.meshgrid(np.arange(steps), np.arange(steps), indexing="ij")
            a = (i * (steps + 1) + j).ravel()
            cell = np.r_[np.c_[a, a + steps + 1, a + steps + 2], np.c_[a, a + steps + 2, a + 1]]
            base = count + (steps + 1) ** 2 * np.arange(len(corners))
            parts_V.append(points)
            parts_F.append((base[:, None, None] + cell[None]).reshape(-1, 3))
            count += len(points)
        else:
            fan = np.stack([np.zeros(d - 2, np.int64), np.arange(1, d - 1), np.arange(2, d)], axis=1)
            parts_V.append(V[corners].reshape(-1, 3))
            parts_F.append((count + d * np.arange(len(corners))[:, None, None] + fan[None]).reshape(-1, 3))
            count += corners.size
    return _Triangles(np.concatenate(parts_V), np.concatenate(parts_F))


def polygon_fans(V, faces):
    """(TriangleSearch, (t,) int64): the polygons (V (n, 3) float64, faces a list of
    polygons) as fans of triangles from their first corner, for closest-point search,
    and the polygon of every triangle."""
    triangles, owners = [], []
    for which, corners in polygons_by_degree(faces):
        for k in range(1, corners.shape[1] - 1):
            triangles.append(corners[:, [0, k, k + 1]])
            owners.append(which)
    if not triangles:
        return _Triangles(V, np.zeros((0, 3), dtype=np.int64)), np.zeros(0, dtype=np.int64)
    return _Triangles(V, np.concatenate(triangles)), np.concatenate(owners)


def flipped_polygons(V, faces, reference):
    """(k,) bool polygons whose normal points against the reference (a TriMesh) where
    their corners lie: against the sum of its normals at the points nearest the corners
    (see :func:`_surface_normals`; the centroid of a polygon bent over a thin ridge can
    lie nearer the far side)."""
    V = np.asarray(V, dtype=np.float64)
    flipped = np.zeros(len(faces), dtype=bool)
    if not len(faces):
        return flipped
    used = np.unique(np.concatenate(faces))
    vertex_normal = np.zeros((len(V), 3))
    vertex_normal[used] = _surface_normals(reference, V[used])
    for which, corners in polygons_by_degree(faces):
        P = V[corners]
        centered = P - P.mean(axis=1, keepdims=True)
        normal = np.cross(centered, np.roll(centered, -1, axis=1)).sum(axis=1)
        flipped[which] = np.einsum("ij,ij->i", normal, vertex_normal[corners].sum(axis=1)) < 0
    return flipped


def _surface_normals(mesh, points, tolerance=1e-9):
    """(k, 3) float64 the TriMesh's normal at the point nearest to each of (k, 3) points:
    the face's; on an edge, the sum of the two faces' unit normals; on a vertex, the
    vertex normal (whichever face the search meets first would decide otherwise)."""
    face, (v, w) = closest_vertex_coordinates(mesh, points)
    zero = np.c_[1 - v - w, v, w] < tolerance
    normal = mesh.face_normals[face].copy()
    on_edge = np.flatnonzero(zero.sum(axis=1) == 1)
    edge = mesh.FE[face[on_edge], (np.argmax(zero[on_edge], axis=1) + 1) % 3]  # opposite the zero
    other = np.where(mesh.EF[edge, 0] == face[on_edge], mesh.EF[edge, 1], mesh.EF[edge, 0])
    normal[on_edge[other >= 0]] += mesh.face_normals[other[other >= 0]]
    at_vertex = np.flatnonzero(zero.sum(axis=1) == 2)
    normal[at_vertex] = mesh.vertex_normals[mesh.F[face[at_vertex], np.argmax(~zero[at_vertex], axis=1)]]
    return normal


def polygons_by_degree(faces):
    """[((k,) int64 polygon ids, (k, d) int64 their corners)] per degree d of a list of
    polygons, so that polygons of one degree are handled as one array."""
    degrees = np.array([len(f) for f in faces], dtype=np.int64)
    groups = []
    for d in np.unique(degrees):
        which = np.flatnonzero(degrees == d)
        groups.append((which, np.array([faces[i] for i in which], dtype=np.int64).reshape(-1, d)))
    return groups


def corner_angles(P):
    """(p, d) float64 the corner angles in radians of polygons given by their corners
    P (p, d, 3), between the edges to the corners either side."""
    a, b = np.roll(P, -1, axis=1) - P, np.roll(P, 1, axis=1) - P
    cos = np.einsum("ijk,ijk->ij", a, b) / np.maximum(np.linalg.norm(a, axis=2) * np.linalg.norm(b, axis=2), 1e-300)
    return np.arccos(np.clip(cos, -1.0, 1.0))


