"""design.cholesky: both backends solve the same systems, and refactor() reuses the analysis correctly."""

import numpy as np
import pytest
import scipy.sparse as sp

import design.cholesky as dc
from design.cholesky import SparseCholesky


def _spd(n, seed=0):
    """A sparse SPD matrix with a mesh-like pattern: a weighted grid Laplacian (k x k >= n nodes, cut to n), plus a
    positive diagonal."""
    rng = np.random.default_rng(seed)
    k = int(np.ceil(np.sqrt(n)))
    idx = np.arange(k * k).reshape(k, k)
    i = np.concatenate([idx[:, :-1].ravel(), idx[:-1, :].ravel()])
    j = np.concatenate([idx[:, 1:].ravel(), idx[1:, :].ravel()])
    keep = (i < n) & (j < n)
    w = rng.uniform(0.5, 2.0, keep.sum())
    W = sp.coo_matrix((w, (i[keep], j[keep])), shape=(n, n)).tocsr()
    W = W + W.T
    L = sp.diags(np.asarray(W.sum(1)).ravel()) - W
    return (L + sp.diags(rng.uniform(0.1, 1.0, n))).tocsr()


@pytest.mark.parametrize("n", [300, dc.CHOLMOD_MIN_N + 5])  # QDLDL, then CHOLMOD
def test_solves_match_the_matrix(n):
    A = _spd(n)
    b = np.random.default_rng(1).standard_normal((n, 3))
    x = SparseCholesky(A).solve(b)
    assert np.abs(A @ x - b).max() < 1e-9 * np.abs(b).max() * n
    assert np.allclose(SparseCholesky(A).solve(b[:, 0]), x[:, 0], atol=1e-10)


def test_refactor_gives_the_new_matrix_solution():
    A = _spd(400)
    s = SparseCholesky(A)
    B = (A + sp.diags(np.linspace(1.0, 5.0, 400))).tocsr()  # same pattern, other values
    b = np.ones(400)
    x = s.refactor(B).solve(b)
    assert np.abs(B @ x - b).max() < 1e-10
    assert np.abs(A @ x - b).max() > 1e-3  # it really is B's solution, not A's


@pytest.mark.parametrize("n", [200, dc.CHOLMOD_MIN_N + 5])
def test_upper_csc_input_is_taken_as_the_upper_triangle(n):
    A = _spd(n)
    U = sp.triu(A, format="csc")
    U.sort_indices()
    b = np.arange(float(n))
    assert np.allclose(SparseCholesky(U, upper_csc=True).solve(b), SparseCholesky(A).solve(b), atol=1e-8)


@pytest.mark.parametrize("backend", ["qdldl", "cholmod"])
def test_a_chosen_backend_is_used_at_any_size(backend):
    n = dc.CHOLMOD_MIN_N + 5 if backend == "qdldl" else 300  # the size alone would pick the other one
    A = _spd(n)
    U = sp.triu(A, format="csc")
    U.sort_indices()
    s = dc.factor_again(None, U, upper_csc=True, backend=backend)
    assert s._cholmod == (backend == "cholmod")
    b = np.random.default_rng(2).standard_normal(n)
    assert np.abs(A @ s.solve(b) - b).max() < 1e-9 * np.abs(b).max() * n
    B = (A + sp.diags(np.full(n, 3.0))).tocsr()
    UB = sp.triu(B, format="csc")
    UB.sort_indices()
    assert np.abs(B @ dc.factor_again(s, UB, upper_csc=True).solve(b) - b).max() < 1e-9 * np.abs(b).max() * n
    with pytest.raises(ValueError, match="backend"):
        SparseCholesky(A, backend="umfpack")


@pytest.mark.parametrize("pad", [False, True])
def test_row_gram_assembly_matches_the_sparse_product(pad):
    """RowGramAssembly gives the upper triangle of J diag(w) J^T + diag(d), rows padded with -1 or not."""
    rng = np.random.default_rng(4)
    m, size, k = 80, 50, 5
    cols = np.array([rng.choice(size, k, replace=False) for _ in range(m)])
    if pad:
        cols[::3, 3:] = -1  # every third row has three nonzeros
    C, w, d = rng.normal(size=(m, k)), rng.random(size), rng.random(m)
    keep = cols >= 0
    J = sp.csr_matrix((C[keep], (np.nonzero(keep)[0], cols[keep])), shape=(m, size))
    K = (J @ sp.diags(w) @ J.T + sp.diags(d)).toarray()
    asm = dc.RowGramAssembly(cols, size)
    U = asm.matrix(C, w, d)
    assert np.abs(U.toarray() - np.triu(K)).max() < 1e-12
    # the pattern holds whatever the values: a row of zeros keeps its entries, so a factorization can be redone
    C0 = C.copy()
    C0[0] = 0.0
    assert asm.matrix(C0, w, d).nnz == U.nnz


def test_refactor_with_another_pattern_analyses_it_anew():
    """A matrix of another pattern (or size) given to refactor() is factored right, not with the old analysis."""
    A = _spd(400)
    s = SparseCholesky(A)
    C = (A + sp.diags(np.full(399, -0.2), 1) + sp.diags(np.full(399, -0.2), -1) + sp.diags(np.full(400, 1.0)))
    C = C.tocsr()
    C.eliminate_zeros()
    assert C.nnz != A.nnz  # new entries: another pattern
    b = np.random.default_rng(5).standard_normal(400)
    assert np.abs(C @ s.refactor(C).solve(b) - b).max() < 1e-9
    D = _spd(300, seed=3)  # another size
    b3 = np.ones(300)
    assert np.abs(D @ s.refactor(D).solve(b3) - b3).max() < 1e-9


def test_a_fold_or_flattening_taking_over_a_factorization_matches_a_fresh_build():
    """Folder(..., reuse=old) and Flattener(..., reuse=old) give the fresh build's steps; the old one is spent."""
    from design.flatten import Flattener
    from design.fold import Folder
    from tests.conftest import grid_mesh

    V, F = grid_mesh(7, 6)
    V = np.column_stack([V[:, :2], 0.3 * (V[:, 0] - 0.5) ** 2 - 0.2 * (V[:, 1] - 0.5) ** 2])  # a saddle
    rng = np.random.default_rng(6)
    P = V[:, :2] + 0.01 * rng.standard_normal((len(V), 2))
    X = V + 0.01 * rng.standard_normal(V.shape)
    old = Folder(P, F, V, 10.0)
    new = Folder(P * 1.1, F, V * 0.9, 40.0, reuse=old)
    fresh = Folder(P * 1.1, F, V * 0.9, 40.0)
    assert old.solver is None and new.reuse is None
    assert np.allclose(new.run(X, 5, 0.0)[0], fresh.run(X, 5, 0.0)[0], atol=1e-12)
    flat_old = Flattener(V, F)
    flat_new = Flattener(X, F, reuse=flat_old)
    assert flat_old.solver is None
    assert np.allclose(flat_new.run(P, 5, 0.0)[0], Flattener(X, F).run(P, 5, 0.0)[0], atol=1e-12)
