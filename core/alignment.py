"""Alignment sources: mesh edges turned into per-face constraint directions."""

import numpy as np

from .errors import FieldError


def dihedral_angles(mesh):
    """(nE,) float64 angle between the normals of the two faces of every edge (0 on flat
    edges, pi on a fold; 0 on boundary edges)."""
    n = mesh.face_normals
    EF = mesh.EF
    inner = EF[:, 1] >= 0
    angle = np.zeros(mesh.n_edges)
    cos = np.einsum("ij,ij->i", n[EF[inner, 0]], n[EF[inner, 1]])
    angle[inner] = np.arccos(np.clip(cos, -1.0, 1.0))
    return angle


def sharp_edges(mesh, angle):
    """(nE,) bool: inner edges whose dihedral angle exceeds ``angle`` (radians)."""
    return (dihedral_angles(mesh) > angle) & (mesh.EF[:, 1] >= 0)


def edge_constraints(mesh, edges):
    """One constraint direction per face that touches a chosen edge: the edge's direction.

    Parameters
    ----------
    mesh : TriMesh
    edges : (nE,) bool mask or (k,) int64 edge ids.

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
    faces = mesh.EF[ids].ravel()
    owner = np.repeat(np.arange(ids.size), 2)
    keep = faces >= 0
    faces, owner = faces[keep], owner[keep]
    # per face, the longest chosen edge
    order = np.lexsort((-length[owner], faces))
    faces, owner = faces[order], owner[order]
    first = np.r_[True, faces[1:] != faces[:-1]]
    return faces[first], vec[owner[first]] / length[owner[first], None]
