"""Elastic flattening (paper section 3.1): local/global minimization of the rigidity energy from 3D to 2D.

E = sum_k A_k |J_k - R_k|_F^2 with J_k the 2x2 Jacobian from face k's own plane to the pattern and R_k its
nearest rotation: the area-weighted form of the paper's E_rgd (equation 3), whose accessory normal point makes the
normal column exact so only the in-plane part remains.

Glued vertices (``glue``): the pattern's unknowns may be fewer than the shape's vertices. A slit through a
hyperbolic region stays closed in the pattern and opens in the folded shape (design.kirigami): both sides of the
slit are then one set of pattern vertices, while each face keeps its own 3D shape as the rest state.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from design.anderson import anderson
from design.cholesky import take_over
from design.frames import GradientOperator, gradient_coefficients, local_frames, stiffness_blocks
from design.metrics import signed_areas_2d
from design.rotations import nearest_rotation_2x2


def representatives(glue: np.ndarray) -> np.ndarray:
    """(k,) int: for each pattern vertex 0..k-1 of ``glue`` (n,), the first shape vertex glued to it, where a glued
    pattern is read from a per-vertex one."""
    glue = np.asarray(glue, dtype=np.int64)
    first = np.zeros(int(glue.max()) + 1 if len(glue) else 0, dtype=np.int64)
    first[glue[::-1]] = np.arange(len(glue))[::-1]  # the last write wins: the first occurrence
    return first


@dataclass
class Flattener:
    """Prefactored flattening of one 3D shape; ``run`` may be called from several starts.

    ``glue`` (n,) int, optional: the pattern vertex of each shape vertex (module docstring), 0..k-1. The pattern
    then has k unknowns: ``step``, ``energy`` work on (k, 2) patterns, ``Fp`` = glue[F] are the faces over them;
    ``run`` and ``global_step`` take and give one position per shape vertex (n, 2), the glued ones equal.
    """

    V: np.ndarray
    F: np.ndarray
    glue: np.ndarray | None = None
    reuse: "Flattener | None" = field(default=None, repr=False, compare=False)  # as design.fold.Folder's

    def __post_init__(self):
        self.Q = local_frames(self.V, self.F)
        self.D, self.A = gradient_coefficients(self.Q)
        if self.glue is None:
            self.Fp, n = self.F, len(self.V)
        else:
            self.glue = np.asarray(self.glue, dtype=np.int64)
            self.Fp, n = self.glue[self.F], int(self.glue.max()) + 1
            self._first = representatives(self.glue)
        self.n_pattern = n
        self.grad = GradientOperator(self.Fp, self.D, n)
        self.pin = int(self.Fp[0, 0])
        self.free = np.setdiff1d(np.arange(n), [self.pin])
        blocks = stiffness_blocks(self.D, self.A)
        asm = self.grad.structure.stiffness(self.pin)
        self.l_fp = asm.pin_column(blocks)[:, None]  # the pinned vertex's column of the Laplacian, at the others
        self.solver = take_over(self, asm.matrix(blocks))

    def step(self, P: np.ndarray) -> tuple[np.ndarray, float]:
        """One local/global iteration from P: nearest rotations of every face, then the global solve.

        Returns the next pattern and the energy of P itself, free from the local step: |J - R|^2 = |J|^2 - 2r + 2
        with r = tr(R^T J) = hypot(a, b).

        The rotation's cosine and sine come straight from the four gradient columns (no 2x2 matrices are built),
        and the right-hand side sum_k A_k D_k R_k^T is two sparse products: the lean form of
        ``global_step(nearest_rotation_2x2(grad.jacobians(P)))``.
        """
        m = self.grad.m
        gs = self.grad.Gs @ P
        g0, g1 = gs[:m], gs[m:]  # (m, 2) each: J00, J10 and J01, J11
        a = g0[:, 0] + g1[:, 1]
        b = g0[:, 1] - g1[:, 0]
        r = np.hypot(a, b)
        energy = float(self.A @ np.maximum(np.einsum("ij,ij->i", g0, g0) + np.einsum("ij,ij->i", g1, g1)
                                           - 2.0 * r + 2.0, 0.0))
        r[r == 0] = 1.0
        ac = self.A * (a / r)
        as_ = self.A * (b / r)
        rhs = self.grad.GsT @ np.column_stack([np.concatenate([ac, -as_]), np.concatenate([as_, ac])])
        out = np.empty_like(P)
        out[self.pin] = P[self.pin]
        out[self.free] = self.solver.solve(rhs[self.free] - self.l_fp * P[self.pin][None, :])
        return out, energy

    def energy(self, P: np.ndarray) -> float:
        J = self.grad.jacobians(P)
        R = nearest_rotation_2x2(J)
        return float((self.A * ((J - R) ** 2).sum(axis=(1, 2))).sum())

    def global_step(self, R: np.ndarray, pin_position: np.ndarray) -> np.ndarray:
        b = self.grad.rhs(self.A[:, None, None] * R)
        P = np.empty((self.n_pattern, 2))
        P[self.pin] = pin_position
        P[self.free] = self.solver.solve(b[self.free] - self.l_fp * pin_position[None, :])
        return self.per_vertex(P)

    def glued(self, P: np.ndarray) -> np.ndarray:
        """The pattern unknowns (k, 2) of a per-vertex pattern (n, 2): each from one of its shape vertices."""
        P = np.asarray(P, dtype=np.float64)[:, :2]
        return P if self.glue is None else P[self._first]

    def per_vertex(self, P: np.ndarray) -> np.ndarray:
        """The per-vertex pattern (n, 2) of the pattern unknowns (k, 2)."""
        return P if self.glue is None else P[self.glue]

    def run(self, P0: np.ndarray, iterations: int = 50, rel_tol: float = 1e-6) -> tuple[np.ndarray, int]:
        """Local/global iterations from P0 until the energy's relative drop is below ``rel_tol``.

        Flip-safe: a global step that would turn a counter-clockwise face clockwise is cut back along the segment
        from the previous pattern (bisection) so the pattern never gains a flipped face; the plain ARAP global step
        flips hundreds of faces on strongly curved inputs (a head, a hand) and the fold then builds on them.
        Returns the pattern (n, 2) and the number of iterations done.
        """
        P = self.glued(P0).copy()
        _ccw = lambda Q: signed_areas_2d(Q, self.Fp) > 0  # noqa: E731
        ok0 = _ccw(P)

        def safe(P, Pn):  # the plain step, cut back along the segment until no face turns clockwise
            t = 1.0
            while t > 1e-4:
                Pt = P + t * (Pn - P)
                if not (ok0 & ~_ccw(Pt)).any():
                    return Pt
                t *= 0.5
            return None

        P, its = anderson(self.step, P, iterations, rel_tol, plain=safe,
                          admissible=lambda Pa: not (ok0 & ~_ccw(Pa)).any())
        return self.per_vertex(P), its


def flatten(V: np.ndarray, F: np.ndarray, P0: np.ndarray, iterations: int = 50) -> np.ndarray:
    """Flatten the 3D shape (V, F) starting from the 2D positions P0; see :class:`Flattener`."""
    return Flattener(V, F).run(P0, iterations)[0]
