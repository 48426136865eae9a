"""Make a near-isometric (pattern, folded shape) pair exactly isometric by moving both at once.

The other finishers of design.exactify hold one side fixed: the angle-sum projection moves the folded shape only
(its constraints are of second order at nearly flat vertices, so Gauss-Newton crawls there), and the edge-length
fold keeps the pattern (a flat pattern folds in only B - 3 ways, B its boundary vertices, so an isometric fold
near a curved target is rare). Here the unknowns are the folded shape X (n, 3) and the pattern P (n, 2) together,
and the residual of edge e = (i, j) is

    g_e = (|x_i - x_j|^2 - |p_i - p_j|^2) / L_e^2,   L_e the pattern's length at the start,

which an isometric pair zeroes whatever its shape: the solution set is every developable shape with its layout,
so there is almost always one close by. Levenberg-Marquardt with Marquardt's diagonal scaling, (J^T J + mu
diag(J^T J)) dz = -J^T g: with the input's sliver triangles (edges 1/50 of the median) a scalar damping leaves
the long edges' rows swamped and the iteration stalls; the scaled one does not. The scaling is per vertex, not
per coordinate: each vertex's three folded coordinates share the mean of their diagonal entries, and so do its
two pattern coordinates. Per coordinate, the normal coordinate of a nearly flat vertex, which the edge lengths
see only to second order, had almost no damping; its long steps raised the residual and were refused, half of
all steps, and mu stayed high. mu follows Nielsen's rule (scaled by how well the linear model predicted the
decrease, doubled-and-doubling on a refusal), which refuses fewer steps than dividing by 5 and multiplying by
10. On a cut round of the face (17k vertices) the two together took the largest mismatch from 1e-1 below 1e-3
in 17 steps and to 1.3e-4 in 40 (28 s), where per-coordinate scaling with that schedule ended at 9.0e-4 after 40
steps (43 s; commit 14cd062, 2026-12-14).

The pattern stays flip-free: a step that would flip a pattern triangle is refused like one that raises the
residual. With ``shorten_flips`` it is first cut to the longest of its halves, quarters, eighths and sixteenths
that flips none, and taken if that lowers the residual. Cut rounds leave a few caps (corners of 0.01 and 179.96
degrees, none in the input) that nearly every full step flips; refusing those steps raised the damping without
end, and face rounds stalled at 8e-3 to 3e-2. From one such pair the shortened steps reach 5e-4 in 20 steps
where refusing had stalled at 8.2e-3 in 11. But they are no better in general: on the uncut face's M^(1) they
end at 0.49 where refusing reaches 6.5e-4 in 40 steps (commit def7efe, 2026-12-14). So design.exactify.exactify
runs the finisher without them, and again with them from the same start only when that fails; cut rounds, which
leave the caps, use them from the start (SolveOptions.shorten_flips, set by design.cut_round).

Thin faces also get an area row, (signed pattern area - folded area) / (|p_b - p_a|^2 + |p_c - p_a|^2), zero
exactly when the face is congruent and not flipped, so it changes no solution. Edge lengths barely see a sliver's
orientation (its mirror image has the same edges to second order), so without the row the steps push a sliver
flat, every step that lowers the residual would flip it, and the damping grows without end: on the face with
eight boundary cuts one sliver (area 3e-9 of the median) held the finisher at 7.05e-3 for 100 steps. With area
rows on the faces with a corner below 10 degrees (7 % of them) it goes on to 6.8e-4 in 40 steps (commit e886a93,
2026-12-14).

The step is solved in edge space: with D = mu diag(J^T J) + floor, (J^T J + D) s = -J^T g is the same as
s = -D^-1 J^T y, (J D^-1 J^T + I) y = g. That system has one row per edge and per thin face (about 3.2n) where
J^T J has 5n, and fewer nonzeros per row (the rows that share a vertex). On the face with four boundary cuts (86k
unknowns, 51k edges) it factors in 0.5 s where J^T J took 2 s (commit 8797b20, 2026-12-14). It is assembled on
its fixed pattern (design.cholesky.RowGramAssembly) and factored by QDLDL, refactored on that pattern at each
step (design.cholesky: 0.23-0.27 s a step on the face's 54k rows, where cholespy's CHOLMOD took 0.70-0.9 s;
commit 8efd402, 2026-12-14).

With ``glue`` the pattern has fewer vertices than the folded shape (design.flatten: a slit closed in the pattern,
open in the fold). The residuals are the same, over the pattern's own vertices: both sides of a glued slit edge
are then held to the one pattern length.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np

from design.angle_sums import corner_angles
from design.cholesky import RowGramAssembly, factor_again
from design.damping import NielsenDamping, Trial, damped_step, per_vertex_scaling
from design.flatten import representatives
from design.metrics import signed_areas_2d
from design.throttle import Throttled
from design.topology import topology

log = logging.getLogger(__name__)

# faces with a pattern corner below this get an area row too (module docstring)
THIN_FACE_DEG = 10.0
# progress every fifth step, and whenever design.throttle.REPORT_EVERY_S has passed without a report: on the
# 202k-face mountain a step with its refused tries took minutes
_clock = time.perf_counter


class _FactorSlot:
    """The factorization kept from one step to the next (refactored on the same pattern)."""

    factor = None


@dataclass(frozen=True)
class JointResult:
    X: np.ndarray
    P: np.ndarray
    iterations: int
    max_rel_error: float   # largest | |x_i - x_j| / |p_i - p_j| - 1 |
    converged: bool


def joint_isometry(X0: np.ndarray, P0: np.ndarray, F: np.ndarray, tol: float = 1e-9, max_iterations: int = 80,
                   progress=None, thin_deg: float = THIN_FACE_DEG, good_enough: float = 0.0,
                   shorten_flips: bool = False, glue: np.ndarray | None = None) -> JointResult:
    """The isometric pair nearest (X0, P0) that Levenberg-Marquardt finds; see the module docstring.

    Stops when the largest relative edge mismatch is below ``tol``, when the residual norm has dropped by less
    than 2 % over six steps, when the mismatch is below ``good_enough`` and has not dropped by 10 % over five
    steps, or after ``max_iterations`` steps. Faces whose smallest pattern corner is below ``thin_deg`` degrees
    also get their area row. ``shorten_flips``: a step that would flip a pattern face is shortened rather than
    refused (module docstring). ``glue`` (n,) int: the pattern vertex of each folded vertex, 0..k-1; P0 and the
    result's P are still per folded vertex (n, 2), equal where glued.
    """
    n = len(X0)
    E = topology(F, n).E
    X = np.asarray(X0, dtype=np.float64).copy()
    P = np.asarray(P0, dtype=np.float64)[:, :2]
    if glue is None:
        glue = np.arange(n)
    glue = np.asarray(glue, dtype=np.int64)
    first = representatives(glue)
    k = len(first)  # the pattern's own vertices
    P = P[first].copy()
    Fp = glue[F]
    i, j = E[:, 0], E[:, 1]
    pi, pj = glue[i], glue[j]
    dp = P[pi] - P[pj]
    L2 = (dp * dp).sum(1)
    ecols = np.column_stack([3 * i, 3 * i + 1, 3 * i + 2, 3 * j, 3 * j + 1, 3 * j + 2,
                             3 * n + 2 * pi, 3 * n + 2 * pi + 1, 3 * n + 2 * pj, 3 * n + 2 * pj + 1])
    corners = corner_angles(np.column_stack([P, np.zeros(k)]), Fp)
    thin_faces = corners.min(axis=1) < np.radians(thin_deg)
    a, b, c = F[thin_faces].T
    pa, pb_, pc_ = Fp[thin_faces].T
    S2 = ((P[pb_] - P[pa]) ** 2).sum(1) + ((P[pc_] - P[pa]) ** 2).sum(1)  # the area rows' scale: squared lengths
    fcols = np.column_stack([3 * a, 3 * a + 1, 3 * a + 2, 3 * b, 3 * b + 1, 3 * b + 2, 3 * c, 3 * c + 1, 3 * c + 2,
                             3 * n + 2 * pa, 3 * n + 2 * pa + 1, 3 * n + 2 * pb_, 3 * n + 2 * pb_ + 1,
                             3 * n + 2 * pc_, 3 * n + 2 * pc_ + 1])
    cols = np.vstack([np.hstack([ecols, -np.ones((len(E), 5), dtype=ecols.dtype)]), fcols])
    size = 3 * n + 2 * k
    asm = RowGramAssembly(cols, size)
    ones = np.ones(len(cols))
    valid = cols >= 0
    stored = cols[valid]  # the column of each stored nonzero of J, row by row
    ok0 = signed_areas_2d(P, Fp) > 0

    def residual(X, P):
        """Edge rows, then area rows: (2D signed area - 3D area) / S2, zero exactly when the face is congruent
        and not flipped; with the 3D cross products and the 2D edge vectors the Jacobian needs."""
        dx = X[i] - X[j]
        dp = P[pi] - P[pj]
        u, v = X[b] - X[a], X[c] - X[a]
        cr = np.cross(u, v)
        pu, pv = P[pb_] - P[pa], P[pc_] - P[pa]
        area2 = 0.5 * (pu[:, 0] * pv[:, 1] - pu[:, 1] * pv[:, 0])
        area3 = 0.5 * np.linalg.norm(cr, axis=1)
        g = np.concatenate([((dx * dx).sum(1) - (dp * dp).sum(1)) / L2, (area2 - area3) / S2])
        return g, dx, dp, (u, v, cr, area3, pu, pv)

    def jacobian_rows(dx, dp, faces):
        u, v, cr, area3, pu, pv = faces
        Ce = np.column_stack([2 * dx, -2 * dx, -2 * dp, 2 * dp, np.zeros((len(dx), 5))]) / L2[:, None]
        nrm = cr / np.maximum(2 * area3, 1e-300)[:, None]
        gb, gc = 0.5 * np.cross(v, nrm), 0.5 * np.cross(nrm, u)  # d area3 / d x_b, d x_c
        pb = 0.5 * np.column_stack([pv[:, 1], -pv[:, 0]])  # d area2 / d p_b
        pc = 0.5 * np.column_stack([-pu[:, 1], pu[:, 0]])
        Cf = np.column_stack([gb + gc, -gb, -gc, -(pb + pc), pb, pc]) / S2[:, None]
        return np.vstack([Ce, Cf])

    def rel(dx, dp):
        return float(np.abs(np.sqrt((dx * dx).sum(1) / np.maximum((dp * dp).sum(1), 1e-300)) - 1.0).max())

    throttled = Throttled(progress, "isometry", clock=lambda: _clock())

    def report(detail: str, due: bool = False) -> None:
        throttled(f"fold and pattern together, {detail}", due=due)

    g, dx, dp, faces = residual(X, P)
    err = rel(dx, dp)
    damping = NielsenDamping(mu=1e-4)
    solver = _FactorSlot()
    norms, errs = [], []
    it = 0
    for it in range(1, max_iterations + 1):
        if err <= tol:
            it -= 1
            break
        norms.append(float(g @ g))
        errs.append(err)
        if len(norms) > 6 and norms[-1] > 0.98 * norms[-7]:
            break
        if err <= good_enough and len(errs) > 5 and err > 0.9 * errs[-6]:
            break
        C = jacobian_rows(dx, dp, faces)  # row r of J at its columns cols[r]
        diag = np.bincount(stored, weights=(C * C)[valid], minlength=size)
        diag = per_vertex_scaling(diag, n, k)  # the module docstring's figures say why per vertex
        floor = 1e-9 * float(diag.mean())
        f0 = norms[-1]

        def attempt(mu, X=X, P=P, g=g, C=C, diag=diag, floor=floor, f0=f0):
            dinv = 1.0 / (mu * diag + floor)
            # factored anew at every step: QDLDL at any size (design.cholesky docstring)
            solver.factor = factor_again(solver.factor, asm.matrix(C, dinv, ones), upper_csc=True,
                                         backend="qdldl")
            y = solver.factor.solve(g)
            s = -dinv * np.bincount(stored, weights=(C * y[:, None])[valid], minlength=size)
            Xn = X + s[:3 * n].reshape(n, 3)
            Pn = P + s[3 * n:].reshape(k, 2)
            gn, dxn, dpn, facesn = residual(Xn, Pn)
            fn = float(gn @ gn)
            if (ok0 & (signed_areas_2d(Pn, Fp) <= 0)).any():
                # the step flips a pattern face: it is refused, unless (shorten_flips) the longest of its halves,
                # quarters, ... that flips none lowers the residual (no new factorization; module docstring)
                fn = np.inf
                for frac in (0.5, 0.25, 0.125, 0.0625) if shorten_flips else ():
                    Pa = P + frac * s[3 * n:].reshape(k, 2)
                    if (ok0 & (signed_areas_2d(Pa, Fp) <= 0)).any():
                        continue
                    Xa = X + frac * s[:3 * n].reshape(n, 3)
                    ga, dxa, dpa, facesa = residual(Xa, Pa)
                    fa = float(ga @ ga)
                    if fa < f0:
                        Xn, Pn, gn, dxn, dpn, facesn, fn = Xa, Pa, ga, dxa, dpa, facesa, fa
                        s = frac * s
                    break
            if not fn < f0:
                return Trial(None, accepted=False)
            # Nielsen's update: the damping follows how well the linear model predicted the decrease
            predicted = f0 - float(((g + (C * s[cols]).sum(1)) ** 2).sum())
            return Trial((Xn, Pn, gn, dxn, dpn, facesn), accepted=True,
                         gain_ratio=(f0 - fn) / max(predicted, 1e-300))

        taken = damped_step(attempt, damping, max_tries=12, on_refused=lambda mu, it=it, err=err: report(
            f"step {it}: a step refused, damping raised to {mu:.1e} (largest edge error {err:.2e})"))
        if taken is None:
            log.info("joint isometry stalled at relative edge error %.3g", err)
            break
        Xn, Pn, gn, dxn, dpn, facesn = taken
        X, P, g, dx, dp, faces = Xn, Pn, gn, dxn, dpn, facesn
        err = rel(dx, dp)
        report(f"step {it}: largest edge error {err:.2e}", due=it % 5 == 0)
    return JointResult(X=X, P=P[glue], iterations=it, max_rel_error=err, converged=err <= 10 * tol)
