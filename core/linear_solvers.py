"""Sparse factorizations with the settings that suit the core's Hermitian systems.

``scipy.sparse.linalg.splu`` with its default pivoting is 10-70x slower on Hermitian
positive-definite systems than with a symmetric ordering and diagonal pivots. Its
minimum-degree ordering can itself take seconds on some vertex or face numberings
(18 s instead of 0.3 s on a 63k-face subdivided Suzanne), so the matrix is first
permuted by reverse Cuthill-McKee, which removes that.
"""

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.sparse.csgraph import reverse_cuthill_mckee


class Factorization:
    """LU factors of a sparse (Hermitian positive-definite) matrix A; ``solve(b)`` gives
    ``A^-1 b`` for b of shape (n,) or (n, k)."""

    def __init__(self, A):
        A = sp.csc_matrix(A)
        self.shape = A.shape
        self._order = reverse_cuthill_mckee(A.tocsr(), symmetric_mode=True).astype(np.int64)
        B = A[self._order][:, self._order].tocsc()
        self._lu = spla.splu(B, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                             options=dict(SymmetricMode=True))
        self._inverse_order = np.argsort(self._order)
        self.dtype = B.dtype

    def solve(self, b):
        b = np.asarray(b)
        if np.iscomplexobj(b) and not np.iscomplexobj(np.empty(0, self.dtype)):
            return self.solve(b.real) + 1j * self.solve(b.imag)
        y = self._lu.solve(np.ascontiguousarray(b[self._order]).astype(np.result_type(b.dtype, self.dtype)))
        return y[self._inverse_order]


def factorize(A):
    """:class:`Factorization` of A."""
    return Factorization(A)
