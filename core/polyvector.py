"""PolyVector fields (Diamanti, Vaxman, Panozzo and Sorkine 2014, "Designing N-PolyVector
fields with complex polynomials").

A PolyVector stores, per tangent space, the coefficients ``a_0 .. a_(N-1)`` of the monic
polynomial ``P(z) = z^N + a_(N-1) z^(N-1) + ... + a_0`` whose roots are the N vectors.
Rotating every root by ``r`` multiplies ``a_k`` by ``r^(N-k)``, so the smoothness energy
is a sum of power-connection Dirichlet energies, one per coefficient. Constraining a
vector v to be a root, ``P(v) = 0``, is linear in the coefficients, which makes the
whole design problem one sparse linear solve:

    minimise  smoothness * E_smooth(a) + rosy * sum_f m_f sum_(k >= 1) |a_k|^2
              + alignment * sum_c w_c |P_(f_c)(v_c)|^2 + proximity * sum_f m_f |a_f - t_f|^2
    subject to P_f(v) = 0 for every hard-constrained vector v of space f.

with ``m_f`` the tangent-space masses divided by their mean. The RoSy term pulls the field toward an N-RoSy (only ``a_0`` non-zero); the proximity
term to a target ``t`` is what the iterative schemes (conjugate fields) use, and a
:class:`PolyVectorSolver` keeps its factorization for new targets. With sign symmetry
(even N) only coefficients of even degree exist, so the roots come in pairs ``+-v``.

Example: A hard constraint is a root of the PolyVector field

>>> import numpy as np
>>> import core
>>> bumpy = core.read_mesh("../shared/data/bumpy.off")
>>> mesh = core.TriMesh(bumpy.V, bumpy.F)
>>> bundle = core.FaceTangentBundle(mesh)
>>> poly = core.polyvector_field(bundle, 4, [0], [[1.0, 0.0, 0.0]])
>>> u = bundle.to_intrinsic([0], [[1.0, 0.0, 0.0]])[0]
>>> bool(np.abs(poly.raw[0] - u / abs(u)).min() < 1e-6)
True
"""

import numpy as np
import scipy.sparse as sp

from .errors import FieldError
from .field import CartesianField, constraint_vectors
from .linear_solvers import factorize
from .power_field import _smallest_eigenvector, connection_laplacian


def coefficient_degrees(N, sign_symmetric):
    """Coefficients ``a_k`` that exist, and their rotation degrees ``N - k``.

    Returns ``(k, degree)``, two (K,) int64 arrays. With sign symmetry only even degrees.
    """
    k = np.arange(N)
    if sign_symmetric:
        k = k[(N - k) % 2 == 0]
    return k, N - k


def _weighted_constraints(bundle, spaces, vectors, weights, what):
    spaces, vectors = constraint_vectors(bundle, spaces, vectors, what)
    if weights is None:
        weights = np.ones(spaces.size)
    weights = np.asarray(weights, dtype=np.float64).ravel()
    if weights.shape != spaces.shape or np.any(weights <= 0):
        raise FieldError(f"{what} weights must be positive, one per constraint.")
    return spaces, vectors, weights


class PolyVectorSolver:
    """The linear PolyVector problem with fixed constraints and weights, factorized once.

    Parameters
    ----------
    bundle : TangentBundle
    N : int
    hard_spaces : (h,) int64, hard_vectors : (h,) complex or (h, 3) float
        Vectors that must be roots; a space may appear several times (at most N times,
        N/2 with sign symmetry, and with distinct vectors).
    soft_spaces, soft_vectors, soft_weights : as above, plus (s,) float weights
        Vectors pulled toward being roots.
    smoothness, rosy, alignment : float
        Global weights of the three energies (smoothness > 0, the others >= 0).
    sign_symmetric : bool
        Roots in pairs ``+-v`` (even N only).
    proximity : float
        Weight of ``sum_f m_f |a_f - t_f|^2`` for the targets t given to :meth:`solve`.
    groups : PolygonGroups, optional
        Triangles of one polygon share one PolyVector (related by parallel transport):
        the unknowns are per polygon, as in :class:`PowerFieldSolver`. A polygon keeps
        the first K distinct hard constraints of its triangles.

    Components of the mesh without any constraint (and no proximity) get the globally
    optimal N-RoSy of :func:`power_field` (``P = z^N - y``).
    """

    def __init__(self, bundle, N, hard_spaces=(), hard_vectors=None, soft_spaces=(), soft_vectors=None,
                 soft_weights=None, smoothness=1.0, rosy=0.0, alignment=1.0, sign_symmetric=None,
                 proximity=0.0, groups=None):
        N = int(N)
        if N < 1:
            raise FieldError(f"N must be at least 1, got {N}.")
        if sign_symmetric is None:
            sign_symmetric = N % 2 == 0
        if sign_symmetric and N % 2:
            raise FieldError("Sign symmetry needs an even N.")
        if smoothness <= 0 or rosy < 0 or alignment < 0 or proximity < 0:
            raise FieldError("The smoothness weight must be positive and the other weights non-negative.")
        self.bundle, self.N, self.sign_symmetric = bundle, N, bool(sign_symmetric)
        self.proximity = float(proximity)
        hs, hv = constraint_vectors(bundle, hard_spaces, hard_vectors, "Hard constraint")
        ss, sv, sw = _weighted_constraints(bundle, soft_spaces, soft_vectors, soft_weights, "Soft constraint")
        self.k, degrees = coefficient_degrees(N, self.sign_symmetric)
        self.K, self.groups = K, groups = self.k.size, groups
        blocks = [connection_laplacian(bundle, int(d)) for d in degrees]
        unit_masses, component = bundle.masses, bundle.space_component
        if groups is not None:
            # unknowns per polygon, in its reference triangle's basis
            tp, tau = groups.triangle_polygon, groups.transport
            hs, hv = self._distinct_per_polygon(tp[hs], np.conj(tau[hs]) * hv)
            ss, sv = tp[ss], np.conj(tau[ss]) * sv
            blocks = [(E.conj().T @ L @ E).tocsr() for L, E in
                      ((L, groups.expansion(int(d))) for L, d in zip(blocks, degrees))]
            unit_masses = np.bincount(tp, weights=bundle.masses, minlength=groups.n_polygons)
            component = component[groups.reference]
        n = len(unit_masses)
        self._n_units = n

        # Energy a^H A a - 2 Re(a^H b) on the flattened coefficients a[f * K + j].
        A = smoothness * _interleave(blocks, n)
        masses = np.repeat(unit_masses / unit_masses.mean(), K)
        rosy_diag = np.tile((self.k > 0).astype(np.float64), n) * masses
        A = A + sp.diags(rosy * rosy_diag + self.proximity * masses)
        b = np.zeros(n * K, dtype=np.complex128)
        if ss.size and alignment > 0:
            Q = _root_rows(sv, ss, self.k, n)
            W = sp.diags(alignment * sw)
            A = A + Q.conj().T @ W @ Q
            b = b + Q.conj().T @ (W @ (-(sv ** N)))
        self._masses = masses

        # Hard constraints: a_f = particular_f + Z_f t_f on constrained spaces.
        particular, Z_blocks, n_params = self._hard_reduction(hs, hv, n)
        constrained = np.zeros(n, dtype=bool)
        constrained[np.r_[hs, ss]] = True
        active = np.zeros(max(component.max() + 1, 1), dtype=bool)
        active[component[constrained]] = True
        if self.proximity > 0:
            active[:] = True
        in_active = active[np.maximum(component, 0)] & (component >= 0)
        self._free_optimal = []
        for c in np.flatnonzero(~active):
            ids = np.flatnonzero(component == c)
            L = blocks[0][ids][:, ids].tocsc()  # k = 0: the degree-N coefficient
            self._free_optimal.append((ids, _smallest_eigenvector(L, unit_masses[ids])))

        # P maps the unknowns x (free spaces: K coefficients; hard-constrained ones: their
        # null-space parameters) to the coefficients of the active components.
        rows, cols, vals = [], [], []
        counts = np.where(in_active, n_params, 0)
        param_start = np.r_[0, np.cumsum(counts)[:-1]]
        self._n_x = int(counts.sum())
        free = in_active & (n_params == K)
        fr = np.flatnonzero(free)
        rows.append((fr[:, None] * K + np.arange(K)).ravel())
        cols.append((param_start[fr, None] + np.arange(K)).ravel())
        vals.append(np.ones(fr.size * K, dtype=np.complex128))
        for spaces_m, Z in Z_blocks:  # hard-constrained spaces are always active
            p = Z.shape[2]
            if p == 0:
                continue
            rows.append(np.repeat((spaces_m[:, None] * K + np.arange(K)), p, axis=1).ravel())
            cols.append(np.tile(param_start[spaces_m, None] + np.arange(p), (1, K)).ravel())
            vals.append(Z.reshape(-1))
        P = sp.coo_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n * K, self._n_x)
        ).tocsr()
        self._P, self._particular = P, particular
        self._A, self._b = A, b
        self._lu = factorize((P.conj().T @ A @ P).tocsc()) if self._n_x else None

    def _distinct_per_polygon(self, units, vectors, tolerance=np.radians(5)):
        """Hard constraints of a polygon's triangles without near-repeats (the same edge
        direction seen from two triangles of a non-planar polygon: within ``tolerance``,
        up to sign under sign symmetry), and at most K per polygon (the first ones)."""
        power = 2 if self.sign_symmetric else 1
        order = np.argsort(units, kind="stable")
        units, vectors = units[order], vectors[order]
        rank = np.arange(units.size) - np.searchsorted(units, units)
        direction = (vectors / np.abs(vectors)) ** power
        kept_dirs = np.zeros((units.max() + 1 if units.size else 0, self.K), dtype=np.complex128)
        kept_count = np.zeros(len(kept_dirs), dtype=np.int64)
        keep = np.zeros(units.size, dtype=bool)
        for r in range(int(rank.max()) + 1 if units.size else 0):
            ids = np.flatnonzero(rank == r)
            u = units[ids]
            gap = np.abs(np.angle(kept_dirs[u] * np.conj(direction[ids, None]))) / power
            used = np.arange(self.K)[None, :] < kept_count[u, None]
            near = np.any(used & (gap < tolerance), axis=1)
            take = ids[~near & (kept_count[u] < self.K)]
            keep[take] = True
            kept_dirs[units[take], kept_count[units[take]]] = direction[take]
            kept_count[units[take]] += 1
        return units[keep], vectors[keep]

    def _hard_reduction(self, spaces, vectors, n):
        """Particular solution (n K,) and null-space bases of the hard constraints."""
        K, N = self.K, self.N
        particular = np.zeros(n * K, dtype=np.complex128)
        n_params = np.full(n, K, dtype=np.int64)
        blocks = []
        if spaces.size == 0:
            return particular, blocks, n_params
        order = np.argsort(spaces, kind="stable")
        spaces, vectors = spaces[order], vectors[order]
        uniq, start, count = np.unique(spaces, return_index=True, return_counts=True)
        limit = K
        if count.max() > limit:
            raise FieldError(
                f"A tangent space has {count.max()} hard constraints; at most {limit} fit an "
                f"{'sign-symmetric ' if self.sign_symmetric else ''}{N}-PolyVector."
            )
        for m in np.unique(count):
            sel = np.flatnonzero(count == m)
            idx = start[sel][:, None] + np.arange(m)
            v = vectors[idx]  # (s, m)
            B = v[:, :, None] ** self.k[None, None, :]  # (s, m, K)
            rhs = -(v ** N)
            U, sig, Vh = np.linalg.svd(B)
            scale = np.maximum(sig[:, :1], 1e-300)
            if np.any(sig[:, -1] / scale[:, 0] < 1e-9):
                bad = uniq[sel[np.argmin(sig[:, -1] / scale[:, 0])]]
                raise FieldError(
                    f"The hard constraints of tangent space {bad} are not independent "
                    "(repeated vectors, or opposite ones under sign symmetry)."
                )
            # least-norm particular solution and the null space of B
            coef = np.einsum("sij,si->sj", U.conj()[:, :, :m], rhs) / sig
            a0 = np.einsum("sjk,sj->sk", Vh.conj()[:, :m, :], coef)
            particular[(uniq[sel][:, None] * K + np.arange(K)).ravel()] = a0.ravel()
            Z = np.conj(np.transpose(Vh[:, m:, :], (0, 2, 1)))  # (s, K, K - m)
            n_params[uniq[sel]] = K - m
            blocks.append((uniq[sel], Z))
        return particular, blocks, n_params

    def solve(self, target=None):
        """PolyVector field for the given proximity target.

        target : (n_spaces, N) complex PolyVector coefficients (a CartesianField's data
        of kind "polyvector"), needed when ``proximity > 0``.
        Returns a CartesianField of kind "polyvector".
        """
        n, K, N = self._n_units, self.K, self.N
        b = self._b
        if self.proximity > 0:
            if target is None:
                raise FieldError("A proximity target is needed (the solver was built with proximity > 0).")
            t = np.asarray(target, dtype=np.complex128)
            if t.shape != (self.bundle.n_spaces, N):
                raise FieldError(f"The target needs shape {(self.bundle.n_spaces, N)}, got {t.shape}.")
            if self.groups is not None:
                t = t[self.groups.reference]
            b = b + self.proximity * self._masses * t[:, self.k].ravel()
        a = self._particular.copy()
        if self._lu is not None:
            rhs = self._P.conj().T @ (b - self._A @ self._particular)
            a = a + self._P @ self._lu.solve(rhs)
        coeffs = np.zeros((n, N), dtype=np.complex128)
        coeffs[:, self.k] = a.reshape(n, K)
        for ids, y in self._free_optimal:
            coeffs[ids] = 0
            coeffs[ids, 0] = -y
        if self.groups is not None:
            tau = self.groups.transport[:, None] ** (N - np.arange(N))[None, :]
            coeffs = tau * coeffs[self.groups.triangle_polygon]
        return CartesianField(self.bundle, N, "polyvector", coeffs)


def _interleave(blocks, n):
    """Block matrix acting on ``x[f * K + j]`` from K (n, n) matrices, block j on x[:, j]."""
    K = len(blocks)
    out = []
    for j, L in enumerate(blocks):
        L = L.tocoo()
        out.append(sp.coo_matrix((L.data, (L.row * K + j, L.col * K + j)), shape=(n * K, n * K)))
    return sum(out[1:], out[0]).tocsc()


def _root_rows(vectors, spaces, k, n):
    """(s, n K) sparse rows with ``row @ a = sum_j a_(k_j) v^(k_j)`` in each vector's space."""
    K = k.size
    s = vectors.size
    return sp.coo_matrix(
        ((vectors[:, None] ** k[None, :]).ravel(),
         (np.repeat(np.arange(s), K), (spaces[:, None] * K + np.arange(K)).ravel())),
        shape=(s, n * K),
    ).tocsr()


def polyvector_field(bundle, N, hard_spaces=(), hard_vectors=None, soft_spaces=(), soft_vectors=None,
                     soft_weights=None, smoothness=1.0, rosy=0.0, alignment=1.0, sign_symmetric=None,
                     groups=None):
    """Smoothest N-PolyVector field under hard and soft root constraints.

    Components without any constraint get the globally optimal N-RoSy of
    :func:`power_field`.

    Parameters
    ----------
    bundle : TangentBundle
    N : int
    hard_spaces : (h,) int64
    hard_vectors : (h,) complex128 or (h, 3) float64
        Vectors that must be roots; a space may appear several times (at most N times,
        N/2 with sign symmetry, and with distinct vectors).
    soft_spaces : (s,) int64
    soft_vectors : (s,) complex128 or (s, 3) float64
    soft_weights : (s,) float64
        Vectors pulled toward being roots, and how strongly.
    smoothness, rosy, alignment : float
        Global weights of the three energies (smoothness > 0, the others >= 0).
    sign_symmetric : bool, optional
        Roots in pairs ``+-v`` (even N only; default for even N).
    groups : PolygonGroups, optional
        Triangles of one polygon share one PolyVector (see :class:`PolyVectorSolver`).

    Returns
    -------
    CartesianField
        Of kind "polyvector"; ``field.raw`` gives its roots. Hard-constrained vectors are
        roots exactly (up to the solve's round-off).
    """
    return PolyVectorSolver(bundle, N, hard_spaces, hard_vectors, soft_spaces, soft_vectors, soft_weights,
                            smoothness, rosy, alignment, sign_symmetric, groups=groups).solve()
