"""A prefactored sparse Cholesky solve: CHOLMOD through the cholespy wheel, scipy's SuperLU as a fallback."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

try:
    import cholespy
except ImportError:  # pragma: no cover - the wheel is a dependency; the fallback keeps odd platforms working
    cholespy = None


class SparseCholesky:
    """Factor a symmetric positive definite sparse matrix once; solve for many right-hand sides.

    Parameters
    ----------
    A : (n, n) scipy sparse matrix, symmetric positive definite
    """

    def __init__(self, A: sp.spmatrix):
        A = sp.csr_matrix(A)
        A.sum_duplicates()
        self.n = A.shape[0]
        if cholespy is not None:
            self._solver = cholespy.CholeskySolverD(self.n, A.indptr.astype(np.int32), A.indices.astype(np.int32),
                                                    A.data.astype(np.float64), cholespy.MatrixType.CSR)
            self._lu = None
        else:
            self._solver = None
            self._lu = spla.splu(sp.csc_matrix(A))

    def solve(self, b: np.ndarray) -> np.ndarray:
        """Solve A x = b for b of shape (n,) or (n, k)."""
        b = np.ascontiguousarray(b, dtype=np.float64)
        if self._solver is None:
            return self._lu.solve(b)
        x = np.empty_like(b)
        self._solver.solve(b, x)
        return x
