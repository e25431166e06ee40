"""Conjugate fields (Liu, Xu, Wang, Liu, Jin and Wang 2011, "Conjugate direction fields
for architectural geometry"; the PolyVector form of Diamanti et al. 2014).

Two tangent vectors u, v are conjugate when ``u^T S v = 0`` for the shape operator S.
A 2^2 PolyVector (N = 4 with sign symmetry, roots ``u, v, -u, -v``) is deformed toward
the nearest conjugate field by alternating a local step, the closest conjugate pair in
every face (normalised to unit vectors), and a global step, the smoothest PolyVector
near those pairs, with the weight of "near" growing every iteration.

Example: A few iterations bring the vase's 2^2 field closer to conjugate

>>> import numpy as np
>>> import core
>>> vase = core.read_mesh("../shared/data/vase.off")
>>> bundle = core.FaceTangentBundle(core.TriMesh(vase.V, vase.F))
>>> result = core.conjugate_field(bundle, iterations=5)
>>> bool(result.errors[-1] < result.errors[0])
True
"""

from dataclasses import dataclass

import numpy as np

from .curvature import shape_operator
from .errors import FieldError
from .field import CartesianField
from .polyvector import PolyVectorSolver, polyvector_field
from .representations import raw_to_polyvector


@dataclass(frozen=True, eq=False)
class ConjugateField:
    """Result of :func:`conjugate_field`.

    Attributes
    ----------
    field : CartesianField, kind "polyvector", N = 4.
    errors : (iterations + 1,) float64, area-weighted mean conjugacy error of the start
        field and after every global step.
    """

    field: CartesianField
    errors: np.ndarray


def _pair(field):
    raw = field.raw
    return raw[:, 0], raw[:, 1]


def conjugacy_error(field, S=None):
    """How far a 2^2 field's two directions are from conjugate, per face.

    Parameters
    ----------
    field : CartesianField
        A 4-field on a FaceTangentBundle (its first two vectors u, v are used).
    S : (nF, 2, 2) float64, optional
        Shape operators (default :func:`shape_operator`).

    Returns
    -------
    (nF,) float64
        ``|u^T S v| / (|S| |u| |v|)``, ``|S|`` the larger absolute principal curvature; 0 on
        flat faces.
    """
    if field.N != 4:
        raise FieldError("Conjugacy is defined for 2^2 fields (N = 4).")
    S = shape_operator(field.bundle) if S is None else S
    u, v = _pair(field)
    uv = np.stack([u.real, u.imag], -1), np.stack([v.real, v.imag], -1)
    value = np.einsum("fi,fij,fj->f", uv[0], S, uv[1])
    size = np.abs(np.linalg.eigvalsh(S)).max(axis=1) * np.abs(u) * np.abs(v)
    return np.divide(np.abs(value), size, out=np.zeros(len(u)), where=size > 1e-300)


def closest_conjugate_pair(u, v, S):
    """The pair (u', v') nearest to (u, v) in the least-squares sense with ``u'^T S v' = 0``.

    In S's eigenbasis the Lagrange conditions decouple per axis j:
    ``u'_j = (u_j - m k_j v_j) / (1 - m^2 k_j^2)`` and the same with u, v swapped, for the
    multiplier m solving ``sum_j k_j u'_j v'_j = 0`` on ``|m| < 1 / max |k|``; it is found
    by bisection on each side of 0, keeping the nearer solution.

    Parameters
    ----------
    u, v : (n,) complex128
        Vectors in the face bases.
    S : (n, 2, 2) float64
        Symmetric shape operators.

    Returns
    -------
    ((n,) complex128, (n,) complex128)
    """
    k, d = np.linalg.eigh(S)  # k (n, 2), d (n, 2, 2): columns are the directions
    uc = np.einsum("fij,fi->fj", d, np.stack([u.real, u.imag], -1))
    vc = np.einsum("fij,fi->fj", d, np.stack([v.real, v.imag], -1))
    kmax = np.abs(k).max(axis=1)
    curved = kmax > 1e-12 * max(kmax.max(), 1e-300)
    bound = np.where(curved, 0.999999 / np.where(curved, kmax, 1.0), 0.0)

    def solution(m):
        denom = 1.0 - (m[:, None] * k) ** 2
        return (uc - m[:, None] * k * vc) / denom, (vc - m[:, None] * k * uc) / denom

    def g(m):
        a, b = solution(m)
        return np.sum(k * a * b, axis=1)

    g0 = g(np.zeros(len(u)))
    best_m = np.zeros(len(u))
    best_cost = np.full(len(u), np.inf)
    for side in (-1.0, 1.0):
        lo, hi = np.zeros(len(u)), side * bound
        g_lo, g_hi = g0, g(hi)
        ok = curved & (np.sign(g_lo) != np.sign(g_hi))
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            g_mid = g(mid)
            same = np.sign(g_mid) == np.sign(g_lo)
            lo, g_lo = np.where(same, mid, lo), np.where(same, g_mid, g_lo)
            hi = np.where(same, hi, mid)
        m = 0.5 * (lo + hi)
        a, b = solution(m)
        cost = np.sum((a - uc) ** 2 + (b - vc) ** 2, axis=1)
        better = ok & (cost < best_cost)
        best_m, best_cost = np.where(better, m, best_m), np.where(better, cost, best_cost)
    a, b = solution(best_m)
    keep = (~curved) | (g0 == 0) | ~np.isfinite(best_cost)
    a = np.where(keep[:, None], uc, a)
    b = np.where(keep[:, None], vc, b)
    ua = np.einsum("fij,fj->fi", d, a)
    vb = np.einsum("fij,fj->fi", d, b)
    return ua[:, 0] + 1j * ua[:, 1], vb[:, 0] + 1j * vb[:, 1]


def conjugate_field(bundle, hard_spaces=(), hard_vectors=None, start=None, iterations=100,
                    proximity=1.0, growth=1.25, tolerance=1e-4, progress=None):
    """A smooth conjugate 2^2 field.

    Parameters
    ----------
    bundle : FaceTangentBundle
    hard_spaces, hard_vectors : (h,) int64 and (h,) complex or (h, 3) float
        Hard root constraints as in :func:`polyvector_field`; constrained faces keep their
        vectors (they are not projected).
    start : CartesianField with N = 4, optional
        Field to deform; by default the smoothest sign-symmetric 4-PolyVector under the
        hard constraints.
    iterations : int
        Maximum number of local-global iterations.
    proximity, growth : float
        Weight of the local step's pairs in the first global step, multiplied by
        ``growth`` every iteration.
    tolerance : float
        Stop when the mean conjugacy error falls below ``tolerance`` times its start.
    progress : callable(fraction, text), optional
        Called before every iteration; an exception it raises stops the iteration.

    Returns
    -------
    ConjugateField
    """
    if not bundle.has_cochain_complex:
        raise FieldError("Conjugate fields need a face-based tangent bundle.")
    S = shape_operator(bundle)
    if start is None:
        start = polyvector_field(bundle, 4, hard_spaces, hard_vectors, sign_symmetric=True)
    elif start.N != 4:
        raise FieldError(f"Conjugate fields are 2^2 fields (N = 4); the start field has N = {start.N}.")
    fixed = np.zeros(bundle.n_spaces, dtype=bool)
    fixed[np.asarray(hard_spaces, dtype=np.int64).ravel()] = True
    weights = bundle.masses / bundle.masses.sum()
    field = start
    errors = [float(weights @ conjugacy_error(field, S))]
    weight = float(proximity)
    for i in range(int(iterations)):
        if errors[-1] <= tolerance * errors[0]:
            break
        if progress is not None:
            progress(i / iterations, f"conjugate field, iteration {i + 1}")
        u, v = _pair(field)
        pu, pv = closest_conjugate_pair(u, v, S)
        # conjugacy is about directions: unit targets keep the field away from collapsing
        # root pairs (a PolyVector can pass through u = 0 between constraints)
        pu, pv = pu / np.maximum(np.abs(pu), 1e-300), pv / np.maximum(np.abs(pv), 1e-300)
        pu, pv = np.where(fixed, u, pu), np.where(fixed, v, pv)
        target = raw_to_polyvector(np.stack([pu, pv, -pu, -pv], axis=1))
        solver = PolyVectorSolver(bundle, 4, hard_spaces, hard_vectors, sign_symmetric=True, proximity=weight)
        field = solver.solve(target)
        errors.append(float(weights @ conjugacy_error(field, S)))
        weight *= growth
    return ConjugateField(field, np.asarray(errors))
