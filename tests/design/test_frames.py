"""The prebuilt sparsity patterns of design.frames against scipy's general constructors."""

import numpy as np
import scipy.sparse as sp

from design.frames import (GradientOperator, face_structure, gradient_coefficients, local_frames,
                           stiffness_blocks)


def _grid(k=6, seed=0):
    """A bumpy k x k grid of triangles, both diagonals' directions mixed."""
    rng = np.random.default_rng(seed)
    x, y = np.meshgrid(np.arange(k + 1.0), np.arange(k + 1.0))
    V = np.column_stack([x.ravel(), y.ravel(), 0.3 * rng.normal(size=x.size)])
    F = []
    for i in range(k):
        for j in range(k):
            a, b, c, d = i * (k + 1) + j, i * (k + 1) + j + 1, (i + 1) * (k + 1) + j, (i + 1) * (k + 1) + j + 1
            F += [[a, b, d], [a, d, c]] if (i + j) % 2 else [[a, b, c], [b, d, c]]
    return V, np.array(F)


def _reference(V, F):
    n, m = len(V), len(F)
    D, A = gradient_coefficients(local_frames(V, F))
    rows = np.repeat(np.arange(m), 3)
    G = [sp.csr_matrix((D[:, :, c].ravel(), (rows, F.ravel())), shape=(m, n)) for c in range(2)]
    L = (G[0].T @ sp.diags(A) @ G[0] + G[1].T @ sp.diags(A) @ G[1]).tocsr()
    return D, A, G, L


def test_gradient_operator_matches_coo_assembly():
    V, F = _grid()
    D, A, G, L = _reference(V, F)
    g = GradientOperator(F, D, len(V))
    for c in range(2):
        assert abs(g.G[c] - G[c]).max() == 0
        assert abs(g.GT[c] - G[c].T).max() == 0
    assert abs(g.Gs - sp.vstack(G)).max() == 0
    assert abs(g.GsT - sp.vstack(G).T).max() == 0
    X = np.random.default_rng(1).normal(size=(2 * len(F), 3))
    assert np.allclose(g.GsT @ X, sp.vstack(G).T @ X, rtol=0, atol=1e-12)
    assert abs(g.laplacian(A) - L).max() < 1e-12 * abs(L).max()


def test_stiffness_with_a_pinned_vertex_and_a_diagonal():
    V, F = _grid(seed=2)
    n = len(V)
    D, A, _, L = _reference(V, F)
    blocks = stiffness_blocks(D, A)
    pin = int(F[0, 0])
    free = np.setdiff1d(np.arange(n), [pin])
    asm = face_structure(F, n).stiffness(pin)
    U = asm.matrix(blocks)
    assert U.shape == (n - 1, n - 1)
    assert sp.tril(U, -1).nnz == 0                       # the upper triangle only
    full = (U + sp.triu(U, 1).T).toarray()
    assert np.allclose(full, L[free][:, free].toarray(), rtol=0, atol=1e-12)
    assert np.allclose(asm.pin_column(blocks), L[free][:, [pin]].toarray().ravel(), rtol=0, atol=1e-12)
    # the fold's matrix: a diagonal added, every vertex kept
    w = np.linspace(1.0, 2.0, n)
    U0 = face_structure(F, n).stiffness(None).matrix(3.0 * blocks, diag=w)
    assert np.allclose((U0 + sp.triu(U0, 1).T).toarray(), (sp.diags(w) + 3.0 * L).toarray(), rtol=0, atol=1e-12)


def test_structures_are_cached_by_content():
    V, F = _grid()
    n = len(V)
    assert face_structure(F, n) is face_structure(F.copy(), n)
    G = F.copy()
    G[0] = G[0, [1, 2, 0]]                                # same face, other first corner: another pattern
    assert face_structure(G, n) is not face_structure(F, n)
    assert face_structure(F, n + 1) is not face_structure(F, n)
