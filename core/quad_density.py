"""How dense the quads of a remesh are, face by face: following curvature, and kept
within a chord tolerance of a curved surface.

Example: on a box whose top is bent, the quads gather on the bend and the count stays

>>> import numpy as np
>>> from core import FaceTangentBundle, TriMesh
>>> from core.quad_density import quad_density
>>> x, y = np.meshgrid(np.linspace(0, 1, 21), np.linspace(0, 1, 21), indexing="ij")
>>> V = np.c_[x.ravel(), y.ravel(), 0.3 * np.exp(-((x.ravel() - 0.5) / 0.1) ** 2)]
>>> i, j = np.meshgrid(np.arange(20), np.arange(20), indexing="ij")
>>> a = (i * 21 + j).ravel()
>>> F = np.r_[np.c_[a, a + 21, a + 22], np.c_[a, a + 22, a + 1]]
>>> mesh = TriMesh(V, F)
>>> density = quad_density(mesh, FaceTangentBundle(mesh), 0.1, 1.0, None)
>>> bend = np.abs(mesh.barycenters[:, 0] - 0.5) < 0.1
>>> bool(density[bend].mean() > 1 > density[~bend].mean())
True
>>> bool(np.isclose(np.sum(mesh.face_areas * density ** 2), mesh.face_areas.sum()))
True
"""

import numpy as np

from .curvature import principal_curvature
from .errors import FieldError


def _smoothed(bundle, values, rounds):
    """(nF,) float64 per-face values averaged with their neighbours ``rounds`` times."""
    adj = bundle.adjacency
    counts = 1 + np.bincount(adj.ravel(), minlength=bundle.n_spaces)
    for _ in range(rounds):
        total = values.copy()
        np.add.at(total, adj[:, 0], values[adj[:, 1]])
        np.add.at(total, adj[:, 1], values[adj[:, 0]])
        values = total / counts
    return values


def _keeping_the_count(mesh, density):
    """The density scaled so that ``sum(A d^2) = sum(A)``: the quad count stays."""
    area = mesh.face_areas
    return density / np.sqrt(np.sum(area * density ** 2) / area.sum())


def curvature_density(mesh, bundle, adaptive, smoothing=10):
    """Per-face density multiplier for quads that follow curvature.

    The curvature magnitude ``sqrt(k1^2 + k2^2)`` per face, smoothed by ``smoothing``
    rounds of averaging with the neighbours, gives ``d = (c / mean c) ** adaptive``
    (clipped to [1/4, 4]), scaled so that ``sum(A d^2) = sum(A)``: the quad count stays.

    Parameters
    ----------
    mesh : TriMesh
    bundle : FaceTangentBundle of ``mesh``
    adaptive : float in [0, 1]
    smoothing : int

    Returns
    -------
    (nF,) float64
    """
    if not 0 <= adaptive <= 1:
        raise FieldError("The adaptive density must be between 0 and 1.")
    pc = principal_curvature(bundle)
    c = _smoothed(bundle, np.sqrt(pc.k_max ** 2 + pc.k_min ** 2), smoothing)
    area = mesh.face_areas
    mean = np.sum(area * c) / area.sum()
    return _keeping_the_count(mesh, np.clip((np.maximum(c, 1e-12 * mean) / mean) ** adaptive, 0.25, 4.0))


def chord_density(bundle, spacing, tolerance, smoothing=10):
    """Density multiplier that keeps quads within a tolerance of a curved surface.

    A quad of side s across a curvature k (the larger principal curvature, smoothed by
    ``smoothing`` rounds of averaging with the neighbours) strays from the surface by
    about k s^2 / 4 (its diagonal, s sqrt 2, as a chord of a circle of radius 1 / k);
    where that exceeds the tolerance its side shrinks to ``sqrt(4 tolerance / k)``, at
    most by a third (more makes a grid that rounds less readily onto the integers). Only
    triangles smaller than half a quad count: larger ones are flat pieces of the surface,
    which their estimated curvature is not.

    Parameters
    ----------
    bundle : FaceTangentBundle
    spacing : float
        The quads' side at uniform density.
    tolerance : float
        Largest distance from the surface, a length.
    smoothing : int

    Returns
    -------
    (nF,) float64 or None
        The multiplier (1 or more, not normalized), or None where no face needs to be denser.
    """
    pc = principal_curvature(bundle)
    k = _smoothed(bundle, np.maximum(np.abs(pc.k_max), np.abs(pc.k_min)), smoothing)
    density = np.clip(np.sqrt(k * spacing ** 2 / (4 * tolerance)), 1.0, 1.5)
    side = np.sqrt(4 * bundle.mesh.face_areas / np.sqrt(3))  # of an equilateral triangle of that area
    density[side > spacing / 2] = 1.0
    return density if np.any(density > 1) else None


def quad_density(mesh, bundle, spacing, adaptive, chord_tolerance):
    """Per-face multiplier of the quad density, from curvature and a chord tolerance.

    Parameters
    ----------
    mesh : TriMesh
    bundle : FaceTangentBundle of ``mesh``
    spacing : float
        The quads' side at uniform density.
    adaptive : float in [0, 1]
        How much the density follows curvature (see :func:`curvature_density`; 0: not).
    chord_tolerance : float or None
        Largest distance of a quad from the surface, as a fraction of the bounding-box
        diagonal (see :func:`chord_density`; None or 0: no limit).

    Returns
    -------
    (nF,) float64 or None
        The multiplier, scaled so that the quad count stays; None where it is 1
        everywhere.
    """
    density = curvature_density(mesh, bundle, adaptive) if adaptive > 0 else None
    denser = chord_density(bundle, spacing, chord_tolerance * mesh.bounding_box_diagonal) if chord_tolerance else None
    if denser is not None:
        density = _keeping_the_count(mesh, denser * (1.0 if density is None else density))
    return density
