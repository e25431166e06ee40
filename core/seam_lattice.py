"""The seam conditions of seamless integration, solved exactly: the integer lattice of
the rounding, and a basis of the real solutions.

Seamless integration asks for integer translations tau_e across the cut edges and, for
pure-quad results, integer function values at the singular vertices. The seam
conditions ``f(w_f) = Q_e f(w_g) - tau_e`` (one per cut edge end, Q_e an integer
unimodular matrix) tie these integers together, and not every choice of integers that
fits the real conditions is reachable: around a +1/4 singularity of a cross field
``(I - R) f = sum of translations`` only has integer solutions f for translations of
one parity, and a cone whose value is implied by the others can come out half-integral
(spherers, rocker arm). Rounding one variable at a time cannot see that.

:class:`SeamLatticeBuilder` writes the integer solutions of the seam conditions as an affine
lattice ``z = offset + basis @ y`` over the rounded variables (y integer), by exact
integer elimination on the cut graph. :class:`SeamLattice` then tells, for any of those
variables, which integers it may still take (``offset_k + g Z``, g the gcd of its basis
row) and fixes one, updating the lattice by unimodular column operations, so that every
choice stays extendable to a full integer solution.

:func:`seam_basis` eliminates the same conditions for the solver: every real solution
as ``x = T y``, y the values at one copy per vertex and one translation per cut path.

Example: two variables tied equal: fixing one determines the other

>>> import numpy as np
>>> from core.seam_lattice import SeamLattice
>>> lattice = SeamLattice([0, 1], [[1], [1]])
>>> lattice.fix(0, 3)
>>> value, step = lattice.nearest([1], [2.6])
>>> float(value[0]), int(step[0])
(3.0, 0)
"""

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .elimination import INT64_SAFE, CoefficientsTooLarge, eliminate, sparse_rows, substitution
from .errors import FieldError


@dataclass(frozen=True, eq=False)
class SeamConditions:
    """The seam conditions of an integration on a cut mesh, one per cut edge end:
    ``f(wf) = Q_edge[edge] f(wg) - tau_edge`` at the original vertex ``vertex``.

    The variables are numbered as the solver's: the value of function i at cut vertex w
    is ``w n + i``, the translation of cut edge e in function i ``first_translation + e n + i``.

    Attributes
    ----------
    n : int
        Functions per vertex.
    n_cut_edges : int
    first_translation : int
        Variable of the first translation (the number of function values).
    vertex, wf, wg, edge : (m,) int64
        Original vertex, the cut vertices on either side, and the cut edge of every
        condition.
    Q_edge : (n_cut_edges, n, n) float64
        The transition of every cut edge (integer unimodular for integer lattices).
    to_original : (nVc,) int64
        The original vertex of every cut vertex.
    cut_edges : (n_cut_edges,) int64
        The original inner edges along the cut.
    matching : (n_cut_edges,) int64
        The combed matching of every cut edge (face EF0 -> EF1), modulo N.
    """

    n: int
    n_cut_edges: int
    first_translation: int
    vertex: np.ndarray
    wf: np.ndarray
    wg: np.ndarray
    edge: np.ndarray
    Q_edge: np.ndarray
    to_original: np.ndarray
    cut_edges: np.ndarray
    matching: np.ndarray

    @property
    def translation_variables(self):
        """(n_cut_edges n,) int64 the variables of the translations."""
        return self.first_translation + np.arange(self.n_cut_edges * self.n)

class SeamLattice:
    """Affine lattice ``z = offset + basis @ y`` (y integer) of integer variables.

    variables : (K,) int64 ids of the variables in the solver's numbering.
    offset : (K,) int64 (zeros if not given); basis : (K, r) int64.
    """

    def __init__(self, variables, basis, offset=None):
        self.variables = np.asarray(variables, dtype=np.int64)
        self._row = {int(v): k for k, v in enumerate(self.variables)}
        self.basis = np.array(basis, dtype=np.int64)
        self.offset = (np.zeros(len(self.variables), dtype=np.int64) if offset is None
                       else np.array(offset, dtype=np.int64))
        self._spent = 0  # columns of ``basis`` zeroed by fix, not yet dropped

    @property
    def rank(self):
        return self.basis.shape[1] - self._spent

    def state(self):
        return self.offset.copy(), self.basis.copy(), self._spent

    def restore(self, state):
        self.offset, self.basis, self._spent = state[0].copy(), state[1].copy(), state[2]

    def nearest(self, variables, values):
        """Admissible values nearest ``values`` ((k,) float64) of the given variables, and
        their spacings g ((k,) int64; 0 where a variable is already determined)."""
        rows = [self._row[int(v)] for v in variables]
        steps = (np.gcd.reduce(np.abs(self.basis[rows]), axis=1) if self.rank
                 else np.zeros(len(rows), dtype=np.int64))
        o = self.offset[rows]
        g = np.maximum(steps, 1)
        near = np.where(steps == 0, o, o + g * np.rint((np.asarray(values, float) - o) / g))
        return near.astype(np.float64), steps

    def fix(self, variable, value):
        """Restrict the lattice to points where ``variable == value`` (an admissible value)."""
        if value != int(value):
            raise ValueError(f"{value} is not an integer")
        k = self._row[int(variable)]
        B = self.basis
        cols = np.flatnonzero(B[k])
        if cols.size == 0:
            if int(self.offset[k]) != int(value):
                raise ValueError("value not admissible")
            return
        c = _gcd_column(B, k, cols)
        y, rest = divmod(int(value) - int(self.offset[k]), int(B[k, c]))
        if rest:
            raise ValueError("value not admissible")
        self.offset = self.offset + y * B[:, c]
        # the column is spent: zeroed in place (a zero column changes neither the lattice
        # nor any gcd), and the spent ones dropped once they are half of the basis, so
        # that a fix costs what its own columns do, not a copy of the whole basis
        B[:, c] = 0
        self._spent += 1
        if np.abs(B[:, cols]).max(initial=0) > INT64_SAFE or np.abs(self.offset).max(initial=0) > INT64_SAFE:
            raise FieldError("Rounding to integers failed: the seam lattice's coefficients grew too large.")
        if 2 * self._spent > B.shape[1]:
            self.basis, self._spent = B[:, np.any(B != 0, axis=0)], 0


def _gcd_column(M, row, cols, *also):
    """Unimodular column operations on M (and the same on every matrix of ``also``) until
    only one of the columns ``cols`` is nonzero in ``row``; that column's index, which then
    holds the gcd of the row's entries (up to sign)."""
    while cols.size > 1:
        pivot = cols[np.argmin(np.abs(M[row, cols]))]
        others = cols[cols != pivot]
        q = M[row, others] // M[row, pivot]
        for X in (M, *also):
            X[:, others] -= X[:, [pivot]] * q[None, :]
        cols = np.r_[pivot, others[M[row, others] != 0]]
    return int(cols[0])


def _unimodular_integer(Q):
    """(k, n, n) int64 of integer matrices with determinant +-1, or None."""
    Qi = np.rint(Q)
    if np.abs(Q - Qi).max(initial=0) > 1e-12:
        return None
    if len(Q) and not np.allclose(np.abs(np.linalg.det(np.unique(Qi, axis=0))), 1.0):
        return None
    return Qi.astype(np.int64)


def _seam_relations(n, vertex, wf, wg, edge, Q_edge):
    """:func:`_vertex_relations` of the seam conditions, or None where the shifts are not
    integer unimodular matrices or a vertex's copies form two loops."""
    Q = _unimodular_integer(np.asarray(Q_edge))
    if Q is None:
        return None
    Qinv = Q
    if len(Q):  # a handful of distinct matrices (the rotations), each inverted once
        distinct, which = np.unique(Q, axis=0, return_inverse=True)
        Qinv = np.rint(np.linalg.inv(distinct)).astype(np.int64)[which.ravel()]
    try:
        return _vertex_relations(n, vertex, wf, wg, edge, Q, Qinv)
    except _NotIntegral:
        return None


def _vertex_relations(n, vertex, wf, wg, edge, Q, Qinv):
    """Express every cut copy of every cut vertex through the vertex's root copy.

    Returns ``copies`` {copy: (vertex, A, T)} with f(copy) = A f(root) + sum_e T[e] tau_e,
    and ``relations`` [(vertex, H, M)]: H f(root) + sum_e M[e] tau_e = 0 from the seam
    conditions not used to reach the copies (a closed loop around an inner vertex).
    A, H, T[e], M[e] : (n, n) int64.
    """
    eye = np.eye(n, dtype=np.int64)
    copies, relations = {}, []
    order = np.argsort(vertex, kind="stable")
    bounds = np.flatnonzero(np.diff(vertex[order])) + 1
    for group in np.split(order, bounds):
        if group.size == 0:
            continue
        p = int(vertex[group[0]])
        pending = list(group)
        root = int(min(wf[group].min(), wg[group].min()))
        copies[root] = (p, eye, {})
        while pending:
            progress = False
            for i in list(pending):
                a, b, e = int(wf[i]), int(wg[i]), int(edge[i])
                if a in copies and b in copies:
                    _, Aa, Ta = copies[a]
                    _, Ab, Tb = copies[b]
                    M = {k: v.copy() for k, v in Ta.items()}
                    for k, v in Tb.items():
                        M[k] = M.get(k, 0) - Q[e] @ v
                    M[e] = M.get(e, 0) + eye
                    relations.append((p, Aa - Q[e] @ Ab, M))
                elif b in copies:  # f(a) = Q f(b) - tau
                    _, Ab, Tb = copies[b]
                    T = {k: Q[e] @ v for k, v in Tb.items()}
                    T[e] = T.get(e, 0) - eye
                    copies[a] = (p, Q[e] @ Ab, T)
                elif a in copies:  # f(b) = Q^-1 (f(a) + tau)
                    _, Aa, Ta = copies[a]
                    T = {k: Qinv[e] @ v for k, v in Ta.items()}
                    T[e] = T.get(e, 0) + Qinv[e]
                    copies[b] = (p, Qinv[e] @ Aa, T)
                else:
                    continue
                pending.remove(i)
                progress = True
            if not progress:  # copies in two separate loops (a non-manifold vertex)
                raise _NotIntegral
    return copies, relations


def _integer_kernel(H):
    """(m, r) int64 basis of the integer kernel of the (h, m) integer matrix H, by
    unimodular column operations."""
    H = np.array(H, dtype=np.int64)
    m = H.shape[1]
    W = np.eye(m, dtype=np.int64)
    alive = np.ones(m, dtype=bool)
    for i in range(H.shape[0]):
        cols = np.flatnonzero(alive & (H[i] != 0))
        if cols.size:
            alive[_gcd_column(H, i, cols, W)] = False  # g * y_c = 0 forces y_c = 0
    if np.abs(W).max(initial=0) > INT64_SAFE:
        raise _NotIntegral  # coefficients too large for int64
    return W[:, alive]


class SeamLatticeBuilder:
    """The lattice of the integer translations (and values at chosen vertices) of one
    integration, built for any vertices rounded and values fixed (:meth:`build`).

    The rounding builds the lattice again every time it leaves a vertex off the grid;
    what does not depend on the vertices rounded is found once: the copies of every
    vertex and the loops around them, and the rows the loops give at vertices that are
    not rounded (they tie translations only, whose columns come first in every build).

    Parameters
    ----------
    conditions : SeamConditions
    gauge : (c,) int64
        Cut vertices held at 0.
    integer_components : (t, 2) int64, optional
        More rounded values: function ``i`` at cut vertex ``w``, rows ``(w, i)`` (e.g. the
        function that is constant along a boundary).
    equalities : (q, 3) int64, optional
        Rows ``(wa, wb, i)``: function i takes one value at cut vertices wa and wb. Both
        must be rounded (in ``integer_components``).
    """

    def __init__(self, conditions, gauge, integer_components=None, equalities=None):
        self.conditions, self.gauge = conditions, np.asarray(gauge, dtype=np.int64)
        self.components = (np.zeros((0, 2), dtype=np.int64) if integer_components is None
                           else np.asarray(integer_components, dtype=np.int64))
        self.equalities = np.zeros((0, 3), dtype=np.int64) if equalities is None else np.asarray(equalities)
        c = conditions
        self._found = _seam_relations(c.n, c.vertex, c.wf, c.wg, c.edge, c.Q_edge)
        self._translation_rows = {}  # relation -> its rows where its vertex is not rounded

    def build(self, integer_vertices, fixed=None):
        """The lattice with the values at ``integer_vertices`` rounded too.

        Parameters
        ----------
        integer_vertices : (s,) int64
            Original vertices whose values are rounded too.
        fixed : ((k,) int64, (k,) float64), optional
            Variables of the lattice and their (admissible, integer) values: the lattice
            is built restricted to them, as :meth:`SeamLattice.fix` would leave it, but
            in one elimination with the seam conditions.

        Returns
        -------
        SeamLattice over the translation variables, the variables of every cut copy of
        the integer vertices and the integer components, or None when it cannot be built
        (a reduction whose shifts are not integer unimodular matrices, a component mixed
        with others across the cut, or coefficients too large), where rounding goes on
        without it.
        """
        if self._found is None:
            return None
        conditions = self.conditions
        n, k_cut, n_f_vars = conditions.n, conditions.n_cut_edges, conditions.first_translation
        to_original = conditions.to_original
        copies, relations = self._found
        components, gauge, equalities = self.components, self.gauge, self.equalities
        eye = np.eye(n, dtype=np.int64)

        def copy_of(w):
            """(vertex, A, T) of cut vertex w; a vertex off the cut is its own root."""
            return copies.get(int(w)) or (int(to_original[w]), eye, {})

        integer_vertices = np.unique(np.asarray(integer_vertices, dtype=np.int64))
        column = {}  # (original vertex, root component) -> lattice column after the translations
        for p in integer_vertices:
            for j in range(n):
                column[(int(p), j)] = len(column)
        try:
            for w, i in components:
                p, A, _ = copy_of(w)
                j = np.flatnonzero(A[i])
                if j.size != 1:
                    raise _NotIntegral  # a component mixed with others across the cut
                column.setdefault((p, int(j[0])), len(column))
        except _NotIntegral:
            return None
        n_cols = n * k_cut + len(column)

        def linear_row(i, p, A, T, sign=1):
            """{column: coefficient} of sign * function i of a copy (A, T) of vertex p."""
            row = {}
            for e, Te in T.items():
                for j in range(n):
                    if Te[i, j]:
                        row[e * n + j] = row.get(e * n + j, 0) + sign * int(Te[i, j])
            for j in range(n):
                if A[i, j]:
                    if (p, j) not in column:
                        raise _NotIntegral  # a rounded value tied to a real one
                    c = n * k_cut + column[(p, j)]
                    row[c] = row.get(c, 0) + sign * int(A[i, j])
            return row

        def loop_rows(p, H, M):
            """The rows H f(root of p) + sum_e M[e] tau_e = 0 that constrain the integers."""
            real = np.array([(p, j) not in column for j in range(n)])
            touching = np.flatnonzero(np.any(H[:, real] != 0, axis=1)) if real.any() else np.zeros(0, dtype=np.int64)
            if touching.size:
                if np.linalg.matrix_rank(H[np.ix_(touching, np.flatnonzero(real))].astype(float)) < touching.size:
                    raise _NotIntegral  # the real values cannot absorb these rows
            Hi = H * ~real[None, :]  # the real values absorb the touching rows
            found = ({c: v for c, v in linear_row(i, p, Hi, M).items() if v} for i in np.setdiff1d(np.arange(n), touching))
            return [row for row in found if row]

        rows = []
        try:
            for index, (p, H, M) in enumerate(relations):
                if any((p, j) in column for j in range(n)):
                    rows += loop_rows(p, H, M)
                    continue
                kept = self._translation_rows.get(index)
                if kept is None:
                    kept = self._translation_rows[index] = loop_rows(p, H, M)
                rows += [dict(row) for row in kept]  # the elimination changes its rows
            for w in gauge:
                rows += loop_rows(*copy_of(w))
            for wa, wb, i in equalities:
                row = linear_row(i, *copy_of(wa))
                for c, v in linear_row(i, *copy_of(wb), sign=-1).items():
                    row[c] = row.get(c, 0) + v
                row = {c: v for c, v in row.items() if v}
                if row:
                    rows.append(row)
            if fixed is not None and len(fixed[0]):
                one, n_cols = n_cols, n_cols + 1  # a column that is 1: the fixed values
                for v, value in zip(np.asarray(fixed[0], dtype=np.int64).tolist(), fixed[1]):
                    w, i = divmod(v, n)
                    row = {v - n_f_vars: 1} if v >= n_f_vars else linear_row(i, *copy_of(w))
                    row[one] = -int(value)
                    rows.append(row)
        except _NotIntegral:
            return None

        try:
            expressions, hard = eliminate(rows, n_cols)
        except CoefficientsTooLarge:
            return None
        U, free = substitution(expressions, n_cols)
        # what is left: relations among free columns without unit coefficients
        if hard:
            free_pos = {int(c): i for i, c in enumerate(free)}
            Hd = np.zeros((len(hard), len(free)), dtype=np.int64)
            for i, row in enumerate(hard):
                for c, v in row.items():
                    Hd[i, free_pos[c]] = v
            try:
                Y = _integer_kernel(Hd)
            except _NotIntegral:
                return None
        else:
            Y = np.eye(len(free), dtype=np.int64)

        # the rounded variables: translations, every cut copy of the integer vertices, then
        # the integer components
        variables = [n_f_vars + np.arange(k_cut * n)]
        copy_rows = []
        integer_set = {int(p) for p in integer_vertices}
        integer_copies = np.flatnonzero(np.isin(to_original, integer_vertices))
        for w in integer_copies:
            p, A, T = copy_of(w)
            for i in range(n):
                copy_rows.append(linear_row(i, p, A, T))
            variables.append(w * n + np.arange(n))
        for w, i in sorted({(int(w), int(i)) for w, i in components}):
            p, A, T = copy_of(w)
            if p in integer_set:
                continue
            copy_rows.append(linear_row(i, p, A, T))
            variables.append(np.array([w * n + i]))
        if fixed is not None and len(fixed[0]):
            copy_rows.append({n_cols - 1: 1})
            variables.append(np.array([-1]))
        Z = sp.vstack([sp.eye(k_cut * n, n_cols, dtype=np.int64, format="csr"),
                       sparse_rows(copy_rows, n_cols)], format="csr")
        basis = np.asarray((Z @ U) @ Y, dtype=np.int64)
        lattice = SeamLattice(np.concatenate(variables), basis)
        if fixed is None or not len(fixed[0]):
            return lattice
        try:
            lattice.fix(-1, 1)
        except ValueError:
            return None  # the fixed values contradict each other
        return SeamLattice(lattice.variables[:-1], lattice.basis[:-1], lattice.offset[:-1])


def seam_basis(conditions):
    """Every solution of the seam conditions as ``x = T y``, by exact elimination.

    The seam conditions ``f(wf) = Q_edge[edge] f(wg) - tau_edge`` (a SeamConditions)
    give every cut copy of a vertex through its root copy and the
    translations, and the loops around the vertices relate the translations; those
    relations with a unit coefficient are eliminated too (along a cut path every edge
    has the same translation). The others (around cones: ``(I - Q) f = ...``) are left
    to the caller, who keeps ``C T y = d`` for the rows of C that T does not satisfy.

    Returns T ((n_f_vars + k_cut n, r) csr float64, integer entries) over y: the values
    at the root copies and the translations left, or None where the conditions cannot be
    eliminated exactly (shifts that are not integer unimodular matrices, or a vertex whose
    copies form two loops).
    """
    n, k_cut, n_f_vars = conditions.n, conditions.n_cut_edges, conditions.first_translation
    found = _seam_relations(n, conditions.vertex, conditions.wf, conditions.wg, conditions.edge, conditions.Q_edge)
    if found is None:
        return None
    copies, relations = found
    to_original = np.asarray(conditions.to_original, dtype=np.int64)
    n_vertices = int(to_original.max()) + 1 if to_original.size else 0
    n_tau = n * k_cut
    n_cols = n_tau + n * n_vertices  # tau_e,j at e n + j, then f_j at the root of p at n_tau + p n + j

    def linear_row(i, p, A, T):
        """{column: coefficient} of function i of a copy f = A f(root of p) + sum_e T[e] tau_e."""
        row = {}
        for e, Te in T.items():
            for j, v in enumerate(Te[i].tolist()):
                if v:
                    row[e * n + j] = row.get(e * n + j, 0) + v
        for j, v in enumerate(A[i].tolist()):
            if v:
                row[n_tau + p * n + j] = v
        return {c: v for c, v in row.items() if v}

    rows = []
    for p, H, M in relations:
        for i in range(n):
            row = linear_row(i, p, H, M)
            if row:
                rows.append(row)
    try:
        expressions, _ = eliminate(rows, n_cols)
    except CoefficientsTooLarge:
        return None
    U, _ = substitution(expressions, n_cols)
    # Z: every variable over the columns; a cut vertex off the cut is its own root
    on_cut = np.fromiter(copies, dtype=np.int64, count=len(copies))
    plain = np.setdiff1d(np.arange(to_original.size), on_cut)
    plain_rows = (plain[:, None] * n + np.arange(n)).ravel()
    plain_cols = n_tau + (to_original[plain][:, None] * n + np.arange(n)).ravel()
    copy_rows = sparse_rows([linear_row(i, *copies[int(w)]) for w in on_cut for i in range(n)], n_cols).tocoo()
    copy_ids = (on_cut[:, None] * n + np.arange(n)).ravel()
    tau_rows = n_f_vars + np.arange(n_tau)
    Z = sp.csr_matrix((np.r_[np.ones(plain_rows.size + n_tau), copy_rows.data],
                       (np.r_[plain_rows, tau_rows, copy_ids[copy_rows.row]],
                        np.r_[plain_cols, np.arange(n_tau), copy_rows.col])),
                      shape=(n_f_vars + n_tau, n_cols))
    T = (Z @ U.astype(np.float64)).tocsc()
    T = T[:, np.flatnonzero(np.diff(T.indptr))]  # columns of vertices no variable uses
    return T.tocsr()


class _NotIntegral(Exception):
    """The lattice cannot be built: a non-integral relation, a vertex whose copies form
    two loops, or coefficients too large for int64."""
