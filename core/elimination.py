"""Sparse elimination of linear relations ``sum_c row[c] x_c = 0`` given as dict rows.

Rows with few entries over many columns (the seam conditions, the loops around cones)
are eliminated one at a time, fewest entries first, each expressing one of its columns
through the others, which is substituted into the rows left. Integer elimination
pivots on coefficients +-1 only, so every eliminated column stays an integer
combination of the others (:mod:`seam_lattice`); real elimination pivots on a large
coefficient (:func:`null_space_basis`).
"""

import heapq

import numpy as np
import scipy.sparse as sp

INT64_SAFE = 2 ** 40  # integer coefficients beyond this would overflow int64 products
_TOLERANCE = 1e-12  # real coefficients below this are cancellations


class CoefficientsTooLarge(Exception):
    """Integer elimination met coefficients too large for int64."""


def eliminate(rows, n_cols, integer=True):
    """Eliminate rows (dicts col -> coefficient), each row = 0.

    Returns (expressions {col: {col: coefficient}} in elimination order, remaining rows):
    with ``integer``, the rows left have no unit coefficient; otherwise none are left
    but redundant ones (emptied by the substitutions, which are dropped).
    """
    col_rows = [set() for _ in range(n_cols)]
    for i, row in enumerate(rows):
        for c in row:
            col_rows[c].add(i)
    heap = [(len(r), i) for i, r in enumerate(rows)]
    heapq.heapify(heap)
    alive = set(range(len(rows)))
    expressions = {}
    while heap:
        length, i = heapq.heappop(heap)
        if i not in alive or length != len(rows[i]):
            continue
        row = rows[i]
        if not row:
            alive.discard(i)
            continue
        if integer:
            candidates = [c for c, v in row.items() if abs(v) == 1]
            if not candidates:
                continue  # may gain a unit coefficient when another row is substituted
        else:
            largest = max(abs(v) for v in row.values())
            candidates = [c for c, v in row.items() if abs(v) >= 0.5 * largest]
        c = min(candidates, key=lambda u: len(col_rows[u]))
        s = row[c]
        expr = {k: -s * v for k, v in row.items() if k != c} if integer else {k: -v / s for k, v in row.items()
                                                                               if k != c}
        expressions[c] = expr
        alive.discard(i)
        for k in row:
            col_rows[k].discard(i)
        for j in list(col_rows[c]):
            other = rows[j]
            a = other.pop(c)
            for k, v in expr.items():
                w = other.get(k, 0) + a * v
                if abs(w) > (0 if integer else _TOLERANCE * max(abs(a), 1.0)):
                    if integer and abs(w) > INT64_SAFE:
                        raise CoefficientsTooLarge
                    other[k] = w
                    col_rows[k].add(j)
                else:
                    other.pop(k, None)
                    col_rows[k].discard(j)
            heapq.heappush(heap, (len(other), j))
        col_rows[c].clear()
    left = [rows[i] for i in alive if rows[i]]
    return expressions, left


def substitution(expressions, n_cols, dtype=np.int64):
    """Every column as a combination of the columns not eliminated.

    expressions : {col: {col: coefficient}} from :func:`eliminate`, in elimination order.
    Returns U ((n_cols, r) csr of ``dtype``: column c = U[c] @ free columns) and the free
    columns ((r,) int64).
    """
    eliminated = np.fromiter(expressions, dtype=np.int64, count=len(expressions))
    free = np.setdiff1d(np.arange(n_cols), eliminated)
    position = np.full(n_cols, -1, dtype=np.int64)
    position[free] = np.arange(free.size)
    full = {}  # eliminated column -> {free position: coefficient}, last eliminated first
    for c in reversed(list(expressions)):
        combo = {}
        for k, v in expressions[c].items():
            for f, w in (full[k].items() if k in full else ((int(position[k]), 1),)):
                combo[f] = combo.get(f, 0) + v * w
        full[c] = {f: w for f, w in combo.items() if w}
    rows = sparse_rows([full[int(c)] for c in eliminated], free.size, dtype).tocoo()
    U = sp.csr_matrix((np.r_[np.ones(free.size, dtype=dtype), rows.data],
                       (np.r_[free, eliminated[rows.row]], np.r_[np.arange(free.size), rows.col])),
                      shape=(n_cols, free.size))
    return U, free


def sparse_rows(dict_rows, n_cols, dtype=np.int64):
    """csr matrix of ``dtype`` from a list of {col: coefficient} rows."""
    indptr = np.cumsum([0] + [len(r) for r in dict_rows])
    indices = np.fromiter((c for r in dict_rows for c in r), dtype=np.int64, count=int(indptr[-1]))
    data = np.fromiter((v for r in dict_rows for v in r.values()), dtype=dtype, count=int(indptr[-1]))
    return sp.csr_matrix((data, indices, indptr), shape=(len(dict_rows), n_cols))


def null_space_basis(C):
    """(n, n - rank) csr float64 basis T of the solutions of C y = 0 (C: (r, n) sparse,
    rows with few entries): C T = 0 up to rounding.

    Every column of C not eliminated is one column of T (a unit row of T), so the basis
    stays as sparse as the rows: columns no row touches are their own.
    """
    C = sp.csr_matrix(C)
    rows = [dict(zip(C.indices[C.indptr[i]:C.indptr[i + 1]].tolist(), C.data[C.indptr[i]:C.indptr[i + 1]].tolist()))
            for i in range(C.shape[0])]
    rows = [{c: v for c, v in row.items() if abs(v) > _TOLERANCE} for row in rows]
    expressions, _ = eliminate(rows, C.shape[1], integer=False)
    U, _ = substitution(expressions, C.shape[1], np.float64)
    return U
