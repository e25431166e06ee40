"""Exact mirror symmetry for remeshing: the half of a mesh on one side of a plane, cut
along it, and a polygon mesh of that half mirrored and welded to itself on the plane.

Example: the upper half of a tetrahedron standing on a corner, mirrored back

>>> import numpy as np
>>> import core
>>> from core.mirroring import half_at_plane, mirror_welded
>>> tetrahedron = core.TriMesh(np.array([[0, 0, -1], [1, 0, 1], [-1, 1, 1], [-1, -1, 1.0]]),
...                            np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]))
>>> half = half_at_plane(tetrahedron, [0, 0, 0], [0, 0, 1])
>>> half.mesh.n_faces, int(half.on_plane.sum()), len(half.mesh.boundary_loops)
(7, 3, 1)
>>> V, faces = mirror_welded(half.mesh.V, list(half.mesh.F), [0, 0, 0], [0, 0, 1], half.on_plane)
>>> len(V), len(faces), core.TriMesh(V, np.array(faces)).euler_characteristic
(9, 14, 2)
"""

from dataclasses import dataclass

import numpy as np

from .errors import MeshError
from .trimesh import TriMesh

SNAP = 0.1  # vertices nearer the plane than this fraction of their shortest edge move onto it


def _unit(normal):
    normal = np.asarray(normal, dtype=np.float64)
    length = np.linalg.norm(normal)
    if not np.isfinite(length) or length == 0:
        raise MeshError(f"The mirror plane's normal {normal.tolist()} is not a direction.")
    return normal / length


@dataclass(frozen=True, eq=False)
class MeshHalf:
    """The part of a mesh on one side of a plane (see :func:`half_at_plane`).

    Attributes
    ----------
    mesh : TriMesh
    on_plane : (n,) bool
        Its vertices on the plane.
    vertex_origin : (n,) int64
        The input vertex each vertex is (moved onto the plane if it was that near), or -1.
    cut_edge : (n,) int64
        The input edge whose crossing of the plane each vertex is, or -1.
    face_origin : (m,) int64
        The input face each triangle is a piece of.
    """

    mesh: TriMesh
    on_plane: np.ndarray
    vertex_origin: np.ndarray
    cut_edge: np.ndarray
    face_origin: np.ndarray

    def edges_of(self, source, marked):
        """(nE',) bool the edges of the half lying along the edges ``marked`` ((nE,) bool)
        of the input ``source`` (the TriMesh it was cut from)."""
        EV = self.mesh.EV
        origin, cut = self.vertex_origin[EV], self.cut_edge[EV]
        along = np.full(len(EV), -1, dtype=np.int64)
        both = (origin >= 0).all(axis=1)
        keys = np.sort(source.EV, axis=1) @ np.array([source.n_vertices, 1])
        order = np.argsort(keys)
        wanted = np.sort(origin[both], axis=1) @ np.array([source.n_vertices, 1])
        at = np.minimum(np.searchsorted(keys, wanted, sorter=order), len(keys) - 1)
        along[both] = np.where(keys[order[at]] == wanted, order[at], -1)
        for end in (0, 1):  # from an input vertex to the crossing of one of its edges
            half = (origin[:, end] >= 0) & (cut[:, 1 - end] >= 0)
            e = cut[half, 1 - end]
            along[half] = np.where((source.EV[e] == origin[half, end][:, None]).any(axis=1), e, -1)
        marked = np.asarray(marked, dtype=bool)
        return (along >= 0) & marked[np.maximum(along, 0)]


def half_at_plane(mesh, point, normal):
    """The part of a mesh on the side of a plane its normal points to, cut along the plane.

    Vertices nearer the plane than ``SNAP`` of their shortest edge are moved onto it (no
    sliver triangles along the cut); triangles across it are clipped and split in
    triangles; triangles lying in the plane are left out.

    Parameters
    ----------
    mesh : TriMesh
    point, normal : (3,) float
        A point of the plane and its normal.

    Returns
    -------
    MeshHalf
        The kept side, its vertices the kept input vertices (in order) then the points
        where edges cross the plane.

    Raises
    ------
    MeshError
        Nothing of the mesh lies on the normal's side.
    """
    normal = _unit(normal)
    V, F, EV = mesh.V, mesh.F, mesh.EV
    distance = (V - np.asarray(point, dtype=np.float64)) @ normal
    lengths = np.linalg.norm(V[EV[:, 0]] - V[EV[:, 1]], axis=1)
    shortest = np.full(len(V), np.inf)
    np.minimum.at(shortest, EV.ravel(), np.repeat(lengths, 2))
    snapped = np.abs(distance) < SNAP * shortest
    V = V - np.where(snapped, distance, 0.0)[:, None] * normal
    distance = np.where(snapped, 0.0, distance)
    side = np.sign(distance).astype(np.int64)

    crossing = side[EV[:, 0]] * side[EV[:, 1]] < 0
    t = distance[EV[crossing, 0]] / (distance[EV[crossing, 0]] - distance[EV[crossing, 1]])
    a, b = V[EV[crossing, 0]], V[EV[crossing, 1]]
    cut_points = a + t[:, None] * (b - a)
    cut_points -= ((cut_points - np.asarray(point, dtype=np.float64)) @ normal)[:, None] * normal
    cut_id = np.full(mesh.n_edges, -1, dtype=np.int64)
    cut_id[crossing] = len(V) + np.arange(crossing.sum())

    # each triangle clipped to the kept side: its kept corners and, after each corner,
    # the crossing of the edge that leaves it, in order (at most four points)
    emitted = np.full((len(F), 6), -1, dtype=np.int64)
    for k in range(3):
        emitted[:, 2 * k] = np.where(side[F[:, k]] >= 0, F[:, k], -1)
        emitted[:, 2 * k + 1] = cut_id[mesh.FE[:, k]]
    keep = np.flatnonzero((side[F] > 0).any(axis=1))
    if not keep.size:
        raise MeshError("No part of the mesh lies on the mirror plane's positive side.")
    emitted = emitted[keep]
    order = np.argsort(emitted < 0, axis=1, kind="stable")
    emitted = np.take_along_axis(emitted, order, axis=1)
    count = (emitted >= 0).sum(axis=1)
    triangles = np.concatenate([emitted[count >= j + 2][:, [0, j, j + 1]] for j in (1, 2)])  # a fan
    face_origin = np.concatenate([keep[count >= j + 2] for j in (1, 2)])
    all_V = np.concatenate([V, cut_points])
    used = np.unique(triangles)
    index = np.full(len(all_V), -1, dtype=np.int64)
    index[used] = np.arange(len(used))
    on_plane = np.r_[distance == 0, np.ones(len(cut_points), dtype=bool)][used]
    vertex_origin = np.r_[np.arange(len(V)), np.full(len(cut_points), -1)][used]
    cut_edge = np.r_[np.full(len(V), -1), np.flatnonzero(crossing)][used]
    return MeshHalf(TriMesh(all_V[used], index[triangles]), on_plane, vertex_origin, cut_edge, face_origin)


def mirror_welded(V, faces, point, normal, on_plane):
    """A polygon mesh and its mirror image about a plane, welded where it touches it.

    Parameters
    ----------
    V : (n, 3) float
    faces : list of (k,) int
        Polygons, oriented.
    point, normal : (3,) float
        The plane.
    on_plane : (n,) bool
        The vertices to weld: moved onto the plane, shared by both halves.

    Returns
    -------
    V : (n', 3) float64
        The vertices, those off the plane then their mirror images.
    faces : list of (k,) int64
        The polygons, then their mirror images (reversed: the orientation carries over).
    """
    normal = _unit(normal)
    on_plane = np.asarray(on_plane, dtype=bool)
    V = np.array(V, dtype=np.float64)
    distance = (V - np.asarray(point, dtype=np.float64)) @ normal
    V[on_plane] -= distance[on_plane, None] * normal
    off = np.flatnonzero(~on_plane)
    image = np.arange(len(V))
    image[off] = len(V) + np.arange(off.size)
    mirrored = V[off] - 2 * distance[off, None] * normal
    faces = [np.asarray(f, dtype=np.int64) for f in faces]
    return np.concatenate([V, mirrored]), faces + [image[f[::-1]] for f in faces]
