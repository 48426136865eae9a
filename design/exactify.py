"""Make a near-isometric (pattern, folded shape) pair exactly isometric, staying near the input surface.

The exactification of design.optimize (paper section 3, made foldable):

1. a continuation: lambda raised in doublings while flattening and folding in turn, the fold's targets sliding to
   the closest points of the input surface (Hausdorff measures distance to the surface, so vertices may slide
   along it);
2. the projection onto developable shapes (design.developable) and the exact layout of the result
   (design.layout);
3. the pattern and the fold moved together (design.joint_isometry), from the closer of the layout and the
   continuation's pair;
4. only for a pair still not within ``DesignParameters.isometry_accept_tol``, the fallbacks, in turn: the
   layout's fold (design.isometric_fold), the continuation's own flip-free pattern folded exactly, and the
   isometric flow from the flat pattern as the last resort. The better pair by isometry wins.

:class:`ExactMethod` names the step whose pair was kept, :class:`ExactifyResult` is the pair with its figures,
and :class:`SolveOptions` says which of the steps a caller wants (a cut round wants neither the flow nor, from an
exact design, the fallbacks) and how the joint finisher steps.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING, Callable

import numpy as np

from design.closest_point import ClosestPoint
from design.developable import project_developable
from design.flatten import Flattener
from design.fold import Folder
from design.isometric_fold import isometric_flow, isometric_fold
from design.joint_isometry import joint_isometry
from design.layout import align_2d, layout
from design.metrics import flipped_faces, isometry_error

if TYPE_CHECKING:  # design.optimize imports this module
    from design.optimize import DesignParameters

log = logging.getLogger(__name__)


class ExactMethod(Enum):
    """The step whose pair exactify kept; the value is the report's text (report.json ``iterations``)."""

    PROJECTION = "angle-sum projection"
    JOINT = "fold and pattern moved together"
    LAYOUT_FOLD = "projection, then fold to the layout"
    CONTINUATION_FOLD = "fold to the continuation's pattern"
    FLOW = "isometric flow from the flat pattern"  # exact, but often far from the input


@dataclass(frozen=True)
class SolveOptions:
    """What a solve of a (cut) mesh may do, and how (:func:`exactify`, design.resolve.Resolver.solve).

    Attributes
    ----------
    flow : bool
        The isometric flow as the last resort. A cut round leaves it out: its nearly flat pair, far from the
        input, would be undone anyway, and it is the slowest step.
    fallbacks : bool
        The fallbacks after the joint finisher (False: the caller has an exact design to go back to).
    screen : bool
        design.resolve only: when the inner loop's pattern overlaps, return that weak pair at once, unexactified.
    shorten_flips : bool
        The joint finisher shortens flipping steps from the start instead of refusing them, and is not run again
        with them (design.joint_isometry; cut rounds, which leave caps).
    glue : (n,) int array or None
        The pattern vertex of each vertex, for slits closed in the pattern and open in the fold (design.flatten).
    """

    flow: bool = True
    fallbacks: bool = True
    screen: bool = False
    shorten_flips: bool = False
    glue: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class ExactifyResult:
    """The pair exactify made, how, and what each step took.

    Attributes
    ----------
    P : (n, 2) float, the pattern;  X : (n, 3) float, the folded shape
    method : ExactMethod, the step whose pair was kept
    projection_iterations : int;  max_angle_defect_rad, initial_max_angle_defect_rad : float
        The angle-sum projection's steps and its largest angle defect after and before.
    joint_max_error : float
        The joint finisher's largest relative edge mismatch (the layout's, where it was not needed).
    fallbacks_skipped : bool
        The fallbacks were left out because an exact design was at hand (``exact_elsewhere``).
    continuation_s, projection_s, layout_s, finish_s, joint_s, fallback_s : float
        Seconds of each step (``finish_s``: the joint finisher and the fallbacks).
    """

    P: np.ndarray
    X: np.ndarray
    method: ExactMethod
    projection_iterations: int
    max_angle_defect_rad: float
    initial_max_angle_defect_rad: float
    continuation_s: float
    projection_s: float
    layout_s: float
    finish_s: float
    joint_s: float
    joint_max_error: float
    fallback_s: float
    fallbacks_skipped: bool

    def info(self) -> dict:
        """The report's form (report.json ``iterations.exact_final``, ``exact_M1``)."""
        return dict(method=self.method.value, projection_iterations=self.projection_iterations,
                    max_angle_defect_rad=self.max_angle_defect_rad,
                    initial_max_angle_defect_rad=self.initial_max_angle_defect_rad,
                    continuation_s=self.continuation_s, projection_s=self.projection_s, layout_s=self.layout_s,
                    finish_s=self.finish_s, joint_s=self.joint_s, joint_max_error=self.joint_max_error,
                    fallback_s=self.fallback_s, fallbacks_skipped=self.fallbacks_skipped)

    def foldable(self, F: np.ndarray, tol: float) -> bool:
        """Whether the pair is within ``tol`` and has no flipped pattern face."""
        return foldability_error(self.X, self.P, F) <= tol


def foldability_error(X: np.ndarray, P: np.ndarray, F: np.ndarray) -> float:
    """The largest relative edge mismatch of a pair, infinite when the pattern has a flipped face."""
    return np.inf if len(flipped_faces(P, F)) else isometry_error(X, P, F)[1]


class _FallbackGate:
    """Whether the fallbacks may still run: closed for good the first time ``exact_elsewhere()`` says True
    (asked before each fallback until then), or at once when the options allow no fallbacks."""

    def __init__(self, exact_elsewhere: Callable[[], bool] | None, fallbacks: bool):
        self.exact_elsewhere = exact_elsewhere if fallbacks else (lambda: True)
        self.open = True

    def closed(self, err: float) -> bool:
        if self.open and self.exact_elsewhere is not None and self.exact_elsewhere():
            self.open = False
            log.info("an exact design is at hand: no more fallbacks (largest edge error %.3g)", err)
        return not self.open


def exactify(P: np.ndarray, X: np.ndarray, F: np.ndarray, tree: ClosestPoint, params: DesignParameters,
             holes: list[np.ndarray] | None = None, progress=None, options: SolveOptions = SolveOptions(),
             exact_elsewhere: Callable[[], bool] | None = None) -> ExactifyResult:
    """Make the pair (P (n, 2), X (n, 3)) on faces F exactly isometric near the input (``tree``); see the
    module docstring.

    Parameters
    ----------
    holes : list of (k,) int arrays, optional
        The boundary loops of interior-cut holes, whose holonomy the projection closes
        (design.developable.HoleHolonomy).
    options : SolveOptions
        ``flow``, ``fallbacks``, ``shorten_flips`` and ``glue`` (the pattern returned keeps glued vertices
        together).
    exact_elsewhere : callable, optional
        True when the caller already has an exact design to fall back on; the fallbacks are skipped then. It is
        asked only when the joint finisher ends above ``isometry_accept_tol``, then again before each fallback
        until it says True (so an answer that comes true meanwhile stops the rest): design_surface gives the
        optimum's exactification the exactified M^(1), and M^(1)'s, in the forked child, the optimum's.
    """
    glue = options.glue
    t0 = time.perf_counter()
    # many small steps of lambda, each fold short, rather than a few long folds: the continuation follows a path,
    # and the stiff folds converge slowly (local/global steps crawl where panels only bend): ten doublings took the
    # exact designs closer to their inputs than three long folds of the same steps (benchmarks/results_design.md,
    # commit 5ba0543)
    flat = fold = None
    for lam in params.continuation_lams:
        flat = Flattener(X, F, glue, reuse=flat)
        P, _ = flat.run(P, params.flatten_iterations, params.step_rel_tol)
        target = tree.query(X)[1]
        fold = Folder(P, F, target, lam, reuse=fold)
        X, _ = fold.run(X, params.continuation_fold_iterations, params.step_rel_tol)
        if progress:
            progress("isometry", None, f"continuation lambda {lam:g}")
    t1 = time.perf_counter()
    proj = project_developable(X, F, holes=holes, tol_rad=params.projection_tol_rad,
                               max_iterations=params.projection_iterations, progress=progress, glue=glue)
    t2 = time.perf_counter()
    Pn = align_2d(layout(proj.X, F, flattener=Flattener(proj.X, F, glue, reuse=flat)), P)
    t3 = time.perf_counter()
    Xn, how = proj.X, ExactMethod.PROJECTION

    err = foldability_error(Xn, Pn, F)
    err_layout, P_layout = err, Pn
    log.info("layout of the projected shape: largest edge error %.3g", err)
    gate = _FallbackGate(exact_elsewhere, options.fallbacks)
    accept = params.isometry_accept_tol
    # both sides move (design.joint_isometry): from the closer of the layout and the continuation's pair. It
    # polishes a layout already within isometry_accept_tol too, and stops on its own where it stagnates below
    # joint_good_enough. It comes before any fold to the layout, which keeps the pattern and is much slower on
    # big meshes (benchmarks/results_design.md, commit 14cd062)
    if err > params.isometry_tol:
        start = (Xn, Pn) if err < foldability_error(X, P, F) else (X, P)

        def joint(shorten_flips):
            return joint_isometry(*start, F, tol=params.isometry_tol, max_iterations=params.joint_iterations,
                                  progress=progress, good_enough=params.joint_good_enough,
                                  shorten_flips=shorten_flips, glue=glue)

        jt = joint(options.shorten_flips)
        # the fallbacks are for a pair that must be made exact; with an exact design at hand they only compete
        # with it, and lose (on the uncut face they took most of the exactification and ended far above the
        # exact M^(1): benchmarks/results_design.md, commit 739bf81)
        if jt.max_rel_error > accept and not gate.closed(err) and not options.shorten_flips:
            # flipping steps shortened instead of refused: what a pair with caps needs, and only then
            # (design.joint_isometry docstring)
            if progress:
                progress("isometry", None, "fold and pattern together again, flipping steps shortened")
            jt2 = joint(True)
            jt = jt2 if jt2.max_rel_error < jt.max_rel_error else jt
        joint_error = jt.max_rel_error
        if jt.max_rel_error < err:
            Xn, Pn, how, err = jt.X, jt.P, ExactMethod.JOINT, foldability_error(jt.X, jt.P, F)
    else:
        joint_error = err
    t4 = time.perf_counter()
    # a fold keeps the pattern, so it can only take up a small mismatch: from a layout that is far off (a
    # stagnated projection on a big mesh leaves 0.8) its steps, the costliest of all here, lead nowhere
    if err > accept and params.isometry_tol < err_layout <= params.layout_fold_max_error and not gate.closed(err):
        if progress:
            progress("isometry", None, f"fallback: fold to the layout (largest edge error {err:.2e})")
        fin = isometric_fold(proj.X, P_layout, F, max_iterations=params.finish_iterations, progress=progress)
        fin_err = foldability_error(fin.X, P_layout, F)
        log.info("fold to the layout: %d steps, largest edge error %.3g", fin.iterations, fin_err)
        if fin_err < err:
            Xn, Pn, how, err = fin.X, P_layout, ExactMethod.LAYOUT_FOLD, fin_err
    if err > accept and not gate.closed(err):
        if progress:
            progress("isometry", None, f"fallback: fold to the continuation's pattern (largest edge error "
                                       f"{err:.2e})")
        alt = isometric_fold(X, P, F, max_iterations=params.finish_iterations, progress=progress)
        alt_err = foldability_error(alt.X, P, F)
        if alt_err < err:
            Xn, Pn, how, err = alt.X, P, ExactMethod.CONTINUATION_FOLD, alt_err
    # the last resort is exact but often far from the input: only for a pair that is not foldable yet
    if options.flow and err > accept and not gate.closed(err):
        if progress:
            progress("isometry", None, f"fallback: isometric flow from the flat pattern (largest edge error "
                                       f"{err:.2e})")
        flowed = isometric_flow(P, F, X, progress=progress)
        if flowed.max_rel_error < err:
            Xn, Pn, how = flowed.X, P, ExactMethod.FLOW
    end = time.perf_counter()
    return ExactifyResult(P=Pn, X=Xn, method=how, projection_iterations=proj.iterations,
                          max_angle_defect_rad=proj.max_defect_rad,
                          initial_max_angle_defect_rad=proj.initial_max_defect_rad, continuation_s=t1 - t0,
                          projection_s=t2 - t1, layout_s=t3 - t2, finish_s=end - t3, joint_s=t4 - t3,
                          joint_max_error=joint_error, fallback_s=end - t4, fallbacks_skipped=not gate.open)
