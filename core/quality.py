"""Quality metrics of polygon (quad) meshes, against the surface they approximate."""

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
import os

import numpy as np
from scipy.spatial import cKDTree

from .errors import DirectionalError
from .mesh_io import PolygonMesh
from .sampling import sample_uniform
from .trimesh import TriangleSearch, TriMesh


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
    face, _, (v, w) = _closest(mesh, points, 16)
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


def closest_points(mesh, points, candidates=16, exact=False):
    """(k, 3) float64 the point of a TriMesh nearest to every point (k, 3), among the
    faces of its ``candidates`` nearest cover points (a nearest barycenter alone can lie
    across a thin part of a coarse mesh); certainly the nearest with ``exact`` (slower;
    see :func:`_closest`)."""
    return _closest(mesh, np.asarray(points, dtype=np.float64), candidates, exact)[1]


def closest_faces_and_points(mesh, points, candidates=16, exact=False):
    """((k,) int64 faces, (k, 3) float64 points): the face and point of a TriMesh (or any
    TriangleSearch) nearest to every point (k, 3), as :func:`closest_points` finds them."""
    face, foot, _ = _closest(mesh, np.asarray(points, dtype=np.float64), candidates, exact)
    return face, foot


_CHUNK = 8192  # points per batch of the closest-point search (its arrays hold some 600 floats a point)
_PARALLEL_FROM = 1024  # points from which two threads share a search
_THREADS = min(2, os.cpu_count() or 1)
_PAIRS = _CHUNK * 16  # point-face pairs per batch when the search widens


def _closest(mesh, points, candidates, exact=False):
    """((k,) int64 faces, (k, 3) float64 points, ((k,) float64 v, (k,) float64 w)): the
    nearest point of a TriMesh to every point, ``a + v ab + w ac`` on its face (see
    :func:`edge_frames`), among the faces of the nearest points of every level of the
    mesh's :class:`FaceCover` (``candidates`` in all, at least 8 a level).

    With ``exact``, a face none of whose points in a level is among them can only be
    nearer if the farthest of those lies within the distance found plus the level's
    reach; where that may be, the search widens (four times as many points) until it
    cannot, so the nearest point is certain.

    Many points are searched in parts by two threads (the tree queries and numpy's array
    operations release the GIL): 1.9x as fast for 2,600 points on a 63k-face mesh."""
    n_parts = max(-(-len(points) // _CHUNK), 2 if len(points) >= _PARALLEL_FROM else 1)
    if n_parts == 1 or _THREADS == 1:
        return _closest_part(mesh, points, candidates, exact)
    mesh.face_cover.levels, mesh.edge_frames  # computed once, before the threads share them
    bounds = np.linspace(0, len(points), n_parts + 1).astype(np.int64)
    with ThreadPoolExecutor(max_workers=_THREADS) as pool:
        parts = list(pool.map(lambda ends: _closest_part(mesh, points[ends[0]:ends[1]], candidates, exact),
                              zip(bounds[:-1], bounds[1:])))
    return (np.concatenate([f for f, _, _ in parts]), np.concatenate([q for _, q, _ in parts]),
            tuple(np.concatenate([c[i] for _, _, c in parts]) for i in range(2)))


def _closest_part(mesh, points, candidates, exact):
    """:func:`_closest` of up to ``_CHUNK`` points, in the calling thread."""
    if len(points) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros((0, 3)), (np.zeros(0), np.zeros(0))
    levels = mesh.face_cover.levels
    first = max(8, candidates // len(levels))
    found = [tree.query(points, k=min(first, len(owner))) for tree, owner, _ in levels]
    near = np.concatenate([owner[i].reshape(len(points), -1) for (_, owner, _), (_, i) in zip(levels, found)], axis=1)
    face, foot, v, w, d2 = _nearest_candidates(mesh, points, near)
    if not exact:
        return face, foot, (v, w)
    for (tree, owner, reach), (reached, _) in zip(levels, found):
        k = min(first, len(owner))
        # faces whose points are all further than the k-th lie at least that far minus
        # the reach away
        open_ = np.flatnonzero(reached.reshape(len(points), k)[:, -1] - reach < np.sqrt(d2)) if k < len(owner) else []
        while len(open_):
            k = min(4 * k, len(owner))
            step = max(1, _PAIRS // k)
            still = []
            for i in range(0, len(open_), step):
                ids = open_[i:i + step]
                reached, near = tree.query(points[ids], k=k)
                _take_nearer(mesh, points, ids, owner[near.reshape(len(ids), k)], face, foot, v, w, d2)
                if k < len(owner):
                    still.append(ids[reached.reshape(len(ids), k)[:, -1] - reach < np.sqrt(d2[ids])])
            open_ = np.concatenate(still) if still else []
    return face, foot, (v, w)


def _take_nearer(mesh, points, ids, near, face, foot, v, w, d2):
    """Where a face of ``near`` ((len(ids), c) int64, repeats allowed) holds a nearer
    point for the points ``ids``, take it into face, foot, v, w, d2 (updated in place).
    Every distinct (point, face) pair is measured once."""
    near = np.sort(near, axis=1)
    distinct = np.ones(near.shape, dtype=bool)
    distinct[:, 1:] = near[:, 1:] != near[:, :-1]
    row, col = np.nonzero(distinct)
    f, q, vv, ww, dd = _nearest_candidates(mesh, points[ids[row]], near[row, col][:, None])
    order = np.lexsort((dd, row))
    first = order[np.r_[True, row[order][1:] != row[order][:-1]]]  # each point's nearest pair
    better = dd[first] < d2[ids[row[first]]]
    first = first[better]
    at = ids[row[first]]
    face[at], foot[at], v[at], w[at], d2[at] = f[first], q[first], vv[first], ww[first], dd[first]


def _nearest_candidates(mesh, points, near):
    """The nearest point to every point (k, 3) on its candidate faces ``near`` ((k, c)
    int64): (k,) int64 faces, (k, 3) float64 points, (k,) float64 v and w (the point is
    ``a + v ab + w ac``), (k,) float64 squared distances."""
    a, ab, ac, gram = mesh.edge_frames
    a, ab, ac = a[near], ab[near], ac[near]  # (k, c, 3)
    aa, bc, cc = (gram[near, i] for i in range(3))  # ab.ab, ab.ac, ac.ac: (k, c)
    ap = points[:, None, :] - a
    d1, d2 = np.einsum("ijk,ijk->ij", ab, ap), np.einsum("ijk,ijk->ij", ac, ap)
    # the foot's coordinates (v, w) along ab and ac by the Voronoi region of p (Ericson,
    # Real-Time Collision Detection, 5.1.5), regions listed first taking precedence;
    # d3..d6 are the same dots from corners b and c
    d3, d4, d5, d6 = d1 - aa, d2 - bc, d1 - bc, d2 - cc
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    total = va + vb + vc
    total = np.where(total > 0, total, 1.0)
    t_bc = (d4 - d3) / np.maximum((d4 - d3) + (d5 - d6), 1e-300)
    regions = [  # (where, v, w)
        ((d1 <= 0) & (d2 <= 0), 0.0, 0.0),
        ((d3 >= 0) & (d4 <= d3), 1.0, 0.0),
        ((vc <= 0) & (d1 >= 0) & (d3 <= 0), d1 / np.maximum(d1 - d3, 1e-300), 0.0),
        ((d6 >= 0) & (d5 <= d6), 0.0, 1.0),
        ((vb <= 0) & (d2 >= 0) & (d6 <= 0), 0.0, d2 / np.maximum(d2 - d6, 1e-300)),
        ((va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0), 1 - t_bc, t_bc),
    ]
    v, w = vb / total, vc / total  # inside
    for where, rv, rw in reversed(regions):
        v, w = np.where(where, rv, v), np.where(where, rw, w)
    offset = ap - v[:, :, None] * ab - w[:, :, None] * ac  # p minus its foot
    squared = np.einsum("ijk,ijk->ij", offset, offset)
    nearest = np.argmin(squared, axis=1)
    rows = np.arange(len(points))
    return (near[rows, nearest], points - offset[rows, nearest], v[rows, nearest], w[rows, nearest],
            squared[rows, nearest])

