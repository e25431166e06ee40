"""Principal curvature directions per face, from a fitted shape operator.

Example: on a sphere of radius r both principal curvatures are about 1 / r

>>> import numpy as np
>>> import core
>>> sphere = core.read_mesh("../shared/data/spherers.obj")
>>> mesh = core.TriMesh(sphere.V, sphere.F)
>>> radius = np.linalg.norm(mesh.V - mesh.V.mean(axis=0), axis=1).mean()
>>> pc = core.principal_curvature(core.FaceTangentBundle(mesh))
>>> bool(np.allclose(np.median(np.abs(pc.k_max)) * radius, 1, atol=0.1))
True
"""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class PrincipalCurvature:
    """Per-face principal curvatures and directions.

    Attributes
    ----------
    k_max, k_min : (nF,) float64      principal curvatures, ``|k_max| >= |k_min|``.
    d_max, d_min : (nF,) complex128   unit directions (face bases) of k_max and k_min.
    confidence : (nF,) float64        anisotropy ``(|k_max| - |k_min|) / (|k_max| + |k_min|)``
                                      in [0, 1]: 0 where the surface is umbilic or flat.
    """

    k_max: np.ndarray
    k_min: np.ndarray
    d_max: np.ndarray
    d_min: np.ndarray
    confidence: np.ndarray


def shape_operator(bundle):
    """Symmetric shape operator of every face, in the face basis.

    S is the least-squares fit of ``S e_k = n_(k+1) - n_k`` over the face's three edges
    e_k, with n the area-weighted vertex normals (Rusinkiewicz 2004).

    Parameters
    ----------
    bundle : FaceTangentBundle

    Returns
    -------
    (nF, 2, 2) float64
    """
    mesh = bundle.mesh
    V, F = mesh.V, mesh.F
    normals = mesh.vertex_normals
    nF = len(F)
    A = np.zeros((nF, 6, 3))
    rhs = np.zeros((nF, 6))
    for k in range(3):
        a, b = F[:, k], F[:, (k + 1) % 3]
        e = bundle.to_intrinsic(np.arange(nF), V[b] - V[a])
        dn = bundle.to_intrinsic(np.arange(nF), normals[b] - normals[a])
        # [[s_xx, s_xy], [s_xy, s_yy]] (ex, ey) = (dnx, dny)
        A[:, 2 * k, 0], A[:, 2 * k, 1] = e.real, e.imag
        A[:, 2 * k + 1, 1], A[:, 2 * k + 1, 2] = e.real, e.imag
        rhs[:, 2 * k], rhs[:, 2 * k + 1] = dn.real, dn.imag
    AtA = np.einsum("fij,fik->fjk", A, A)
    Atb = np.einsum("fij,fi->fj", A, rhs)
    sxx, sxy, syy = np.linalg.solve(AtA, Atb[..., None])[..., 0].T
    return np.stack([np.stack([sxx, sxy], -1), np.stack([sxy, syy], -1)], -2)


def principal_curvature(bundle):
    """Principal curvatures and directions of every face: the eigenvalues and eigenvectors
    of :func:`shape_operator`.

    Parameters
    ----------
    bundle : FaceTangentBundle

    Returns
    -------
    PrincipalCurvature
    """
    nF = bundle.n_spaces
    S = shape_operator(bundle)
    values, vectors = np.linalg.eigh(S)
    bigger = np.abs(values[:, 1]) >= np.abs(values[:, 0])
    i_max = np.where(bigger, 1, 0)
    i_min = 1 - i_max
    rows = np.arange(nF)
    k_max, k_min = values[rows, i_max], values[rows, i_min]
    d_max = vectors[rows, 0, i_max] + 1j * vectors[rows, 1, i_max]
    d_min = vectors[rows, 0, i_min] + 1j * vectors[rows, 1, i_min]
    total = np.abs(k_max) + np.abs(k_min)
    confidence = np.divide(np.abs(k_max) - np.abs(k_min), total, out=np.zeros(nF), where=total > 1e-300)
    return PrincipalCurvature(k_max, k_min, d_max, d_min, confidence)
