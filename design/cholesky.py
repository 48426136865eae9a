"""Sparse Cholesky solves for the solver's symmetric positive definite systems.

Two backends, chosen by size (measured with ``python -m benchmarks.bench_cholesky`` on the solver's own
matrices; figures in benchmarks/results_design.md):

- QDLDL (the ``qdldl`` wheel, from the OSQP project), below CHOLMOD_MIN_N unknowns: an AMD-ordered LDL^T whose
  numeric factorization can be redone on a matrix of the same pattern without the symbolic analysis. Up to 17k
  unknowns it factors 2-4x faster than cholespy's CHOLMOD (the fold's matrix: 0.5 against 1.3 ms at 468,
  26 against 85 ms at 17k), and the refactorization halves that again; its solves are 1.3x slower, which the
  factorizations more than pay for at these sizes.
- CHOLMOD through ``cholespy``, from CHOLMOD_MIN_N unknowns: at 51k the two factor alike, at 100k-300k CHOLMOD
  factors up to 2x and solves 2-3x faster.

That rule is for the Laplacian-like systems factored once and solved many times. A system factored anew at every
step and solved once (the joint finisher's edge-space system, design.joint_isometry) asks for ``backend="qdldl"``
at every size: cholespy has no refactorization and redoes its analysis each time, and there QDLDL factored that
system 2.1-2.6x faster from 10k to 120k rows and 1.2x at 306k (0.21 against 0.44 s at 50k), and refactored it
in another 15 % less.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

import qdldl

try:
    import cholespy
except ImportError:  # pragma: no cover - the wheel is a dependency; QDLDL alone still works
    cholespy = None

# from this many unknowns on, CHOLMOD (see the module docstring)
CHOLMOD_MIN_N = 20000


class SparseCholesky:
    """Factor a symmetric positive definite sparse matrix once; solve for many right-hand sides.

    Parameters
    ----------
    A : (n, n) scipy sparse matrix, symmetric positive definite
    upper_csc : bool
        A is already its upper triangle in CSC form with sorted indices (as :class:`UpperBlockAssembly` builds it).
    backend : "auto" (by size, CHOLMOD_MIN_N), "qdldl" or "cholmod" (see the module docstring)
    """

    def __init__(self, A: sp.spmatrix, upper_csc: bool = False, backend: str = "auto"):
        if backend not in ("auto", "qdldl", "cholmod"):
            raise ValueError(f"backend must be auto, qdldl or cholmod, got {backend!r}")
        self.n = A.shape[0]
        self.upper_csc = upper_csc
        self._cholmod = cholespy is not None and (backend == "cholmod" or
                                                  (backend == "auto" and self.n >= CHOLMOD_MIN_N))
        self._qdldl = None
        self._factor(A)

    def _factor(self, A: sp.spmatrix) -> None:
        if self._cholmod:
            A = (A + sp.triu(A, 1).T).tocsr() if self.upper_csc else sp.csr_matrix(A)
            A.sum_duplicates()
            self._solver = cholespy.CholeskySolverD(self.n, A.indptr.astype(np.int32), A.indices.astype(np.int32),
                                                    A.data.astype(np.float64), cholespy.MatrixType.CSR)
            return
        if self.upper_csc:
            U = A
        else:
            U = sp.triu(sp.csc_matrix(A), format="csc")
            U.sum_duplicates()
        if self._qdldl is not None and self._same_pattern(U):
            self._qdldl.update(U, upper=True)
        else:
            self._qdldl = qdldl.Solver(U, upper=True)
            self._pattern = (U.shape, U.indptr, U.indices)

    def _same_pattern(self, U: sp.csc_matrix) -> bool:
        shape, indptr, indices = self._pattern
        if U.shape != shape:
            return False
        if U.indptr is indptr and U.indices is indices:  # one prebuilt pattern (design.frames.FaceStructure)
            return True
        return np.array_equal(U.indptr, indptr) and np.array_equal(U.indices, indices)

    def refactor(self, A: sp.spmatrix) -> "SparseCholesky":
        """Factor A anew, reusing the symbolic analysis when A has the sparsity pattern of the matrix factored
        before (a new analysis otherwise). The earlier factorization is gone."""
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


def factor_again(factor: SparseCholesky | None, A: sp.spmatrix, upper_csc: bool = False,
                 backend: str = "auto") -> SparseCholesky:
    """``factor`` refactored with A (same pattern as before), or a new factorization of A when there is none yet
    (with ``backend``)."""
    if factor is None:
        return SparseCholesky(A, upper_csc=upper_csc, backend=backend)
    return factor.refactor(A)


def take_over(holder, A: sp.spmatrix) -> SparseCholesky:
    """The factorization of A (upper triangle, CSC: design.frames.StiffnessAssembly) for ``holder``, a fold or a
    flattening being built: taken over from ``holder.reuse``, one built before on the same faces and no longer
    needed, when that is given; the symbolic analysis is then kept (:meth:`SparseCholesky.refactor`; at 468
    unknowns 0.1 against 0.5 ms). ``reuse`` is cleared on both: kept, it would hold every earlier build alive."""
    old, holder.reuse = holder.reuse, None
    if old is not None and getattr(old, "solver", None) is not None:
        solver, old.solver = old.solver, None
        return solver.refactor(A)
    return SparseCholesky(A, upper_csc=True)


class UpperBlockAssembly:
    """The upper triangle, in compressed columns, of sum_e c_e c_e^T + diag: a Gauss-Newton matrix J^T J + D.

    Row e of J has its k nonzeros at the fixed columns ``cols[e]`` (an (m, k) int array). The sparsity pattern is
    analysed once; each :meth:`matrix` call is one outer product per row and one bincount, and gives the form that
    ``SparseCholesky(A, upper_csc=True)`` reads, so no triangle extraction or format change happens per
    Levenberg-Marquardt step (design.isometric_fold; design.joint_isometry uses :class:`RowGramAssembly`).
    """

    def __init__(self, cols: np.ndarray, size: int):
        k = cols.shape[1]
        r = np.repeat(cols[:, :, None], k, axis=2).reshape(-1)
        c = np.repeat(cols[:, None, :], k, axis=1).reshape(-1)
        rows = np.concatenate([r, np.arange(size)])
        cols_ = np.concatenate([c, np.arange(size)])
        upper = rows <= cols_
        self.keep = np.flatnonzero(upper)
        key = cols_[upper].astype(np.int64) * size + rows[upper]  # column-major: compressed columns
        uniq, self.inverse = np.unique(key, return_inverse=True)
        self.indices = (uniq % size).astype(np.int32)
        self.indptr = np.searchsorted(uniq // size, np.arange(size + 1)).astype(np.int32)
        self.size = size

    def matrix(self, C: np.ndarray, diag: np.ndarray) -> sp.csc_matrix:
        """The upper triangle (CSC) of sum_e C[e] C[e]^T (at the columns given first) plus diag (size,)."""
        outer = (C[:, :, None] * C[:, None, :]).reshape(-1)
        w = np.concatenate([outer, diag])[self.keep]
        data = np.bincount(self.inverse, weights=w, minlength=len(self.indices))
        return sp.csc_matrix((data, self.indices, self.indptr), shape=(self.size, self.size))


class RowGramAssembly:
    """The upper triangle, in compressed columns, of J diag(w) J^T + diag(d), for a J of fixed sparsity pattern.

    Row e of J (m rows) has its nonzeros at the columns ``cols[e]`` (an (m, k) int array, distinct within a row;
    -1 pads a row with fewer). Two rows meet where they share a column, so the pattern is analysed once, as the
    list of every pair of nonzeros in one column; each :meth:`matrix` call is one product per pair and one
    bincount. The pattern never changes with the values (a numerical zero stays a stored entry), so a
    factorization can be redone on it (:func:`factor_again`). This is the smaller system of a least-squares step
    when J has fewer rows than columns: (J^T J + D) s = -J^T g is solved as s = -D^-1 J^T y with
    (J D^-1 J^T + I) y = g (design.joint_isometry).
    """

    def __init__(self, cols: np.ndarray, size: int):
        m, k = cols.shape
        self.m, self.size = m, size
        flat = cols.ravel().astype(np.int64)
        entry = np.flatnonzero(flat >= 0)  # index into cols.ravel() (and C.ravel()) of each stored nonzero
        col = flat[entry]
        order = entry[np.argsort(col, kind="stable")]
        col_s = flat[order]
        start = np.searchsorted(col_s, col_s, side="left")  # first nonzero of each one's column
        count = np.bincount(col_s, minlength=size)[col_s]
        pos = np.arange(len(col_s)) - start
        first, second = [], []
        for off in range(int(count.max()) if len(count) else 0):  # the nonzero `off` places on in its column
            ok = np.flatnonzero(pos + off < count)
            first.append(order[ok])
            second.append(order[ok + off])
        a = np.concatenate(first + [np.zeros(0, np.int64)])
        b = np.concatenate(second + [np.zeros(0, np.int64)])
        self.a, self.b, self.col = a, b, flat[a]
        ra, rb = a // k, b // k
        lo, hi = np.minimum(ra, rb), np.maximum(ra, rb)
        key = np.concatenate([hi * m + lo, np.arange(m, dtype=np.int64) * (m + 1)])  # + the diagonal of d
        uniq, self.inverse = np.unique(key, return_inverse=True)
        self.indices = (uniq % m).astype(np.int32)
        self.indptr = np.searchsorted(uniq // m, np.arange(m + 1)).astype(np.int32)

    def matrix(self, C: np.ndarray, w: np.ndarray, d: np.ndarray) -> sp.csc_matrix:
        """The upper triangle (CSC) of J diag(w) J^T + diag(d), J's row e holding C[e] at the columns given first."""
        c = C.ravel()
        vals = np.concatenate([c[self.a] * c[self.b] * w[self.col], d])
        data = np.bincount(self.inverse, weights=vals, minlength=len(self.indices))
        return sp.csc_matrix((data, self.indices, self.indptr), shape=(self.m, self.m))
