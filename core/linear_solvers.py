"""Sparse factorizations with the settings that suit the core's Hermitian systems.

``scipy.sparse.linalg.splu`` with its default pivoting is 10-70x slower on Hermitian
positive-definite systems than with a symmetric ordering and diagonal pivots.
"""

import scipy.sparse as sp
import scipy.sparse.linalg as spla


def factorize(A):
    """LU factorization of a sparse (Hermitian positive-definite) matrix; ``.solve(b)``."""
    return spla.splu(
        sp.csc_matrix(A),
        permc_spec="MMD_AT_PLUS_A",
        diag_pivot_thresh=0.0,
        options=dict(SymmetricMode=True),
    )
