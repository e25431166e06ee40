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
        Inner vertices of valence other than 4.
    mean_angle_deviation, max_angle_deviation : float
        Deviation of the quads' corner angles from 90 degrees.
    min_scaled_jacobian, mean_scaled_jacobian : float
        Scaled Jacobian of the quads' corners (1 for a square, negative where one folds).
    hausdorff_to_reference, hausdorff_symmetric : float
        Largest distance from the mesh to the reference, and in both directions.
    flipped_faces : int
        Faces whose normal points against the reference's.
    manifold : bool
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
    flipped_faces: int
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
    try:
        tri = TriMesh(polygons.V, polygons.F)
        manifold, chi, genus, loops = True, tri.euler_characteristic, tri.genus, len(tri.boundary_loops)
        boundary = tri.is_boundary_vertex
    except DirectionalError:
        tri, manifold, chi, genus, loops = None, False, 0, 0, 0
        boundary = np.zeros(len(V), dtype=bool)
    valence = np.bincount(np.concatenate(faces), minlength=len(V)) if len(faces) else np.zeros(len(V), np.int64)
    used = valence > 0
    # interior vertices away from valence 4 (boundary vertices are not counted)
    irregular = int(np.sum(used & ~boundary & (valence != 4)))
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
    else:
        mean_dev = max_dev = min_j = mean_j = float("nan")
    diagonal = reference.bounding_box_diagonal
    # the reference's own vertices too: spike tips and corners are where it strays farthest
    ref_points = np.vstack([sample_uniform(reference, samples, seed)[1], reference.V[reference.is_referenced]])
    surface = _bilinear_surface(V, faces) if tri is not None else None
    own_points = np.vstack([sample_uniform(surface, samples, seed + 1)[1], V]) if tri is not None else V
    d_to_ref = np.linalg.norm(own_points - closest_points(reference, own_points, exact=True), axis=1).max()
    if tri is not None:
        d_from_ref = np.linalg.norm(ref_points - closest_points(surface, ref_points, exact=True), axis=1).max()
    else:
        d_from_ref = cKDTree(own_points).query(ref_points)[0].max()
    flipped = int(flipped_polygons(V, faces, reference).sum())
    return MeshQuality(
        n_faces=len(faces), quad_fraction=float(np.mean(degrees == 4)) if len(faces) else 0.0,
        irregular_vertices=irregular, mean_angle_deviation=mean_dev, max_angle_deviation=max_dev,
        min_scaled_jacobian=min_j, mean_scaled_jacobian=mean_j,
        hausdorff_to_reference=float(d_to_ref / diagonal),
        hausdorff_symmetric=float(max(d_to_ref, d_from_ref) / diagonal),
        flipped_faces=flipped, manifold=manifold, euler_characteristic=int(chi), genus=int(genus),
        boundary_loops=int(loops),
    )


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


