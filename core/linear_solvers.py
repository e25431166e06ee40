"""Sparse factorizations with the settings that suit the core's Hermitian systems.

``scipy.sparse.linalg.splu`` with its default pivoting is 10-70x slower on Hermitian
positive-definite systems than with a symmetric ordering and diagonal pivots. Its
minimum-degree ordering can itself take seconds on some vertex or face numberings
(18 s instead of 0.3 s on a 63k-face subdivided Suzanne), so the matrix is first
permuted by reverse Cuthill-McKee, which removes that.

Large systems are factorized in single precision and solved to double precision by
iterative refinement against the double-precision matrix: on a 256k-face connection
Laplacian that is 2.2x faster and takes half the memory, and two refinement steps reach
a relative residual of 1e-14. Where refinement stalls (an ill-conditioned system), the
factorization is redone in double precision.
"""

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.sparse.csgraph import reverse_cuthill_mckee

SINGLE_PRECISION_FROM = 200_000  # unknowns
_SINGLE = {np.dtype(np.float64): np.float32, np.dtype(np.complex128): np.complex64}


def _splu(B):
    return spla.splu(B, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options=dict(SymmetricMode=True))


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


def factorize(A, single_precision=None):
    """:class:`Factorization` of A (single precision with refinement for large A unless
    ``single_precision`` says otherwise)."""
    return Factorization(A, single_precision)
