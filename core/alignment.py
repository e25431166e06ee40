"""Alignment sources: mesh edges turned into per-face constraint directions.

Example: directions along the rocker arm's sharp edges, one unit vector per face that touches one

>>> import numpy as np
>>> import core
>>> rocker = core.read_mesh("../shared/data/rocker-arm1250.off")
>>> mesh = core.TriMesh(rocker.V, rocker.F)
>>> sharp = core.sharp_edges(mesh, np.radians(40))
>>> faces, directions = core.edge_constraints(mesh, sharp)
>>> bool(sharp.any()), directions.shape == (len(faces), 3)
(True, True)
>>> bool(np.allclose(np.linalg.norm(directions, axis=1), 1))
True
"""

import numpy as np

from .errors import FieldError


def dihedral_angles(mesh):
    """Angle between the normals of the two faces of every edge.

    Parameters
    ----------
    mesh : TriMesh

    Returns
    -------
    (nE,) float64
        0 on flat edges, pi on a fold, 0 on boundary edges.
    """
    n = mesh.face_normals
    EF = mesh.EF
    inner = EF[:, 1] >= 0
    angle = np.zeros(mesh.n_edges)
    cos = np.einsum("ij,ij->i", n[EF[inner, 0]], n[EF[inner, 1]])
    angle[inner] = np.arccos(np.clip(cos, -1.0, 1.0))
    return angle


def sharp_edges(mesh, angle):
    """Inner edges whose dihedral angle exceeds ``angle``.

    Parameters
    ----------
    mesh : TriMesh
    angle : float
        Radians.

    Returns
    -------
    (nE,) bool
    """
    return (dihedral_angles(mesh) > angle) & (mesh.EF[:, 1] >= 0)


def edge_constraints(mesh, edges, smoothing=0):
    """One constraint direction per face that touches a chosen edge: the edge's direction.

    Parameters
    ----------
    mesh : TriMesh
    edges : (nE,) bool mask or (k,) int64 edge ids.
    smoothing : int
        Rounds of averaging every chosen edge's direction (as a line) with its neighbours
        along a chain of chosen edges, before it is projected into the face's plane. A
        feature line of a coarse triangulation zig-zags, and following every zig and zag
        exactly costs singularities; 0 follows the edges exactly.

    Returns
    -------
    faces : (m,) int64, distinct faces next to a chosen edge.
    directions : (m, 3) float64, unit vectors along the chosen edge of each face (the
        longest one where a face has several).

    Raises FieldError when no edge is chosen.
    """
    edges = np.asarray(edges)
    ids = np.flatnonzero(edges) if edges.dtype == bool else edges.astype(np.int64).ravel()
    if ids.size == 0:
        raise FieldError("No edges to align to: the chosen set of edges is empty.")
    vec = mesh.V[mesh.EV[ids, 1]] - mesh.V[mesh.EV[ids, 0]]
    length = np.linalg.norm(vec, axis=1)
    unit = vec / length[:, None]
    if smoothing:
        unit = _smoothed_along_chains(mesh, ids, unit, int(smoothing))
    faces = mesh.EF[ids].ravel()
    owner = np.repeat(np.arange(ids.size), 2)
    keep = faces >= 0
    faces, owner = faces[keep], owner[keep]
    # per face, the longest chosen edge
    order = np.lexsort((-length[owner], faces))
    faces, owner = faces[order], owner[order]
    first = np.r_[True, faces[1:] != faces[:-1]]
    faces, directions = faces[first], unit[owner[first]]
    if smoothing:
        n = mesh.face_normals[faces]
        directions = directions - np.einsum("ij,ij->i", directions, n)[:, None] * n
        directions /= np.linalg.norm(directions, axis=1)[:, None]
    return faces, directions


def _smoothed_along_chains(mesh, ids, unit, rounds):
    """(k, 3) unit directions of the chosen edges ``ids`` averaged ``rounds`` times with
    the chosen edges that continue them through a vertex of exactly two chosen edges
    (directions and their opposites count the same)."""
    ends = mesh.EV[ids].ravel()
    count = np.bincount(ends, minlength=len(mesh.V))
    owner = np.repeat(np.arange(ids.size), 2)
    inner = count[ends] == 2
    order = np.argsort(ends[inner], kind="stable")
    pairs = owner[inner][order].reshape(-1, 2)  # the two chosen edges at every chain vertex
    a, b = pairs[:, 0], pairs[:, 1]
    for _ in range(rounds):
        sign = np.sign(np.einsum("ij,ij->i", unit[a], unit[b]))[:, None]
        total = unit.copy()
        np.add.at(total, a, sign * unit[b])
        np.add.at(total, b, sign * unit[a])
        norm = np.linalg.norm(total, axis=1)
        unit = np.where(norm[:, None] > 1e-12, total / np.maximum(norm, 1e-300)[:, None], unit)
    return unit


def stroke_constraints(mesh, strokes, max_distance=None, spacing=None):
    """Per-face constraint directions from polylines drawn on or near the surface.

    Every stroke segment is sampled every ``spacing`` (default half the mean edge
    length); a sample takes the face whose barycenter is nearest, and the segment's
    direction projected into that face's plane. A face reached by several samples gets
    their line average (directions and their opposites count the same).

    Parameters
    ----------
    mesh : TriMesh
    strokes : sequence of (m_i, 3) float arrays, the polylines' points (m_i >= 2).
    max_distance : float, optional
        Samples farther than this from the nearest barycenter are ignored (default: 5% of
        the bounding-box diagonal).

    Returns
    -------
    faces : (k,) int64, distinct; directions : (k, 3) float64, unit.

    Raises FieldError when no stroke has a segment near the surface.
    """
    edge_len = np.linalg.norm(mesh.V[mesh.EV[:, 1]] - mesh.V[mesh.EV[:, 0]], axis=1).mean()
    spacing = 0.5 * edge_len if spacing is None else float(spacing)
    max_distance = 0.05 * mesh.bounding_box_diagonal if max_distance is None else float(max_distance)
    points, directions = [], []
    for stroke in strokes:
        P = np.asarray(stroke, dtype=np.float64).reshape(-1, 3)
        if len(P) < 2 or not np.all(np.isfinite(P)):
            continue
        seg = P[1:] - P[:-1]
        length = np.linalg.norm(seg, axis=1)
        keep = length > 0
        seg, start, length = seg[keep], P[:-1][keep], length[keep]
        count = np.maximum(1, np.ceil(length / spacing).astype(np.int64))
        owner = np.repeat(np.arange(len(seg)), count)
        t = (np.arange(owner.size) - np.repeat(np.cumsum(count) - count, count) + 0.5) / count[owner]
        points.append(start[owner] + t[:, None] * seg[owner])
        directions.append(seg[owner] / length[owner, None])
    if not points:
        raise FieldError("No stroke has two distinct points to take a direction from.")
    points, directions = np.concatenate(points), np.concatenate(directions)
    distance, face = mesh.barycenter_tree.query(points)
    near = distance <= max_distance
    if not np.any(near):
        raise FieldError("No stroke passes near the surface: draw the guide strokes on the mesh.")
    face, directions = face[near], directions[near]
    normal = mesh.face_normals[face]
    tangent = directions - np.einsum("ij,ij->i", directions, normal)[:, None] * normal
    length = np.linalg.norm(tangent, axis=1)
    ok = length > 1e-6
    face, tangent = face[ok], tangent[ok] / length[ok, None]
    if face.size == 0:
        raise FieldError("The strokes run along the surface normals; they give no tangent direction.")
    # line average per face: doubled angles in a face basis
    bx = mesh.V[mesh.F[face, 1]] - mesh.V[mesh.F[face, 0]]
    bx /= np.linalg.norm(bx, axis=1, keepdims=True)
    by = np.cross(mesh.face_normals[face], bx)
    z = np.einsum("ij,ij->i", tangent, bx) + 1j * np.einsum("ij,ij->i", tangent, by)
    faces, inverse = np.unique(face, return_inverse=True)
    total = np.bincount(inverse, weights=(z ** 2).real) + 1j * np.bincount(inverse, weights=(z ** 2).imag)
    first = np.zeros(faces.size, dtype=np.int64)
    first[inverse[::-1]] = np.arange(face.size)[::-1]
    magnitude = np.abs(total)
    # where crossing samples cancel, the first sample decides
    half = np.where(magnitude > 1e-9, np.sqrt(total / np.maximum(magnitude, 1e-300)), z[first])
    fx, fy = bx[first], by[first]
    return faces, half.real[:, None] * fx + half.imag[:, None] * fy
