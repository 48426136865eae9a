"""Shape optimization (paper section 3): the iterated flatten/fold inner loop, made truly foldable.

1. D0: LSCM, then elastic flattening of the input.
2. The paper's inner loop: fold D toward the input (E_apx + lambda E_rgd), flatten the folded shape again, until
   neither E_apx nor E_rgd drops (its stopping rule). This weak form leaves edge mismatches of several percent.
3. Exactification: a continuation that raises lambda while flattening and folding in turn, with the targets
   sliding to the closest points of the input surface (Hausdorff measures distance to the surface, so vertices may
   slide along it), then the projection onto developable shapes (design.developable) and the exact layout
   (design.layout). The pattern and the folded shape are then the same triangles.

M^(1), "one flatten/fold step", is reported twice: as the weak form's fold of D0 (the paper's Table 2 reference,
not foldable) and as that step made exact (the honest "before optimization": what the rigid panels of a plain
flattening really fold into). The final result is the better (by Hausdorff mean) of the exactified M^(1) and
the exactified optimum, so it is never worse than one step. The two are made exact side by side, and each stops
its fallbacks once the other is exact; so when the optimum is exact first, M^(1) may be left short of exact
(``iterations.exact_M1.fallbacks_skipped``), a reference figure only.
"""

from __future__ import annotations

import logging
import multiprocessing
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from design.background import Background
from design.closest_point import ClosestPoint
from design.developable import project_developable
from design.flatten import Flattener
from design.fold import Folder
from design.fold_angles import Hinges, fold_angles
from design.isometric_fold import isometric_flow, isometric_fold
from design.joint_isometry import joint_isometry
from design.hausdorff import hausdorff
from design.layout import align_2d, layout
from design.lscm import lscm
from design.mesh import Mesh
from design.metrics import e_apx, e_flt, e_iso, e_rgd, flipped_faces, isometry_error
from design.overlap import pattern_overlaps
from design.threads import one_blas_thread
from design.topology import topology

log = logging.getLogger(__name__)

# exactify's last resort: exact, but often far from the input
FLOW_METHOD = "isometric flow from the flat pattern"
JOINT_METHOD = "fold and pattern moved together"


@dataclass(frozen=True)
class DesignParameters:
    """Solver parameters (all dimensionless)."""

    lam: float = 10.0                       # the paper's lambda (equation 7), in the scale-free form of design.fold
    max_inner_iterations: int = 20          # flatten/fold rounds of the paper's inner loop at most
    flatten_iterations: int = 100           # local/global iterations per flattening, at most
    fold_iterations: int = 100              # local/global iterations of the first fold (M^(1)), at most
    # ... of each later round's fold, at most: a round's fold starts from the last and needs few steps, but some
    # crawl (mediapipe: rounds 4 and 5 used all 100); with 30, measured by check_design on every open mesh, the
    # saddle went from 0.726 to 0.677 % and the others moved by 0.006 % or less, the saddle's inner loop
    # 0.23 -> 0.15 s, the mountain's fab design (35k faces) 52 -> 36 s wall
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
    joint_shorten_flips: bool = False       # True: shortened flipping steps at once (cut rounds), not as a retry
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
    """A design: the pattern P (n, 2) and folded shape X (n, 3) share faces F; vertex_source maps to the input."""

    input: Mesh
    P: np.ndarray
    X: np.ndarray
    F: np.ndarray
    vertex_source: np.ndarray
    hinges: Hinges
    metrics: dict = field(default_factory=dict)
    iterations: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)
    parameters: DesignParameters = field(default_factory=DesignParameters)
    cuts: list = field(default_factory=list)
    stages: list = field(default_factory=list)
    shapes: dict = field(default_factory=dict)   # other folded shapes by name, as (X, F): "M1"
    cut_parameters: dict = field(default_factory=dict)  # design.kirigami.CutParameters of a cut design


def pair_metrics(P, X, F, mesh: Mesh, source, tree: ClosestPoint, samples: int, overlaps: bool = True,
                 overlap=None) -> dict:
    """Every figure of a (pattern, folded) pair against the input mesh. ``overlap``: the pattern's
    design.overlap.Overlap when already computed."""
    topo = topology(F, len(X))
    iso_mean, iso_max = isometry_error(X, P, F, topo)
    h = hausdorff(X, F, mesh.V, mesh.F, samples=samples, tree_b=tree)
    out = dict(h.as_dict(), iso_rel_mean=iso_mean, iso_rel_max=iso_max, E_flt=e_flt(X, F, topo),
               E_iso=e_iso(X, P, F, topo),
               E_rgd=e_rgd(P, X, F), E_apx=e_apx(X, mesh.V[source]), flipped_faces=int(len(flipped_faces(P, F))))
    if overlaps:
        ov = overlap if overlap is not None else pattern_overlaps(P, F)
        out.update(overlap_area=ov.area, overlap_ratio=ov.ratio, overlapping_face_pairs=ov.pairs.tolist())
    return out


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


def foldability_error(X: np.ndarray, P: np.ndarray, F: np.ndarray) -> float:
    """The largest relative edge mismatch of a pair, infinite when the pattern has a flipped face."""
    return np.inf if len(flipped_faces(P, F)) else isometry_error(X, P, F)[1]


def exactify(P: np.ndarray, X: np.ndarray, F: np.ndarray, tree: ClosestPoint, params: DesignParameters,
             holes=None, progress=None, flow: bool = True, exact_elsewhere=None, glue=None
             ) -> tuple[np.ndarray, np.ndarray, dict]:
    """Make a near-isometric (pattern, folded) pair exactly isometric, staying near the input surface.

    Continuation (lambda raised, targets sliding on the input), then the angle-sum projection and exact layout;
    the pattern and the fold, moved together (design.joint_isometry), finish from where the projection stops.
    Only for a pair still not within ``isometry_accept_tol`` come the fallbacks: the layout's fold
    (design.isometric_fold), the continuation's own flip-free pattern folded exactly, and the isometric flow as
    the last resort. The better pair by isometry wins.
    ``holes``: the boundary loops of interior-cut holes, whose holonomy the projection closes
    (design.developable.HoleHolonomy). ``flow=False`` leaves the last resort out (a cut round: the flow's nearly
    flat pair would be undone anyway, and it is the slowest step). ``exact_elsewhere``: True when the caller
    already has an exact design to fall back on; the fallbacks are skipped then. It is asked only when the joint
    finisher ends above ``isometry_accept_tol``, then again before each fallback until it says True (so an
    answer that comes true meanwhile stops the rest): design_surface gives the optimum's exactification the
    exactified M^(1), and M^(1)'s, in the forked child, the optimum's. ``glue``: the pattern vertex of each
    vertex, for slits closed in the pattern and open in the fold (design.flatten); the pattern returned keeps
    glued vertices together.
    """
    t0 = time.perf_counter()
    # many small steps of lambda, each fold short, rather than a few long folds: the continuation follows a path,
    # and the stiff folds converge slowly (local/global steps crawl where panels only bend). With lambda 100,
    # 1000, 10000 and up to 100 steps each, every fold used all 100; ten doublings from 20 with 30 steps each (the
    # same 300 steps) took the exact designs' Hausdorff mean from 0.309 to 0.178 % (petal strip), 0.818 to
    # 0.732 % (saddle), 1.196 to 1.055 % (cone), 0.503 to 0.493 % (cap), 0.681 to 0.666 % (mediapipe face)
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
    Xn, Pn, how = proj.X, Pn, "angle-sum projection"

    err = foldability_error(Xn, Pn, F)
    err_layout, P_layout = err, Pn
    log.info("layout of the projected shape: largest edge error %.3g", err)
    # both sides move (design.joint_isometry): from the closer of the layout and the continuation's pair. It
    # polishes a layout already within isometry_accept_tol too, and stops on its own where it stagnates below
    # joint_good_enough. It used to come after a fold to the layout, which keeps the pattern: on
    # sub_mountain_loop1 simplified to 25k faces that fold took 39 and 51 steps (35 and 54 s), the joint
    # finisher 18 and 40 steps (8 and 20 s) from the same layouts
    fallbacks = True

    def exact_at_hand() -> bool:  # asked before each fallback until it says True (see the docstring)
        nonlocal fallbacks
        if fallbacks and exact_elsewhere is not None and exact_elsewhere():
            fallbacks = False
            log.info("an exact design is at hand: no more fallbacks (largest edge error %.3g)", err)
        return not fallbacks

    if err > params.isometry_tol:
        start = (Xn, Pn) if err < foldability_error(X, P, F) else (X, P)

        def joint(shorten_flips):
            return joint_isometry(*start, F, tol=params.isometry_tol, max_iterations=params.joint_iterations,
                                  progress=progress, good_enough=params.joint_good_enough,
                                  shorten_flips=shorten_flips, glue=glue)

        jt = joint(params.joint_shorten_flips)
        # the fallbacks are for a pair that must be made exact; with an exact design at hand they only compete
        # with it, and lose: on the uncut face (34k faces) they took 120 of the optimum's 151 s of
        # exactification and ended at 3e-2, while M^(1) was exact at 6.5e-4
        if jt.max_rel_error > params.isometry_accept_tol and not exact_at_hand() and not params.joint_shorten_flips:
            # flipping steps shortened instead of refused: what a pair with caps needs, and only then
            # (design.joint_isometry docstring)
            jt2 = joint(True)
            jt = jt2 if jt2.max_rel_error < jt.max_rel_error else jt
        joint_error = jt.max_rel_error
        if jt.max_rel_error < err:
            Xn, Pn, how, err = jt.X, jt.P, JOINT_METHOD, foldability_error(jt.X, jt.P, F)
    else:
        joint_error = err
    t4 = time.perf_counter()
    # a fold keeps the pattern, so it can only take up a small mismatch: from a layout that is far off (a
    # stagnated projection on a big mesh leaves 0.8) its steps, the costliest of all here, lead nowhere
    if err > params.isometry_accept_tol and params.isometry_tol < err_layout <= params.layout_fold_max_error \
            and not exact_at_hand():
        fin = isometric_fold(proj.X, P_layout, F, max_iterations=params.finish_iterations, progress=progress)
        fin_err = foldability_error(fin.X, P_layout, F)
        log.info("fold to the layout: %d steps, largest edge error %.3g", fin.iterations, fin_err)
        if fin_err < err:
            Xn, Pn, how, err = fin.X, P_layout, "projection, then fold to the layout", fin_err
    if err > params.isometry_accept_tol and not exact_at_hand():
        alt = isometric_fold(X, P, F, max_iterations=params.finish_iterations, progress=progress)
        alt_err = foldability_error(alt.X, P, F)
        if alt_err < err:
            Xn, Pn, how, err = alt.X, P, "fold to the continuation's pattern", alt_err
    # the last resort is exact but often far from the input: only for a pair that is not foldable yet
    if flow and err > params.isometry_accept_tol and not exact_at_hand():
        flowed = isometric_flow(P, F, X, progress=progress)
        if flowed.max_rel_error < err:
            Xn, Pn, how = flowed.X, P, FLOW_METHOD
    info = dict(method=how, projection_iterations=proj.iterations, max_angle_defect_rad=proj.max_defect_rad,
                initial_max_angle_defect_rad=proj.initial_max_defect_rad, continuation_s=t1 - t0,
                projection_s=t2 - t1, layout_s=t3 - t2, finish_s=time.perf_counter() - t3, joint_s=t4 - t3,
                joint_max_error=joint_error, fallback_s=time.perf_counter() - t4, fallbacks_skipped=not fallbacks)
    return Pn, Xn, info


def design_rank(m: dict, params: DesignParameters) -> tuple:
    """Sort key of a design by its pair_metrics, best first: a foldable design (within isometry_accept_tol, no
    flipped face) before any other, whatever their distances; then the closer to isometric; then the closer to
    the input by Hausdorff mean."""
    foldable = m["iso_rel_max"] <= params.isometry_accept_tol and not m["flipped_faces"]
    return (not foldable, 0.0 if foldable else m["iso_rel_max"], m["hausdorff_mean"])


def _exact(exactified, F, params: DesignParameters) -> bool:
    """Whether exactify's (P, X, info) is a foldable design: within isometry_accept_tol, no flipped face."""
    P, X, _ = exactified
    return foldability_error(X, P, F) <= params.isometry_accept_tol


def _timed_exactify(*args, **kwargs):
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
    # exactification run here; its progress is not shown. Each side's fallbacks stop once the other side is
    # exact (exactify's exact_elsewhere): here by waiting for the child's result, there by this flag in shared
    # memory, which the child sees as soon as the optimum is exact. On sub_mountain_loop1 at 50k faces the
    # optimum was exact after 49 s while M^(1)'s fallbacks ran on to the isometric flow, 437 s in all, and the
    # run waited 391 s for them
    optimum_exact = multiprocessing.RawValue("b", 0)
    m1_job = []
    t = time.perf_counter()
    try:
        M1_weak, X_best, P_best, rounds = inner_loop(
            V, F, V, P0, params, progress,
            on_first=lambda X1w: m1_job.append(Background(_timed_exactify, P0, X1w, F, tree, params,
                                                          exact_elsewhere=lambda: bool(optimum_exact.value))))
        timings["inner_loop_s"] = time.perf_counter() - t
        t = time.perf_counter()
        # where the optimum's joint finisher fails, M^(1)'s exact design (waited for then: it is needed anyway)
        # makes the optimum's fallbacks moot
        Pf, Xf, infof = exactify(P_best, X_best, F, tree, params, progress=progress,
                                 exact_elsewhere=lambda: _exact(m1_job[0].result()[0], F, params))
        optimum_exact.value = int(_exact((Pf, Xf, infof), F, params))
        timings["exact_final_s"] = time.perf_counter() - t
        t = time.perf_counter()
        (P1, X1, info1), timings["exact_M1_s"] = m1_job[0].result()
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
        progress("measuring", None, "Hausdorff, isometry, overlap")
    m1 = pair_metrics(P1, X1, F, mesh, source, tree, params.hausdorff_samples)
    mf = pair_metrics(Pf, Xf, F, mesh, source, tree, params.hausdorff_samples)
    weak = pair_metrics(P0, M1_weak, F, mesh, source, tree, params.hausdorff_samples, overlaps=False)
    chose = "optimized"
    if design_rank(m1, params) < design_rank(mf, params):
        Pf, Xf, mf, infof, chose = P1, X1, m1, info1, "one step"
    timings["metrics_s"] = time.perf_counter() - t
    metrics = {"M1": m1, "M1_weak": weak, "final": mf}
    iterations = dict(flatten_initial=flat_its, inner_rounds=rounds, final_from=chose,
                      exact_M1=info1, exact_final=infof, **iterations_extra)
    return Design(input=mesh, P=Pf, X=Xf, F=F.copy(), vertex_source=source, hinges=fold_angles(Xf, F),
                  metrics=metrics, iterations=iterations, timings=timings, parameters=params,
                  shapes={"M1": (X1, F.copy())})
