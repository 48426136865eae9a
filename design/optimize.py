"""Shape optimization (paper section 3): the iterated flatten/fold inner loop, made truly foldable.

1. D0: LSCM, then elastic flattening of the input.
2. The paper's inner loop: fold D toward the input (E_apx + lambda E_rgd), flatten the folded shape again, until
   neither E_apx nor E_rgd drops (its stopping rule). This weak form leaves edge mismatches of several percent.
3. Exactification (design.exactify): the pattern and the folded shape are made the same triangles.

M^(1), "one flatten/fold step", is reported twice: as the weak form's fold of D0 (the paper's Table 2 reference,
not foldable) and as that step made exact (the honest "before optimization": what the rigid panels of a plain
flattening really fold into). The final result is the better (by :func:`design_rank`) of the exactified M^(1) and
the exactified optimum, so it is never worse than one step. The two are made exact side by side
(design.background), and each stops its fallbacks once the other is exact; so when the optimum is exact first,
M^(1) may be left short of exact (``iterations.exact_M1.fallbacks_skipped``), a reference figure only.
"""

from __future__ import annotations

import logging
import multiprocessing
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from design.background import Background
from design.closest_point import ClosestPoint
from design.exactify import ExactifyResult, ExactMethod, exactify
from design.flatten import Flattener
from design.fold import Folder
from design.fold_angles import Hinges, fold_angles
from design.lscm import lscm
from design.mesh import Mesh
from design.pair_metrics import PairMetrics, pair_metrics
from design.threads import one_blas_thread

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class DesignParameters:
    """Solver parameters (all dimensionless)."""

    lam: float = 10.0                       # the paper's lambda (equation 7), in the scale-free form of design.fold
    max_inner_iterations: int = 20          # flatten/fold rounds of the paper's inner loop at most
    flatten_iterations: int = 100           # local/global iterations per flattening, at most
    fold_iterations: int = 100              # local/global iterations of the first fold (M^(1)), at most
    # ... of each later round's fold, at most: a round's fold starts from the last and needs few steps, but some
    # crawl (mediapipe: rounds 4 and 5 used all 100); with 30 the designs of every open mesh moved by 0.05 % of
    # the diagonal or less and the mountain's fab design (35k faces) took 36 s instead of 52 (commit 1f1eef8,
    # 2026-12-15)
    round_fold_iterations: int = 30
    step_rel_tol: float = 1e-6              # stop a flattening or fold when its energy drops less than this
    # the continuation (exactify): lambda doubled from 20 to 10240, a short fold at each (see exactify)
    continuation_lams: tuple = tuple(20.0 * 2.0 ** k for k in range(10))
    continuation_fold_iterations: int = 30  # local/global iterations per fold of the continuation, at most
    projection_iterations: int = 40
    projection_tol_rad: float = 1e-10
    finish_iterations: int = 60             # edge-length fold steps at most
    isometry_tol: float = 1e-9              # finish when the largest relative edge mismatch is below this
    joint_iterations: int = 80              # steps of the fold-and-pattern finisher (design.joint_isometry)
    joint_good_enough: float = 2.5e-4       # ... which stops below this largest edge mismatch once it stagnates
    isometry_accept_tol: float = 1e-3       # the largest edge mismatch a foldable design may have (the spec's)
    layout_fold_max_error: float = 0.2      # fold to the projection's layout only from a mismatch below this
    stop_rel_drop: float = 1e-3             # the paper's stopping rule, with a relative threshold
    hausdorff_samples: int = 20000

    def as_dict(self) -> dict:
        d = asdict(self)
        d["continuation_lams"] = list(self.continuation_lams)
        return d


@dataclass
class Design:
    """A design: the pattern P (n, 2) and folded shape X (n, 3) share faces F; vertex_source maps to the input.

    ``figures`` holds the pairs' figures by name (``"M1"``, ``"M1_weak"``, ``"final"``); ``metrics`` is their
    report.json form. ``iterations``, ``timings``, ``cuts`` and ``stages`` are report.json sections as they are
    written (docs/bundle-format.md).
    """

    input: Mesh
    P: np.ndarray
    X: np.ndarray
    F: np.ndarray
    vertex_source: np.ndarray
    hinges: Hinges
    figures: dict[str, PairMetrics] = field(default_factory=dict)
    iterations: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)
    parameters: DesignParameters = field(default_factory=DesignParameters)
    cuts: list = field(default_factory=list)
    stages: list = field(default_factory=list)
    shapes: dict = field(default_factory=dict)   # other folded shapes by name, as (X, F): "M1"
    patterns: dict = field(default_factory=dict)  # the patterns of other exact pairs by name, as (P, F): "M1"
    cut_parameters: dict = field(default_factory=dict)  # design.kirigami.CutParameters of a cut design
    final_method: ExactMethod | None = None  # how the final pair was made exact

    @property
    def metrics(self) -> dict[str, dict]:
        """The figures as report.json carries them (``PairMetrics.as_dict`` of each)."""
        return {name: m.as_dict() for name, m in self.figures.items()}


def inner_loop(V0: np.ndarray, F: np.ndarray, target: np.ndarray, P0: np.ndarray, params: DesignParameters,
               progress=None, on_first=None, glue=None, stop=None):
    """The paper's iterated flatten/fold from pattern P0: returns (first fold, best fold, best pattern, rounds).

    ``on_first(X)``, if given, is called with the first fold (M^(1)) as soon as it exists. ``glue``: the pattern
    vertex of each vertex, for slits closed in the pattern (design.flatten). ``stop(P)``, if given, is asked
    about each round's new pattern; when it says True the loop ends there, returning the fold that pattern
    flattens and the pattern itself (a cut round's overlap screen: design.kirigami).
    """
    P = P0
    fold = Folder(P, F, target, params.lam)
    X, _ = fold.run(V0, params.fold_iterations, params.step_rel_tol)
    first = X.copy()
    if on_first is not None:
        on_first(first)
    best = (fold.energies(X), X, P)
    rounds = 1
    flat = None
    for rounds in range(2, params.max_inner_iterations + 1):
        # each build takes over the last one's factorization (design.cholesky.take_over): the same faces
        flat = Flattener(X, F, glue, reuse=flat)
        P, _ = flat.run(P, params.flatten_iterations, params.step_rel_tol)
        if stop is not None and stop(P):
            return first, X, P, rounds
        fold = Folder(P, F, target, params.lam, reuse=fold)
        Xn, _ = fold.run(X, params.round_fold_iterations, params.step_rel_tol)
        ea, er = fold.energies(Xn)
        if progress:
            progress("shape optimization", rounds / params.max_inner_iterations, f"round {rounds}: E_apx {ea:.4g} "
                     f"E_rgd {er:.4g}")
        (ba, br), _, _ = best
        drop = params.stop_rel_drop
        if not (ea < ba * (1 - drop) or er < br * (1 - drop)):  # the paper's rule: stop when neither drops
            if ea + params.lam * er < ba + params.lam * br:
                best = ((ea, er), Xn, P)
            break
        best = ((ea, er), Xn, P)
        X = Xn
    return first, best[1], best[2], rounds


def design_rank(m: PairMetrics, params: DesignParameters) -> tuple:
    """Sort key of a design by its figures, best first: a foldable design (within isometry_accept_tol, no
    flipped face) before any other, whatever their distances; then the closer to isometric; then the closer to
    the input by Hausdorff mean."""
    foldable = m.foldable(params.isometry_accept_tol)
    return (not foldable, 0.0 if foldable else m.iso_rel_max, m.hausdorff_mean)


def _timed_exactify(*args, **kwargs) -> tuple[ExactifyResult, float]:
    t = time.perf_counter()
    out = exactify(*args, **kwargs)
    return out, time.perf_counter() - t


def design_surface(mesh: Mesh, params: DesignParameters = DesignParameters(), progress=None) -> Design:
    """Optimize ``mesh`` into a truly foldable (pattern, folded shape) pair; see the module docstring."""
    with one_blas_thread():  # design.threads: the forked child is the parallelism
        return _design_surface(mesh, params, progress)


def _design_surface(mesh: Mesh, params: DesignParameters, progress) -> Design:
    V, F = mesh.V, mesh.F
    source = np.arange(len(V))
    timings = {}
    t_start = t = time.perf_counter()
    tree = ClosestPoint(V, F)
    if progress:
        progress("flattening", 0.0, "LSCM")
    P0 = lscm(V, F)
    P0, flat_its = Flattener(V, F).run(P0, params.flatten_iterations)
    timings["flatten_s"] = time.perf_counter() - t

    # M^(1) is made exact in a forked child (design.background) while the inner loop and the final
    # exactification run here; the child shows no progress, but waiting for it does (every few seconds), and
    # where it runs here (serial) its lines are shown, marked M(1). Each side's fallbacks stop once the other side
    # is exact (exactify's exact_elsewhere): here by waiting for the child's result, there by this flag in shared
    # memory, which the child sees as soon as the optimum is exact (without it, a run on sub_mountain_loop1 at
    # 50k faces waited 391 s for M^(1)'s fallbacks after the optimum was exact: commit 84e7463)
    optimum_exact = multiprocessing.RawValue("b", 0)
    m1_job = []

    def m1_progress(stage, fraction, detail):  # M^(1)'s exactification where it runs here (serial)
        progress(stage, fraction, f"M(1): {detail}")

    def waiting(seconds):  # ... and where it runs beside: the optimum waits for it
        progress("isometry", None, f"waiting for M(1)'s exact design, made beside ({seconds:.0f} s)")

    def m1_result():
        return m1_job[0].result(on_wait=waiting if progress else None)

    t = time.perf_counter()
    try:
        M1_weak, X_best, P_best, rounds = inner_loop(
            V, F, V, P0, params, progress,
            on_first=lambda X1w: m1_job.append(Background(
                _timed_exactify, P0, X1w, F, tree, params, exact_elsewhere=lambda: bool(optimum_exact.value),
                in_caller=dict(progress=m1_progress if progress else None))))
        timings["inner_loop_s"] = time.perf_counter() - t
        t = time.perf_counter()
        # where the optimum's joint finisher fails, M^(1)'s exact design (waited for then: it is needed anyway)
        # makes the optimum's fallbacks moot
        accept = params.isometry_accept_tol
        final = exactify(P_best, X_best, F, tree, params, progress=progress,
                         exact_elsewhere=lambda: m1_result()[0].foldable(F, accept))
        optimum_exact.value = int(final.foldable(F, accept))
        timings["exact_final_s"] = time.perf_counter() - t
        t = time.perf_counter()
        one_step, timings["exact_M1_s"] = m1_result()
        timings["exact_M1_wait_s"] = time.perf_counter() - t
    except BaseException:
        for job in m1_job:
            job.cancel()
        raise
    iterations_extra = {"exact_M1_in_background": m1_job[0].forked}
    # wall clock until the designs exist (measuring excluded), M^(1)'s exactification counted only where this
    # process waited for it
    timings["solver_s"] = time.perf_counter() - t_start

    t = time.perf_counter()
    if progress:
        progress("measuring", None, "M(1): Hausdorff, isometry, overlap")
    m1 = pair_metrics(one_step.P, one_step.X, F, mesh, source, tree, params.hausdorff_samples)
    if progress:
        progress("measuring", None, "the optimum: Hausdorff, isometry, overlap")
    mf = pair_metrics(final.P, final.X, F, mesh, source, tree, params.hausdorff_samples)
    weak = pair_metrics(P0, M1_weak, F, mesh, source, tree, params.hausdorff_samples, overlaps=False)
    chose, kept = "optimized", final
    if design_rank(m1, params) < design_rank(mf, params):
        mf, chose, kept = m1, "one step", one_step
    timings["metrics_s"] = time.perf_counter() - t
    iterations = dict(flatten_initial=flat_its, inner_rounds=rounds, final_from=chose,
                      exact_M1=one_step.info(), exact_final=kept.info(), **iterations_extra)
    return Design(input=mesh, P=kept.P, X=kept.X, F=F.copy(), vertex_source=source,
                  hinges=fold_angles(kept.X, F), figures={"M1": m1, "M1_weak": weak, "final": mf},
                  iterations=iterations, timings=timings, parameters=params,
                  shapes={"M1": (one_step.X, F.copy())}, patterns={"M1": (one_step.P, F.copy())},
                  final_method=kept.method)
