"""Per-face local frames and gradient operators shared by LSCM, flattening and folding.

For face k with rest corners q0, q1, q2 (2D), the map to target corners x_j has Jacobian
J_k = X_k^T D_k, where X_k is the (3, d) matrix of target corners and D_k the (3, 2) matrix below.
"""

from __future__ import annotations

import functools
import hashlib
from collections import OrderedDict

import numpy as np
import scipy.sparse as sp


def local_frames(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(m, 3, 2) each 3D triangle laid isometrically in its own plane: q0 = 0, q1 on the +x axis, q2 above it."""
    P = V[F]
    e1 = P[:, 1] - P[:, 0]
    e2 = P[:, 2] - P[:, 0]
    l1 = np.linalg.norm(e1, axis=1)
    u = e1 / l1[:, None]
    x2 = (e2 * u).sum(axis=1)
    y2 = np.linalg.norm(e2 - x2[:, None] * u, axis=1)
    Q = np.zeros((len(F), 3, 2))
    Q[:, 1, 0] = l1
    Q[:, 2, 0] = x2
    Q[:, 2, 1] = y2
    return Q


def gradient_coefficients(Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """D (m, 3, 2) with J = X^T D for rest corners Q (m, 3, 2); and the signed rest areas (m,)."""
    E = np.stack([Q[:, 1] - Q[:, 0], Q[:, 2] - Q[:, 0]], axis=2)  # (m, 2, 2) columns are edges
    det = E[:, 0, 0] * E[:, 1, 1] - E[:, 0, 1] * E[:, 1, 0]
    inv = np.empty_like(E)
    inv[:, 0, 0] = E[:, 1, 1] / det
    inv[:, 0, 1] = -E[:, 0, 1] / det
    inv[:, 1, 0] = -E[:, 1, 0] / det
    inv[:, 1, 1] = E[:, 0, 0] / det
    S = np.array([[-1.0, -1.0], [1.0, 0.0], [0.0, 1.0]])
    D = S[None] @ inv
    return D, 0.5 * det


def vertex_areas(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(n,) barycentric (lumped) vertex areas: a third of each incident face's area."""
    P = V[F]
    a = 0.5 * np.linalg.norm(np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]), axis=1)
    return np.bincount(F.ravel(), weights=np.repeat(a / 3.0, 3), minlength=len(V))


class FaceStructure:
    """The sparsity patterns that depend on the faces F (over n vertices) alone, analysed once per face list.

    The flattening and the fold are rebuilt on a new pattern or shape at every round of the inner loop and of the
    continuation, and building their sparse matrices through scipy's general constructors (COO to CSR, sums of
    products, transposes, triangle extraction) took ten times a local/global step at 900 faces (2.5 ms against
    0.12-0.23 ms). Here the patterns are laid out once; each new matrix only fills in its values.
    """

    def __init__(self, F: np.ndarray, n: int):
        F = np.asarray(F, dtype=np.int64)
        m = len(F)
        self.F, self.m, self.n = F, m, n
        f = F.ravel()
        self.g_indptr = np.arange(0, 3 * m + 1, 3, dtype=np.int32)
        self.g_indices = f.astype(np.int32)
        self.gs_indptr = np.arange(0, 6 * m + 1, 3, dtype=np.int32)
        self.gs_indices = np.concatenate([f, f]).astype(np.int32)
        # the transposes: entries ordered by vertex, the face (row) order kept within a vertex
        self.gt_perm = np.argsort(f, kind="stable")
        self.gt_indices = (self.gt_perm // 3).astype(np.int32)
        self.gt_indptr = np.concatenate([[0], np.cumsum(np.bincount(f, minlength=n))]).astype(np.int32)
        ff = np.concatenate([f, f])
        self.gst_perm = np.argsort(ff, kind="stable")
        self.gst_indices = (self.gst_perm // 3).astype(np.int32)
        self.gst_indptr = np.concatenate([[0], np.cumsum(np.bincount(ff, minlength=n))]).astype(np.int32)
        self._stiffness = {}

    def stiffness(self, pin: int | None = None) -> "StiffnessAssembly":
        """The assembly of sum_k A_k D_k D_k^T without vertex ``pin``'s row and column (None: every vertex)."""
        if pin not in self._stiffness:
            self._stiffness[pin] = StiffnessAssembly(self.F, self.n, pin)
        return self._stiffness[pin]


class StiffnessAssembly:
    """The upper triangle, in compressed columns, of the stiffness matrix sum_k A_k D_k D_k^T plus a diagonal.

    Face k adds its 3x3 block A_k D_k D_k^T (its values from :func:`stiffness_blocks`) at its vertices; the
    pattern is the vertex adjacency with the diagonal. With a pinned vertex its row and column are left out, and
    :meth:`pin_column` gives the column that couples the others to it.
    """

    def __init__(self, F: np.ndarray, n: int, pin: int | None):
        r = np.repeat(F[:, :, None], 3, axis=2).ravel()  # block entry (k, p, q): row F[k, p], column F[k, q]
        c = np.repeat(F[:, None, :], 3, axis=1).ravel()
        kept = np.ones(n, dtype=bool)
        if pin is not None:
            kept[pin] = False
        new = np.cumsum(kept) - 1  # index among the kept vertices
        size = int(kept.sum())
        self.sel = np.flatnonzero(kept[r] & kept[c] & (r <= c))
        rows = np.concatenate([new[r[self.sel]], np.arange(size)])
        cols = np.concatenate([new[c[self.sel]], np.arange(size)])
        uniq, self.inverse = np.unique(cols * size + rows, return_inverse=True)
        self.indices = (uniq % size).astype(np.int32)
        self.indptr = np.searchsorted(uniq // size, np.arange(size + 1)).astype(np.int32)
        self.size = size
        self.pin_sel = np.flatnonzero((c == pin) & kept[r]) if pin is not None else np.zeros(0, np.int64)
        self.pin_rows = new[r[self.pin_sel]]

    def matrix(self, blocks: np.ndarray, diag: np.ndarray | None = None) -> sp.csc_matrix:
        """Upper CSC of the assembled blocks (m * 9 values) plus ``diag`` (one value per kept vertex)."""
        extra = np.zeros(self.size) if diag is None else np.asarray(diag, dtype=np.float64)
        data = np.bincount(self.inverse, weights=np.concatenate([blocks[self.sel], extra]),
                           minlength=len(self.indices))
        return sp.csc_matrix((data, self.indices, self.indptr), shape=(self.size, self.size))

    def pin_column(self, blocks: np.ndarray) -> np.ndarray:
        """(size,) the pinned vertex's column of the assembled matrix, at the kept vertices."""
        return np.bincount(self.pin_rows, weights=blocks[self.pin_sel], minlength=self.size)


def stiffness_blocks(D: np.ndarray, A: np.ndarray) -> np.ndarray:
    """(m * 9,) every face's block A_k D_k D_k^T, row-major, for :class:`StiffnessAssembly`."""
    return (A[:, None, None] * np.einsum("kpc,kqc->kpq", D, D)).ravel()


_STRUCTURES: OrderedDict = OrderedDict()
_STRUCTURES_KEPT = 2  # the mesh being solved, and the one before (a cut round makes a new face list)


def face_structure(F: np.ndarray, n: int) -> FaceStructure:
    """The :class:`FaceStructure` of F over n vertices, from a small cache keyed by the faces' content (a cut
    round's new faces get their own; the last two are kept: at 34k faces one holds about 13 MB with both
    stiffness assemblies)."""
    F = np.ascontiguousarray(F, dtype=np.int64)
    key = (n, F.shape, hashlib.blake2b(F.tobytes(), digest_size=16).digest())
    st = _STRUCTURES.get(key)
    if st is None:
        st = _STRUCTURES[key] = FaceStructure(F, n)
        while len(_STRUCTURES) > _STRUCTURES_KEPT:
            _STRUCTURES.popitem(last=False)
    else:
        _STRUCTURES.move_to_end(key)
    return st


class GradientOperator:
    """The per-face gradient as two sparse (m, n) matrices G0, G1 (d/dx and d/dy in each face's rest frame).

    ``jacobians(X)`` gives J (m, d, 2) with J[k, :, c] = (G_c X)[k]; ``rhs(W)`` gives sum_k D_k W_k^T assembled
    (n, d) for W (m, d, 2). Sparse mat-vecs: about 10 times faster than the batched einsum/bincount forms at 200k
    faces. The matrices are filled into the patterns of :func:`face_structure`.
    """

    def __init__(self, F: np.ndarray, D: np.ndarray, n: int):
        st = face_structure(F, n)
        m = len(F)
        self.m, self.n, self.D, self.structure = m, n, D, st
        # both columns at once, one sparse product each way: (2m, n) and (n, 2m); the local/global steps use these.
        # G and GT, one column each, are built only when asked for (LSCM, global_step): a fold or a flattening is
        # built at every round of the inner loop and of the continuation, and four more scipy matrices were a
        # third of a build at 900 faces
        ds = np.concatenate([np.ascontiguousarray(D[:, :, c]).ravel() for c in range(2)])
        self.Gs = sp.csr_matrix((ds, st.gs_indices, st.gs_indptr), shape=(2 * m, n))
        self.GsT = sp.csr_matrix((ds[st.gst_perm], st.gst_indices, st.gst_indptr), shape=(n, 2 * m))

    @functools.cached_property
    def G(self) -> list[sp.csr_matrix]:
        st, (m, n) = self.structure, (self.m, self.n)
        return [sp.csr_matrix((np.ascontiguousarray(self.D[:, :, c]).ravel(), st.g_indices, st.g_indptr),
                              shape=(m, n)) for c in range(2)]

    @functools.cached_property
    def GT(self) -> list[sp.csr_matrix]:
        st, (m, n) = self.structure, (self.m, self.n)
        return [sp.csr_matrix((np.ascontiguousarray(self.D[:, :, c]).ravel()[st.gt_perm], st.gt_indices,
                               st.gt_indptr), shape=(n, m)) for c in range(2)]

    def jacobians(self, X: np.ndarray) -> np.ndarray:
        gs = self.Gs @ X  # the rows of G0 then G1, the same products
        return np.stack([gs[:self.m], gs[self.m:]], axis=2)

    def rhs(self, W: np.ndarray) -> np.ndarray:
        return self.GT[0] @ W[:, :, 0] + self.GT[1] @ W[:, :, 1]

    def laplacian(self, A: np.ndarray) -> sp.csr_matrix:
        """The whole symmetric sum_k A_k D_k D_k^T (n, n), CSR."""
        U = self.structure.stiffness(None).matrix(stiffness_blocks(self.D, A))
        return (U + sp.triu(U, 1).T).tocsr()
