"""Sparse factorizations with the settings that suit the core's Hermitian systems.

``scipy.sparse.linalg.splu`` with its default pivoting is 10-70x slower on Hermitian
positive-definite systems than with a symmetric ordering and diagonal pivots. Its
minimum-degree ordering can itself take many times the factorization on some vertex or
face numberings, so the matrix is first permuted by reverse Cuthill-McKee, which removes
that.

Large systems are factorized in single precision and solved to double precision by
iterative refinement against the double-precision matrix: about twice as fast, in half
the memory, and two refinement steps reach a relative residual of 1e-14. Where refinement stalls (an ill-conditioned system), the
factorization is redone in double precision.

:class:`ConstrainedSolver` solves equality-constrained least squares whose constraints
grow one batch at a time (the rounding of seamless integration).
"""

import numpy as np
import scipy.sparse as sp
from scipy.linalg import LinAlgError, cholesky, lu_factor, lu_solve, solve_triangular
import scipy.sparse.linalg as spla
from scipy.sparse.csgraph import depth_first_order, reverse_cuthill_mckee

from .errors import SingularSystemError

SINGLE_PRECISION_FROM = 200_000  # unknowns
_SINGLE = {np.dtype(np.float64): np.float32, np.dtype(np.complex128): np.complex64}


def lu(B, **options):
    """SuperLU of a sparse matrix, with an exactly singular one reported as the core's
    :class:`SingularSystemError` rather than SuperLU's RuntimeError."""
    try:
        return spla.splu(B, **options)
    except RuntimeError as error:
        if "singular" not in str(error):
            raise
        raise SingularSystemError(f"A linear system of {B.shape[0]} unknowns is singular: the mesh, or a part "
                                  "of it, is too small or too thin for this computation (a few triangles, "
                                  "needle triangles).") from error


def _splu(B):
    return lu(B, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options=dict(SymmetricMode=True))


class Factorization:
    """LU factors of a sparse (Hermitian positive-definite) matrix A; ``solve(b)`` gives
    ``A^-1 b`` for b of shape (n,) or (n, k)."""

    def __init__(self, A, single_precision=None):
        A = sp.csc_matrix(A)
        self.shape = A.shape
        self._order = reverse_cuthill_mckee(A.tocsr(), symmetric_mode=True).astype(np.int64)
        self._inverse_order = np.argsort(self._order)
        B = A[self._order][:, self._order].tocsc()
        if B.dtype not in _SINGLE:
            B = B.astype(np.complex128 if np.iscomplexobj(B.data) else np.float64)
        self.dtype = B.dtype
        if single_precision is None:
            single_precision = B.shape[0] >= SINGLE_PRECISION_FROM
        self._matrix = None
        if single_precision:
            self._matrix = B.tocsr()
            self._lu = _splu(B.astype(_SINGLE[B.dtype]))
        else:
            self._lu = _splu(B)

    def _solve_permuted(self, b, refine):
        if self._matrix is None:
            return self._lu.solve(b)
        x = self._lu.solve(b.astype(_SINGLE[self.dtype])).astype(self.dtype)
        if not refine:
            return x
        norm_b = np.linalg.norm(b)
        previous = np.inf
        for _ in range(10):
            r = b - self._matrix @ x
            norm_r = np.linalg.norm(r)
            if norm_r <= 1e-13 * norm_b:
                return x
            if norm_r > 0.5 * previous:  # refinement stalls: factorize in double precision
                self._lu, self._matrix = _splu(self._matrix.tocsc()), None
                return self._lu.solve(b)
            previous = norm_r
            x = x + self._lu.solve(r.astype(_SINGLE[self.dtype])).astype(self.dtype)
        return x

    def solve(self, b, refine=True):
        """A^-1 b; with ``refine=False`` a single-precision factorization gives its
        unrefined (single-precision accurate) solution."""
        b = np.asarray(b)
        if np.iscomplexobj(b) and not np.iscomplexobj(np.empty(0, self.dtype)):
            return self.solve(b.real, refine) + 1j * self.solve(b.imag, refine)
        y = self._solve_permuted(np.ascontiguousarray(b[self._order]).astype(np.result_type(b.dtype, self.dtype)),
                                 refine)
        return y[self._inverse_order]


def regularizer(A):
    """A diagonal shift small against A's largest diagonal entry (1e-10 of it, at least
    1e-10): the constrained systems' -reg I block, or a shift for a singular Gram matrix."""
    return 1e-10 * max(abs(A.diagonal()).max(initial=0.0), 1.0)


def factorize(A, single_precision=None):
    """:class:`Factorization` of A (single precision with refinement for large A unless
    ``single_precision`` says otherwise)."""
    return Factorization(A, single_precision)


class _ForwardColumns:
    """Columns ``L^-1 P B`` of a symmetric factorization ``P K P^T = L D L^T`` (SuperLU
    with diagonal pivots on a symmetric K) for sparse right-hand sides B.

    Such a column is nonzero only on the rows reachable from B's nonzeros through L's
    structure; the columns are solved on those rows alone, a block a few percent of L's
    size where B has a few nonzeros per column (the rounding's fixed variables: on a
    63k-unknown seam system 2.3k rows and 0.9M of L's 3M entries for 106 columns, 0.1 s
    instead of 0.7 s for full solves).
    """

    def __init__(self, lu):
        self._L = lu.L.tocsc()
        self._L.sort_indices()  # once, rather than in every triangular solve of a block of it
        self._column_sizes = np.diff(self._L.indptr)
        self._perm = lu.perm_r
        self.inverse_diagonal = 1.0 / lu.U.diagonal()
        self._tree = self._elimination_tree()

    def _elimination_tree(self):
        """(pre, size): every column's pre-order number in L's elimination tree (parent: the
        first row below the diagonal) and the size of its subtree, or None unless every
        entry of L lies on its column's path to the root. Then the rows reachable from a
        set of columns are their ancestors (Gilbert's theorem), found without walking L."""
        L, n = self._L, self._L.shape[0]
        column = np.repeat(np.arange(n), self._column_sizes)
        below = L.indices > column
        parent = np.full(n, n)  # n: a virtual root over the roots
        np.minimum.at(parent, column[below], L.indices[below])
        order = depth_first_order(sp.csr_matrix((np.ones(n), (parent, np.arange(n))), shape=(n + 1, n + 1)), n,
                                  directed=True, return_predecessors=False)[1:]
        pre = np.empty(n, np.int64)
        pre[order] = np.arange(n)
        # subtree sizes: s = 1 + the children's s, a triangular system (a parent's index
        # is above its children's), exact in floating point for counts below 2^53
        child = np.flatnonzero(parent < n)
        children = sp.csr_matrix((np.ones(child.size), (parent[child], child)), shape=(n, n))
        size = np.rint(spla.spsolve_triangular((sp.identity(n, format="csr") - children).tocsr(), np.ones(n),
                                               lower=True)).astype(np.int64)
        i, j = L.indices[below], column[below]  # the row must be an ancestor of the column
        if not np.all((pre[i] <= pre[j]) & (pre[j] < pre[i] + size[i])):
            return None
        return pre, size

    def _reach(self, starts):
        """(r,) int64 sorted rows reachable from ``starts`` through L's structure."""
        if self._tree is not None:
            pre, size = self._tree
            starts = np.sort(pre[starts])
            at = np.searchsorted(starts, pre)
            return np.flatnonzero((at < len(starts)) & (starts[np.minimum(at, len(starts) - 1)] < pre + size))
        L = self._L
        reached = np.zeros(L.shape[0], dtype=bool)
        frontier = np.unique(starts)
        while frontier.size:
            reached[frontier] = True
            begin, count = L.indptr[frontier], self._column_sizes[frontier]
            at = np.repeat(begin - np.r_[0, np.cumsum(count)[:-1]], count) + np.arange(count.sum())
            frontier = np.unique(L.indices[at])
            frontier = frontier[~reached[frontier]]
        return np.flatnonzero(reached)

    def solve(self, B):
        """(n, k) sparse csc ``L^-1 P B`` for B (n, k) sparse."""
        B = sp.csc_matrix(B)
        n, k = B.shape
        rows = self._perm[B.indices]
        reach = self._reach(rows)
        local = np.full(n, -1, dtype=np.int64)
        local[reach] = np.arange(reach.size)
        block = self._L[:, reach]
        block = sp.csc_matrix((block.data, local[block.indices], block.indptr), shape=(reach.size, reach.size))
        rhs = np.zeros((reach.size, k))
        rhs[local[rows], np.repeat(np.arange(k), np.diff(B.indptr))] = B.data
        Y = spla.spsolve_triangular(block, rhs, lower=True, unit_diagonal=True)
        Y = sp.coo_matrix(Y)
        return sp.csc_matrix((Y.data, (reach[Y.row], Y.col)), shape=(n, k))


_SCHUR_BLOCK = 32  # rows of the Schur system's Cholesky factor computed together
_MOST_PENDING = 1000  # variables fixed since the factorization, before it is made again
_MOST_PENDING_FORWARD = 4000  # the same, for A alone factorized


class ConstrainedSolver:
    """min x^T A x / 2 - b^T x subject to C x = d and to fixed values of chosen variables.

    The base system K = [[A, C^T, E^T], [C, -reg I, 0], [E, 0, -reg I]] (E: variables fixed
    when it was factorized) is quasi-definite. Variables fixed later enter through a dense
    Schur complement ``S = E_p K^-1 E_p^T`` over them, whose entries are computed once per
    variable, and whose Cholesky factor grows, in blocks, by the rows of the variables
    each solve adds; past ``max_pending`` of them the base is factorized again with all of them
    (by default 1000, or 4000 while the base is A alone: the sparse forward solves keep
    a large Schur system cheaper than the constrained factorization it would give way to).
    Without constraints K = A is factorized with symmetric pivots, and S comes from sparse
    forward solves (:class:`_ForwardColumns`); otherwise from full solves. Iterative
    refinement against the unregularised system makes the result exact for consistent,
    even redundant, constraints.

    ``fixing`` ((p, n) sparse, default the identity) says what a fixed "variable" j is:
    the value of ``fixing[j] @ x``, e.g. a variable of a larger problem whose solutions
    are ``fixing @ x``.
    """

    def __init__(self, A, C, b, d, reg, max_pending=None, fixing=None):
        self.A, self.C, self.b, self.d, self.reg = A, C, b, d, reg
        self.n = A.shape[0]
        self.fixing = sp.identity(self.n, format="csr") if fixing is None else sp.csr_matrix(fixing)
        self.max_pending = max_pending
        self._base = None  # factorized at the first solve, with the variables fixed there
        self._first = None  # the first factorization's state, once another replaced it

    _STATE = ("m", "_lu", "_forward", "_true", "_true_abs", "_rhs", "_rhs_solution", "_base", "_slot", "_schur",
              "_columns", "_cholesky")

    def rewind(self):
        """Go back to the first factorization, as if the solver were new: a sequence of
        solves after this gives what it gives on a new solver, to the bit, without
        factorizing again. The Schur entries are computed again, in the batches the new
        sequence asks for (their sums run in another order in other batches)."""
        if self._first is not None:
            for name, value in zip(self._STATE, self._first):
                setattr(self, name, value)
            self._first = None
        if self._base is not None:
            self._slot, self._schur, self._columns, self._cholesky = {}, np.empty((0, 0)), None, None

    def _factor(self, cols, vals):
        if self._base is not None and self._first is None:
            self._first = tuple(getattr(self, name) for name in self._STATE)
        E = self.fixing[list(cols)]
        Cb = sp.vstack([self.C, E], format="csr")
        self.m = Cb.shape[0]
        K = sp.bmat([[self.A, Cb.T], [Cb, -self.reg * sp.identity(self.m)]], format="csc")
        # without constraints K = A is positive definite: symmetric pivots suit it
        self._lu = _splu(K) if self.m == 0 else lu(K, permc_spec="COLAMD")
        self._forward = (_ForwardColumns(self._lu) if self.m == 0 and np.array_equal(self._lu.perm_r, self._lu.perm_c)
                         else None)
        self._true = sp.bmat([[self.A, Cb.T], [Cb, None]], format="csr")
        self._true_abs = abs(self._true)
        self._rhs = np.r_[self.b, self.d, np.asarray(vals, dtype=float)]
        self._rhs_solution = None  # K^-1 self._rhs, once needed
        self._base = list(cols)
        self._slot = {}  # variable j -> its row and column in self._schur
        self._schur = np.empty((0, 0))  # E_j K^-1 E_i^T for every variable with a slot
        self._cholesky = None  # (pending variables, lower Cholesky factor of their Schur system)
        self._columns = None  # with _forward: L^-1 P E_j^T, (n, slots) sparse

    def _schur_slots(self, cols):
        """(k,) int64 slots in ``self._schur`` of the given variables (added if new)."""
        missing = [j for j in cols if j not in self._slot]
        if missing:
            used = len(self._slot)
            new_rows = self.fixing[missing]
            if self._forward is not None:
                new = self._forward.solve(new_rows.T)
                self._columns = new if self._columns is None else sp.hstack([self._columns, new], format="csc")
                across = (self._columns.T @ (new.multiply(self._forward.inverse_diagonal[:, None]))).toarray()
            else:
                load = np.zeros((self.n + self.m, len(missing)), order="F")
                load[:self.n] = new_rows.T.toarray()
                every = self.fixing[list(self._slot) + missing]
                across = every @ self._lu.solve(load)[:self.n]
            schur = np.empty((used + len(missing),) * 2)
            schur[:used, :used] = self._schur
            schur[:, used:] = across
            schur[used:, :used] = across[:used].T
            self._schur = schur
            for i, j in enumerate(missing):
                self._slot[j] = used + i
        return np.array([self._slot[j] for j in cols], dtype=np.int64)

    def _schur_factor(self, cols):
        """A solver of the (regularised) Schur system over the pending variables ``cols``.

        S is positive semi-definite. Its Cholesky factor is computed in blocks of
        ``_SCHUR_BLOCK`` rows at fixed positions, each block from S alone (and regularised
        by its own diagonal), and the complete blocks are kept: when the next pending
        variables begin with the same ones (the rounding fixes more and more) only the
        rows after them are factorized, and the factor depends on S alone, not on the
        sequence of solves that led to these pending variables. Where Cholesky fails (S
        singular to working precision: redundant constraints) S is factorized by LU,
        regularised as a whole.
        """
        slots = self._schur_slots(cols)
        S = self._schur[np.ix_(slots, slots)]
        k, size = len(cols), _SCHUR_BLOCK
        known, kept = self._cholesky if self._cholesky is not None else ([], np.zeros((0, 0)))
        p = len(known) if known == cols[:len(known)] else 0
        L = np.zeros((k, k))
        L[:p, :p] = kept[:p, :p]
        try:
            for start in range(p, k, size):
                rows = slice(start, min(start + size, k))
                lower = solve_triangular(L[:start, :start], S[:start, rows], lower=True) if start else None
                block = S[rows, rows] - (lower.T @ lower if start else 0.0)
                shift = 1e-13 * max(np.abs(np.diag(S[rows, rows])).max(), 1e-300)
                L[rows, rows] = cholesky(block + shift * np.eye(block.shape[0]), lower=True)
                if start:
                    L[rows, :start] = lower.T
        except LinAlgError:
            self._cholesky = None
            factor = lu_factor(S + 1e-13 * np.abs(S).max() * np.eye(k))
            return lambda r: lu_solve(factor, r)
        whole = k - k % size
        self._cholesky = (list(cols[:whole]), L[:whole, :whole])
        return lambda r: solve_triangular(L, solve_triangular(L, r, lower=True), lower=True, trans="T")

    def solve(self, fixed_cols=(), fixed_vals=(), tolerance=1e-13):
        """The solution with ``fixed_cols`` at ``fixed_vals``, refined to a residual of
        ``tolerance`` relative to the size of its terms (a looser one saves a refinement
        step where the first solution is close: trial solutions)."""
        fixed_cols, fixed_vals = list(fixed_cols), list(fixed_vals)
        nb = len(self._base) if self._base is not None else 0
        if self._base is None or fixed_cols[:nb] != self._base or len(fixed_cols) - nb > self._most_pending():
            self._factor(fixed_cols, fixed_vals)
        elif nb and not np.array_equal(self._rhs[self.n + self.m - nb:], fixed_vals[:nb]):
            self._rhs[self.n + self.m - nb:] = fixed_vals[:nb]
            self._rhs_solution = None
        z, converged = self._refined(fixed_cols, fixed_vals, tolerance)
        scale = max(1.0, np.abs(self._rhs).max(), np.abs(fixed_vals).max(initial=0))
        if (not converged and len(fixed_cols) > len(self._base)
                and self.violation(z, fixed_cols, fixed_vals) < 1e-6 * scale):
            # redundant pending constraints make the small Schur system near-singular:
            # take them all into the factorized base instead (a far-off result means
            # contradicting constraints instead, which no factorization reconciles)
            self._factor(fixed_cols, fixed_vals)
            z, _ = self._refined(fixed_cols, fixed_vals, tolerance)
        return z

    def _most_pending(self):
        if self.max_pending is not None:
            return self.max_pending
        return _MOST_PENDING_FORWARD if self._forward is not None else _MOST_PENDING

    def violation(self, z, fixed_cols=(), fixed_vals=()):
        """Largest violation of the constraints (and fixed values) by a solution z."""
        worst = np.abs(self.C @ z - self.d).max(initial=0.0)
        if len(fixed_cols):
            worst = max(worst, np.abs(self.fixing[list(fixed_cols)] @ z - np.asarray(fixed_vals, dtype=float)).max())
        return float(worst)

    def _refined(self, fixed_cols, fixed_vals, tolerance):
        nb = len(self._base)
        cols = fixed_cols[nb:]
        vals = np.asarray(fixed_vals[nb:], dtype=float)
        k = len(cols)
        E = self.fixing[cols]
        schur_solve = self._schur_factor(cols) if k else None

        def apply(r1, r2, z0=None):
            z0 = self._lu.solve(r1) if z0 is None else z0
            if not k:
                return z0.copy(), np.zeros(0)
            mu = schur_solve(E @ z0[:self.n] - r2)
            load = np.zeros(self.n + self.m)
            load[:self.n] = E.T @ mu
            return z0 - self._lu.solve(load), mu

        if self._rhs_solution is None:
            self._rhs_solution = self._lu.solve(self._rhs)
        z, mu = apply(self._rhs, vals, self._rhs_solution)
        scale = max(1.0, np.abs(self._rhs).max(), np.abs(vals).max(initial=0))
        converged, previous = False, np.inf
        for _ in range(30):
            r1 = self._rhs - self._true @ z
            if k:
                r1[:self.n] -= E.T @ mu
            r2 = vals - E @ z[:self.n] if k else np.zeros(0)
            residual = max(np.abs(r1).max(), np.abs(r2).max(initial=0))
            # the residual of K z is computed no better than to the size of its terms
            terms = max(scale, (self._true_abs @ np.abs(z)).max())
            if np.abs(r1).max() <= tolerance * terms and np.abs(r2).max(initial=0) <= tolerance * scale:
                converged = True
                break
            if residual > 0.5 * previous:
                break  # stagnating: contradicting constraints, or a near-singular Schur system
            previous = residual
            dz, dmu = apply(r1, r2)
            z, mu = z + dz, mu + dmu
        return z[: self.n], converged
