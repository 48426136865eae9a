"""The two sparse Cholesky backends of design.cholesky, side by side, on the solver's own matrices.

    python -m benchmarks.bench_cholesky [MESH ...]

For each mesh: the fold's global matrix (mass + lambda * cotangent Laplacian, n unknowns) and the edge-length
Levenberg-Marquardt matrix of design.isometric_fold (3n unknowns). Printed: cholespy's (CHOLMOD) factorization and
solve, QDLDL's first factorization, its refactorization with the symbolic analysis reused, and its solve, in ms.
design.cholesky picks QDLDL for the factor-per-step systems and for small ones, CHOLMOD for large systems that
serve many solves.
"""

from __future__ import annotations

import pathlib
import sys
import time

import numpy as np
import scipy.sparse as sp

ROOT = pathlib.Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "meshes"
DEFAULT = ["face_mask_mediapipe", "hemisphere_open", "head_open_f10000", "face_mask_bff", "sub_mountain_loop1"]


def _best(f, repeat):
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - t)
    return 1e3 * best


def bench(label: str, M: sp.spmatrix, upper_csc: sp.csc_matrix | None = None) -> None:
    import cholespy  # noqa: F401 - the comparison needs both backends
    import qdldl

    n = M.shape[0]
    repeat = 5 if n < 50000 else 2
    U = upper_csc if upper_csc is not None else sp.triu(sp.csc_matrix(M), format="csc")
    b = np.random.default_rng(0).standard_normal(n)
    import design.cholesky as dc

    cm = dc.cholespy.CholeskySolverD
    A = sp.csr_matrix(M)
    mk = lambda: cm(n, A.indptr.astype(np.int32), A.indices.astype(np.int32), A.data,  # noqa: E731
                    dc.cholespy.MatrixType.CSR)
    chol_factor = _best(mk, repeat)
    s = mk()
    x = np.empty_like(b)
    chol_solve = _best(lambda: s.solve(b, x), repeat)
    q_first = _best(lambda: qdldl.Solver(U, upper=True), repeat)
    q = qdldl.Solver(U, upper=True)
    q_update = _best(lambda: q.update(U, upper=True), repeat)
    q_solve = _best(lambda: q.solve(b), repeat)
    print(f"{label:34s}{n:9d}{M.nnz:11d}{chol_factor:11.1f}{chol_solve:9.2f}{q_first:11.1f}{q_update:10.1f}"
          f"{q_solve:9.2f}", flush=True)


def main(argv=None) -> None:
    from design.frames import GradientOperator, gradient_coefficients, vertex_areas
    from design.intake import load_mesh
    from design.isometric_fold import _EdgeSystem
    from design.lscm import lscm

    names = (sys.argv[1:] if argv is None else argv) or DEFAULT
    print(f"{'system':34s}{'n':>9s}{'nnz':>11s}{'chol fac':>11s}{'solve':>9s}{'qdldl fac':>11s}{'refac':>10s}"
          f"{'solve':>9s}   (ms; cholespy = CHOLMOD, qdldl refac reuses the analysis)")
    for name in names:
        path = name if name.endswith(".obj") else str(SHARED / f"{name}.obj")
        mesh, _ = load_mesh(path)
        V, F = mesh.V, mesh.F
        P = lscm(V, F)
        D, A = gradient_coefficients(P[F])
        L = GradientOperator(F, D, len(V)).laplacian(np.abs(A))
        m = vertex_areas(np.column_stack([P, np.zeros(len(P))]), F)
        bench(f"{pathlib.Path(path).stem} fold", sp.diags(m / m.mean()) + 10.0 * L)
        es = _EdgeSystem(P, F)
        E = es.E
        d = V[E[:, 0]] - V[E[:, 1]]
        c = 2.0 * d / es.L2[:, None]
        H = es.asm.matrix(np.hstack([c, -c]), 1e-3 * float((c * c).sum()) / len(V) * es.Wd)
        full = H + sp.triu(H, 1).T
        bench(f"{pathlib.Path(path).stem} edge LM", full, upper_csc=H)


if __name__ == "__main__":
    main()
