"""Picking a mesh's face with a ray, as a viewport tool does under the mouse.

Example: a ray down the z axis meets the unit square's triangle under it

>>> import numpy as np
>>> import core
>>> mesh = core.TriMesh(np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.0]]), np.array([[0, 1, 2], [0, 2, 3]]))
>>> face, point = core.ray_hit(mesh, [0.25, 0.75, 1.0], [0, 0, -1.0])
>>> int(face), point.tolist()
(1, [0.25, 0.75, 0.0])
"""

import numpy as np


def ray_hit(mesh, origin, direction):
    """The first face a ray meets, and where.

    Parameters
    ----------
    mesh : TriMesh
    origin, direction : (3,) array_like of float
        The ray ``origin + t direction``, t >= 0.

    Returns
    -------
    (int, (3,) float64)
        The face and the point, or (-1, None) where the ray meets no face.
    """
    origin = np.asarray(origin, dtype=np.float64)
    direction = np.asarray(direction, dtype=np.float64)
    a, b, c = (mesh.V[mesh.F[:, k]] for k in range(3))
    ab, ac = b - a, c - a
    p = np.cross(direction, ac)
    det = np.einsum("ij,ij->i", ab, p)
    scale = np.linalg.norm(ab, axis=1) * np.linalg.norm(ac, axis=1) * np.linalg.norm(direction)
    ok = np.abs(det) > 1e-12 * scale  # rays along a face's plane miss it
    inv = np.divide(1.0, det, out=np.zeros_like(det), where=ok)
    s = origin - a
    u = np.einsum("ij,ij->i", s, p) * inv
    q = np.cross(s, ab)
    v = (q @ direction) * inv
    t = np.einsum("ij,ij->i", ac, q) * inv
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t >= 0)
    if not hit.any():
        return -1, None
    candidates = np.flatnonzero(hit)
    face = candidates[np.argmin(t[candidates])]
    return int(face), origin + t[face] * direction
