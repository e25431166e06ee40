"""Sample points on a mesh: uniformly by area, or Poisson-disk (a minimum spacing).

Example: area-uniform points lie on their faces

>>> import numpy as np
>>> import core
>>> bumpy = core.read_mesh("../shared/data/bumpy.off")
>>> mesh = core.TriMesh(bumpy.V, bumpy.F)
>>> bundle = core.FaceTangentBundle(mesh)
>>> faces, points = core.sample_uniform(mesh, 100)
>>> normals = mesh.face_normals[faces]
>>> bool(np.allclose(np.einsum("ij,ij->i", points - mesh.V[mesh.F[faces, 0]], normals), 0))
True
"""

import numpy as np
from scipy.spatial import cKDTree


def sample_uniform(mesh, count, seed=0):
    """Area-uniform random points.

    Parameters
    ----------
    mesh : TriMesh
    count : int
    seed : int

    Returns
    -------
    faces : (count,) int64
    points : (count, 3) float64
    """
    rng = np.random.default_rng(seed)
    area = mesh.face_areas
    faces = rng.choice(len(area), size=int(count), p=area / area.sum())
    r1, r2 = rng.random(int(count)), rng.random(int(count))
    s = np.sqrt(r1)
    bary = np.stack([1 - s, s * (1 - r2), s * r2], axis=1)
    points = np.einsum("ij,ijk->ik", bary, mesh.V[mesh.F[faces]])
    return faces.astype(np.int64), points


def poisson_disk_select(points, radius, seed=0):
    """Greedy Poisson-disk subset: points no two of which are closer than ``radius``.

    Parameters
    ----------
    points : (n, 3) float64
    radius : float
    seed : int
        Fixes the random order in which points are taken.

    Returns
    -------
    (k,) int64 indices, in that order
    """
    rng = np.random.default_rng(seed)
    order = rng.permutation(len(points))
    neighbours = cKDTree(points).query_ball_point(points[order], radius)
    rank = np.empty(len(points), dtype=np.int64)
    rank[order] = np.arange(len(points))
    removed = np.zeros(len(points), dtype=bool)
    chosen = []
    for i, near in zip(order, neighbours):
        if not removed[i]:
            chosen.append(i)
            removed[near] = True
    return np.asarray(chosen, dtype=np.int64)


def sample_poisson_disk(mesh, spacing, seed=0):
    """Points at least ``spacing`` apart (Euclidean), covering the surface.

    Parameters
    ----------
    mesh : TriMesh
    spacing : float
    seed : int

    Returns
    -------
    faces : (k,) int64
    points : (k, 3) float64
    """
    area = mesh.face_areas.sum()
    candidates = int(min(5_000_000, max(100, 8 * area / (spacing ** 2))))
    faces, points = sample_uniform(mesh, candidates, seed)
    keep = poisson_disk_select(points, spacing, seed)
    return faces[keep], points[keep]
