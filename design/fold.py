"""Folding simulation (paper section 3.2): fold the 2D pattern toward the target shape.

Minimizes E_apx + lambda E_rgd (equation 7) by local/global iterations, with
E_apx = sum_i (m_i / mean m) |v_i - v'_i|^2 and E_rgd = sum_k A_k |J_k - R_k|^2, J_k the 3x2 Jacobian from the
pattern triangle to the folded one and R_k its nearest orthonormal frame. Both terms are lengths squared, so lambda
has no unit: the same part in millimetres or metres gives the same design (the paper's plain sums are not
scale-free). With uniform faces this is the paper's form measured in units of sqrt(mean face area).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from design.anderson import anderson
from design.cholesky import take_over
from design.frames import GradientOperator, gradient_coefficients, stiffness_blocks, vertex_areas
from design.rotations import nearest_frame_3x2


@dataclass
class Folder:
    """Prefactored folding of one pattern P (n, 2) toward a target (n, 3)."""

    P: np.ndarray
    F: np.ndarray
    target: np.ndarray
    lam: float = 10.0
    # a Folder on the same faces no longer needed: its factorization is taken over (design.cholesky refactor:
    # the symbolic analysis is kept), and it cannot step any more
    reuse: "Folder | None" = field(default=None, repr=False, compare=False)

    def __post_init__(self):
        n = len(self.P)
        Q = np.asarray(self.P, dtype=np.float64)[:, :2][self.F]
        self.D, self.A = gradient_coefficients(Q)
        self.A = np.abs(self.A)
        m = vertex_areas(np.column_stack([self.P[:, :2], np.zeros(n)]), self.F)
        self.w = m / m.mean()
        self.grad = GradientOperator(self.F, self.D, n)
        self._lamA = self.lam * self.A
        self._r = np.empty((2 * len(self.F), 3))
        asm = self.grad.structure.stiffness(None)
        K = asm.matrix(self.lam * stiffness_blocks(self.D, self.A), diag=self.w)
        self.solver = take_over(self, K)

    def step(self, X: np.ndarray) -> tuple[np.ndarray, float]:
        """One local/global iteration: nearest 3x2 frames from the gradient columns, then the global solve.

        Returns the next shape and the energy E_apx + lambda E_rgd of X itself, which the local step yields for
        free: |J - R|^2 = |J|^2 - 2 tr(R^T J) + 2, and tr(R^T J) is the sum of J's singular values, t below.
        """
        m = self.grad.m
        gs = self.grad.Gs @ X
        g0, g1 = gs[:m], gs[m:]  # (m, 3) each: the first and second columns of every J
        a = np.einsum("ij,ij->i", g0, g0)
        b = np.einsum("ij,ij->i", g0, g1)
        c = np.einsum("ij,ij->i", g1, g1)
        s = np.sqrt(np.maximum(a * c - b * b, 0.0))
        t = np.sqrt(a + c + 2 * s)
        ok = s > 1e-12 * np.maximum(a + c, 1e-300)
        r = self._r  # lambda A_k R_k, both columns stacked like gs
        if not ok.all():  # collapsed faces: the SVD fallback of nearest_frame_3x2
            R = nearest_frame_3x2(np.stack([g0, g1], axis=2))
            r0, r1 = R[:, :, 0], R[:, :, 1]
            t = (r0 * g0).sum(1) + (r1 * g1).sum(1)
            np.multiply(r0, self._lamA[:, None], out=r[:m])
            np.multiply(r1, self._lamA[:, None], out=r[m:])
        else:
            k = self._lamA / (s * t)
            # R = J adj(S + sI) / (s t), columns: r0 = ((c + s) g0 - b g1) k, r1 = ((a + s) g1 - b g0) k
            bk = (b * k)[:, None]
            np.multiply(g0, ((c + s) * k)[:, None], out=r[:m])
            r[:m] -= bk * g1
            np.multiply(g1, ((a + s) * k)[:, None], out=r[m:])
            r[m:] -= bk * g0
        rhs = self.grad.GsT @ r
        rhs += self._base
        e_rgd = float(self.A @ np.maximum(a + c - 2.0 * t + 2.0, 0.0))
        d = X - self.target
        e_apx = float(self.w @ np.einsum("ij,ij->i", d, d))
        return self.solver.solve(rhs), e_apx + self.lam * e_rgd

    def energies(self, X: np.ndarray) -> tuple[float, float]:
        """(E_apx, E_rgd) of the folded shape X against the target and the pattern, in the weighted forms above."""
        J = self.grad.jacobians(X)
        R = nearest_frame_3x2(J)
        e_rgd = float((self.A * ((J - R) ** 2).sum(axis=(1, 2))).sum())
        e_apx = float((self.w * ((X - self.target) ** 2).sum(axis=1)).sum())
        return e_apx, e_rgd

    def run(self, X0: np.ndarray, iterations: int = 50, rel_tol: float = 1e-6) -> tuple[np.ndarray, int]:
        """Local/global iterations from X0, Anderson-accelerated (design.anderson), until the energy's relative
        drop is below ``rel_tol``; returns the shape and the number of steps done."""
        self._base = self.w[:, None] * self.target
        return anderson(self.step, np.asarray(X0, dtype=np.float64), iterations, rel_tol)
