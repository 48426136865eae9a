"""Fold a given pattern exactly: the folded shape nearest a start whose every edge has the pattern's length.

The robust half of the exactification (design.exactify): where the folded shape is too far from developable for
the angle-sum projection (collapsed panels, spikes), the pattern is kept and the fold is made to match it.
Levenberg-Marquardt on g_e(X) = |x_i - x_j|^2 / L_e^2 - 1 over all edges, in vertex space:

    (G^T G + mu W) dX = -G^T g

G is the (E, 3n) Jacobian; G^T G has the one-ring pattern of a vector Laplacian, is assembled by
design.cholesky.UpperBlockAssembly and factored by design.cholesky. A solution always exists (the flat pattern
itself), so the iteration cannot be asked the impossible; mu W keeps the out-of-plane directions of nearly flat
regions, where the edge lengths say nothing to first order, damped.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np

from design.cholesky import SparseCholesky, UpperBlockAssembly, factor_again
from design.damping import StepDamping, Trial, damped_step
from design.frames import vertex_areas
from design.throttle import Throttled
from design.topology import topology

log = logging.getLogger(__name__)

_clock = time.perf_counter  # the progress lines' clock (tests give their own)
# the isometric flow gives up after this many failed restores in a row (isometric_flow)
GIVE_UP_AFTER = 3


@dataclass(frozen=True)
class IsometricFoldResult:
    X: np.ndarray
    iterations: int
    max_rel_error: float   # largest | |x_i - x_j| / L_e - 1 |
    converged: bool


def _residual(X, E, L2):
    d = X[E[:, 0]] - X[E[:, 1]]
    return (d * d).sum(1) / L2 - 1.0, d


class _EdgeSystem:
    """What depends only on the pattern: edges, target squared lengths, vertex weights, the assembly pattern.

    Built once per pattern; :func:`isometric_flow` restores edge lengths dozens of times against one pattern.
    """

    def __init__(self, P: np.ndarray, F: np.ndarray):
        n = len(P)
        self.n = n
        self.E = topology(F, n).E
        P3 = np.column_stack([np.asarray(P)[:, :2], np.zeros(n)])
        self.L2 = ((P3[self.E[:, 0]] - P3[self.E[:, 1]]) ** 2).sum(1)
        w = vertex_areas(P3, F)
        self.Wd = np.repeat(w / w.mean(), 3)
        i, j = 3 * self.E[:, 0][:, None], 3 * self.E[:, 1][:, None]
        # row e of G: c_e at vertex i's three coordinates, -c_e at vertex j's
        self.asm = UpperBlockAssembly(np.hstack([i + np.arange(3), j + np.arange(3)]), 3 * n)
        self.factor: SparseCholesky | None = None  # one symbolic analysis for every step against this pattern


def isometric_fold(X0: np.ndarray, P: np.ndarray, F: np.ndarray, tol: float = 1e-10, max_iterations: int = 200,
                   progress=None, system: _EdgeSystem | None = None, report_every: int = 5) -> IsometricFoldResult:
    """Nearest shape to X0 (by damped Gauss-Newton steps) whose edges have the lengths of pattern P (n, 2).

    Stops when the largest relative edge error is below ``tol``, or when it has not improved by 10 % over eight
    steps (a local minimum: see :func:`isometric_flow`). ``system`` reuses the pattern's edge set-up. Progress:
    every ``report_every``-th step (0: none), and whenever design.throttle.REPORT_EVERY_S has passed without a
    line (a refused try included).
    """
    sysm = system or _EdgeSystem(P, F)
    n, E, L2, Wd, asm = sysm.n, sysm.E, sysm.L2, sysm.Wd, sysm.asm
    X = np.asarray(X0, dtype=np.float64).copy()
    g, d = _residual(X, E, L2)
    # Levenberg-Marquardt: the damping is divided by 5 after a step that lowers the residual, multiplied by 10
    # after one that does not
    damping = StepDamping(mu=1e-3, shrink=5.0, grow=10.0)
    i0, j0 = E[:, 0], E[:, 1]
    rel = lambda g_: float(np.abs(np.sqrt(np.maximum(g_ + 1.0, 0.0)) - 1.0).max())  # noqa: E731
    history = []
    report = Throttled(progress, "isometry", clock=lambda: _clock())
    it = 0
    for it in range(1, max_iterations + 1):
        err = rel(g)
        if err <= tol:
            it -= 1
            break
        history.append(err)
        if len(history) > 8 and min(history[-8:]) > 0.9 * min(history[:-8]):
            break
        c = 2.0 * d / L2[:, None]  # row e of G: c at vertex i, -c at vertex j
        C = np.hstack([c, -c])
        grad = np.zeros((n, 3))
        np.add.at(grad, i0, c * g[:, None])
        np.add.at(grad, j0, -c * g[:, None])
        grad = grad.ravel()
        f0 = float(g @ g)
        scale = 2.0 * float((c * c).sum()) / (3 * n)  # the mean diagonal of G^T G

        def attempt(mu, X=X, C=C, grad=grad, scale=scale, f0=f0):
            H = asm.matrix(C, mu * scale * Wd)
            sysm.factor = factor_again(sysm.factor, H, upper_csc=True)
            Xn = X + sysm.factor.solve(-grad).reshape(n, 3)
            gn, dn = _residual(Xn, E, L2)
            return Trial((Xn, gn, dn), accepted=float(gn @ gn) < f0)

        taken = damped_step(attempt, damping, max_tries=16, on_refused=lambda mu, it=it, err=err: report(
            f"fold to the pattern, step {it}: a step refused, damping raised to {mu:.1e} (largest edge error "
            f"{err:.2e})"))
        if taken is None:
            log.info("isometric fold stalled at relative edge error %.3g", err)
            break
        Xn, gn, dn = taken
        X, g, d = Xn, gn, dn
        if progress:
            report(f"fold to the pattern, step {it}: largest edge error {rel(g):.2e}",
                   due=bool(report_every) and it % report_every == 0)
    err = rel(g)
    return IsometricFoldResult(X=X, iterations=it, max_rel_error=err, converged=err <= 10 * tol)


def isometric_flow(P: np.ndarray, F: np.ndarray, X_goal: np.ndarray, steps: int = 30, alpha: float = 0.3,
                   tol: float = 1e-10, step_tol: float = 1e-7, progress=None,
                   alpha_start: float = 0.05, give_up_after: int = GIVE_UP_AFTER) -> IsometricFoldResult:
    """Fold the flat pattern toward X_goal while staying isometric at every step.

    Starts from the pattern itself (exactly isometric), then repeats: move a fraction ``alpha`` of the way toward
    X_goal, and restore the edge lengths by :func:`isometric_fold` from that nearby point. A restore that fails
    halves the fraction, one that succeeds lets it grow again (by 1.5, up to the ``alpha`` given): without the
    growth a flow that had to start small stayed small and ended close to flat. It starts at ``alpha_start``:
    from the flat sheet long steps nearly always fail, and each failed restore costs its full iteration budget.
    Every restore starts close to the constraint set, so it cannot be asked to leap across infeasible shapes;
    the flow ends at an isometric shape that approaches X_goal as far as the pattern allows. The fallback when
    folding X_goal's neighbourhood directly stalls in a local minimum.

    It gives up when ``give_up_after`` restores in a row have failed (or the fraction falls below 1e-3): its step
    is then an eighth of the last one that worked (of ``alpha_start`` from the flat sheet), a flow whose steps
    shrink so does not get closer to X_goal, and on a big mesh each further failed restore costs its whole
    budget (on a 110k-face bust the fallback that ended in the flat sheet ran 87 s: issue 23). Every try reports
    progress: a step taken at once; a refused one, and the restores' own steps, whenever
    design.throttle.REPORT_EVERY_S has passed without a line.
    """
    n = len(P)
    alpha_max, alpha = alpha, min(alpha_start, alpha)
    P3 = np.column_stack([np.asarray(P)[:, :2], np.zeros(n)])
    goal = np.asarray(X_goal, dtype=np.float64)
    # start from the pattern rigidly aligned to the goal, lifted a little along the goal's offset so the flat,
    # singular configuration is left on the goal's side
    c0, cg = P3.mean(0), goal.mean(0)
    H = (P3 - c0).T @ (goal - cg)
    U, _, Vt = np.linalg.svd(H)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
    X = (P3 - c0) @ (Vt.T @ D @ U.T).T + cg
    res = IsometricFoldResult(X=X, iterations=0, max_rel_error=0.0, converged=True)
    system = _EdgeSystem(P, F)
    report = Throttled(progress, "isometry", clock=lambda: _clock())
    refused = 0
    for k in range(1, steps + 1):
        proposal = X + alpha * (goal - X)
        # the steps on the way need only stay near the constraint set; the last restore below reaches tol
        r = isometric_fold(proposal, P, F, tol=max(tol, step_tol), max_iterations=25, system=system,
                           progress=_prefixed(progress, report, f"isometric flow step {k}: restoring, "),
                           report_every=0)
        if r.max_rel_error > 1e-6 and r.max_rel_error > res.max_rel_error:
            alpha *= 0.5  # too long a step: restore from closer
            refused += 1
            if refused >= give_up_after or alpha < 1e-3:
                log.info("isometric flow gives up after %d failed restores in a row (step fraction %.2g)",
                         refused, alpha)
                report(f"isometric flow step {k}: {refused} restores in a row failed; it cannot get closer, "
                       f"it stops", due=True)
                break
            report(f"isometric flow step {k}: restore failed (edge error {r.max_rel_error:.1e}), step fraction "
                   f"halved to {alpha:.3g}")
            continue
        X, res, refused = r.X, r, 0
        alpha = min(1.5 * alpha, alpha_max)  # a step that restores well: try a longer one next
        report(f"isometric flow step {k}: edge error {r.max_rel_error:.1e}", due=True, fraction=k / steps)
    final = isometric_fold(X, P, F, tol=tol, max_iterations=40, system=system,
                           progress=_prefixed(progress, report, "isometric flow, last restore: "), report_every=0)
    return final if final.max_rel_error <= res.max_rel_error or res.iterations == 0 else res


def _prefixed(progress, report: Throttled, prefix: str):
    """A progress callback that passes its lines on through ``report`` (throttled), after ``prefix``; None
    without ``progress``."""
    if not progress:
        return None
    return lambda stage, fraction, detail: report(prefix + detail)
