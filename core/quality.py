"""Quality metrics of polygon (quad) meshes, against the surface they approximate."""

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.spatial import cKDTree

from .errors import DirectionalError
from .mesh_io import PolygonMesh
from .sampling import sample_uniform
from .trimesh import TriMesh


@dataclass(frozen=True)
class MeshQuality:
    """Figures of a polygon mesh; distances are relative to the reference's bounding-box diagonal."""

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
    """Measure a polygon mesh against a reference TriMesh.

    V : (n, 3) float; faces : list of index arrays. Hausdorff distances are the largest
    distances from ``samples`` area-uniform points of each surface and from its vertices
    to the nearest point of the other surface (to its nearest vertex or sample when the
    polygon mesh is not manifold). Quads are measured as the bilinear patches over their
    corners (a bent quad's two splits into triangles can stray from a curved surface by
    distances 10% apart, and which one a fan takes depends on where the quad's vertex
    list starts), other polygons as fans from their first vertex.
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
        cos = np.einsum("ijk,ijk->ij", a, b) / (la * lb)
        angle = np.degrees(np.arccos(np.clip(cos, -1, 1)))
        normal = np.cross(P[:, 2] - P[:, 0], P[:, 3] - P[:, 1])
        normal /= np.linalg.norm(normal, axis=1, keepdims=True)
        jac = np.einsum("ijk,ik->ij", np.cross(a, b), normal) / (la * lb)
        dev = np.abs(angle - 90.0)
        mean_dev, max_dev = float(dev.mean()), float(dev.max())
        min_j, mean_j = float(jac.min()), float(jac.mean())
    else:
        mean_dev = max_dev = min_j = mean_j = float("nan")
    diagonal = reference.bounding_box_diagonal
    # the reference's own vertices too: spike tips and corners are where it strays farthest
    ref_points = np.vstack([sample_uniform(reference, samples, seed)[1], reference.V[reference.is_referenced]])
    surface = _bilinear_surface(V, faces) if tri is not None else None
    own_points = np.vstack([sample_uniform(surface, samples, seed + 1)[1], V]) if tri is not None else V
    d_to_ref = np.linalg.norm(own_points - closest_points(reference, own_points), axis=1).max()
    if tri is not None:
        d_from_ref = np.linalg.norm(ref_points - closest_points(surface, ref_points), axis=1).max()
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


class _Triangles:
    """Triangles (V (n, 3) float64, F (m, 3) int64), not necessarily connected, with the
    attributes that closest-point search and sampling use."""

    def __init__(self, V, F):
        self.V, self.F = V, F
        self.n_faces = len(F)
        P = V[F]
        self.barycenters = P.mean(axis=1)
        self.face_areas = 0.5 * np.linalg.norm(np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]), axis=1)

    @cached_property
    def barycenter_tree(self):
        return cKDTree(self.barycenters)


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


def flipped_polygons(V, faces, reference):
    """(k,) bool polygons whose normal points against the reference (a TriMesh) where
    their corners lie: against the sum of the normals of the faces closest to the corners
    (the centroid of a polygon bent over a thin ridge can lie nearer the far side)."""
    V = np.asarray(V, dtype=np.float64)
    flipped = np.zeros(len(faces), dtype=bool)
    if not len(faces):
        return flipped
    used = np.unique(np.concatenate(faces))
    vertex_normal = np.zeros((len(V), 3))
    vertex_normal[used] = reference.face_normals[_closest_faces(reference, V[used])]
    for which, corners in polygons_by_degree(faces):
        P = V[corners]
        centered = P - P.mean(axis=1, keepdims=True)
        normal = np.cross(centered, np.roll(centered, -1, axis=1)).sum(axis=1)
        flipped[which] = np.einsum("ij,ij->i", normal, vertex_normal[corners].sum(axis=1)) < 0
    return flipped


def polygons_by_degree(faces):
    """[((k,) int64 polygon ids, (k, d) int64 their corners)] per degree d of a list of
    polygons, so that polygons of one degree are handled as one array."""
    degrees = np.array([len(f) for f in faces], dtype=np.int64)
    groups = []
    for d in np.unique(degrees):
        which = np.flatnonzero(degrees == d)
        groups.append((which, np.array([faces[i] for i in which], dtype=np.int64).reshape(-1, d)))
    return groups


def closest_points(mesh, points, candidates=16):
    """(k, 3) float64 the point of a TriMesh nearest to every point (k, 3) (among the
    faces :func:`_closest_faces` searches)."""
    return _closest(mesh, np.asarray(points, dtype=np.float64), candidates)[1]


def _closest_faces(mesh, points, candidates=16):
    """(k,) int64 the face of a TriMesh nearest to every point (k, 3), among the faces
    with the ``candidates`` nearest barycenters (a nearest barycenter alone can lie across
    a thin part of a coarse mesh)."""
    return _closest(mesh, np.asarray(points, dtype=np.float64), candidates)[0]


_CHUNK = 8192  # points per batch of the closest-point search (its arrays grow as 150 floats a point)


def _closest(mesh, points, candidates):
    """((k,) int64 faces, (k, 3) float64 points): the nearest point of a TriMesh to every
    point, searched on the faces with the ``candidates`` nearest barycenters."""
    if len(points) > _CHUNK:
        parts = [_closest(mesh, points[i:i + _CHUNK], candidates) for i in range(0, len(points), _CHUNK)]
        return np.concatenate([f for f, _ in parts]), np.concatenate([q for _, q in parts])
    if len(points) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros((0, 3))
    k = min(candidates, mesh.n_faces)
    _, near = mesh.barycenter_tree.query(points, k=k)
    near = near.reshape(len(points), k)
    corners = mesh.V[mesh.F[near]]  # (k, c, 3, 3)
    p = points[:, None, :]
    a, b, c = corners[:, :, 0], corners[:, :, 1], corners[:, :, 2]
    n = np.cross(b - a, c - a)
    n2 = np.maximum(np.einsum("ijk,ijk->ij", n, n), 1e-300)
    height = np.einsum("ijk,ijk->ij", p - a, n)
    best = p - (height / n2)[:, :, None] * n  # the foot on the plane: nearest when inside
    inside = np.ones(near.shape, dtype=bool)
    for u, v in ((a, b), (b, c), (c, a)):
        inside &= np.einsum("ijk,ijk->ij", np.cross(v - u, best - u), n) >= 0
    distance = np.where(inside, np.abs(height) / np.sqrt(n2), np.inf)
    for u, v in ((a, b), (b, c), (c, a)):
        e = v - u
        t = np.clip(np.einsum("ijk,ijk->ij", p - u, e) / np.maximum(np.einsum("ijk,ijk->ij", e, e), 1e-300), 0, 1)
        on_edge = u + t[:, :, None] * e
        d = np.linalg.norm(p - on_edge, axis=2)
        better = d < distance
        best[better], distance[better] = on_edge[better], d[better]
    rows = np.arange(len(points))
    nearest = np.argmin(distance, axis=1)
    return near[rows, nearest], best[rows, nearest]

