"""Sparse Cholesky solves for the solver's symmetric positive definite systems.

Two backends, chosen by how the factor is used (measured in benchmarks/bench_cholesky.py):

- QDLDL (the ``qdldl`` wheel, from the OSQP project): an AMD-ordered LDL^T whose numeric factorization can be
  redone on a matrix of the same pattern without the symbolic analysis. Its factorization is 1.3-3x faster than
  cholespy's at every size measured here (468 to 100k unknowns), so it serves every factor-once-solve-once
  system (the Levenberg-Marquardt loops) and every small one.
- CHOLMOD through ``cholespy``: its triangular solves are 1.5x faster at 100k unknowns, which is what counts for
  the local/global iterations, where one factor serves a hundred solves.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

import qdldl

try:
    import cholespy
except ImportError:  # pragma: no cover - the wheel is a dependency; QDLDL alone still works
    cholespy = None

# above this many unknowns, a factor used for many solves goes to CHOLMOD for its faster solves
MANY_SOLVES_CHOLMOD_MIN_N = 20000


class SparseCholesky:
    """Factor a symmetric positive definite sparse matrix once; solve for many right-hand sides.

    Parameters
    ----------
    A : (n, n) scipy sparse matrix, symmetric positive definite
    many_solves : bool
        The factor will serve many solves (local/global iterations); large such systems go to CHOLMOD.
    upper_csc : bool
        A is already its upper triangle in CSC form with sorted indices (as design.isometric_fold assembles it).
    """

    def __init__(self, A: sp.spmatrix, many_solves: bool = False, upper_csc: bool = False):
        self.n = A.shape[0]
        self.upper_csc = upper_csc
        self._cholmod = (cholespy is not None and many_solves and self.n >= MANY_SOLVES_CHOLMOD_MIN_N
                         and not upper_csc)
        self._qdldl = None
        self._factor(A)

    def _factor(self, A: sp.spmatrix) -> None:
        if self._cholmod:
            A = sp.csr_matrix(A)
            A.sum_duplicates()
            self._solver = cholespy.CholeskySolverD(self.n, A.indptr.astype(np.int32), A.indices.astype(np.int32),
                                                    A.data.astype(np.float64), cholespy.MatrixType.CSR)
            return
        if self.upper_csc:
            U = A
        else:
            U = sp.triu(sp.csc_matrix(A), format="csc")
            U.sum_duplicates()
        if self._qdldl is None:
            self._qdldl = qdldl.Solver(U, upper=True)
        else:
            self._qdldl.update(U, upper=True)

    def refactor(self, A: sp.spmatrix) -> "SparseCholesky":
        """Factor A, which has the sparsity pattern of the matrix given first, reusing the symbolic analysis."""
        self._factor(A)
        return self

    def solve(self, b: np.ndarray) -> np.ndarray:
        """Solve A x = b for b of shape (n,) or (n, k)."""
        b = np.ascontiguousarray(b, dtype=np.float64)
        if self._cholmod:
            x = np.empty_like(b)
            self._solver.solve(b, x)
            return x
        if b.ndim == 1:
            return self._qdldl.solve(b)
        return np.column_stack([self._qdldl.solve(np.ascontiguousarray(b[:, k])) for k in range(b.shape[1])])
