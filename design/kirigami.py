"""The outer loop of cut insertion (paper sections 4 and 4.3): cut while the largest vertex error exceeds epsilon.

``--cuts hybrid`` runs routine A (interior slits at hyperbolic regions), then routine B (the worst regions, each
cut by its sign), then A once more when B has cut (``slits_after_b``: with the elliptic regions relieved by
boundary cuts, slits that overlapped at first can fit); these are the paper's four stages with M(1) and the shape
optimization. ``interior`` runs A only; ``boundary`` (the prior practice, the benchmark's baseline) cuts every
pick from the boundary. The designer's hand-picked cuts (design.constraints) are opened first.

The loop is built from parts that each do one thing:

- design.cut_search: where the next round cuts (candidates, bans, strikes);
- design.cut_round: one round (open the cuts, solve warm-started, measure, judge), the round engine's client;
- design.cut_policy: what follows a rejected round (retries, bans, when a routine stops), a pure function;
- design.rounds: the round engine (stop rules, counting, the order of a round's tries), shared with any outer
  loop of the same shape.

Cost. Every cut means a new exact design, and the exactification is the expensive part, so each round cuts
several regions at once, at well-separated vertices, and warm-starts from the previous exact pair (design.cut_round);
measuring inside the loop uses fewer Hausdorff samples (``round_samples``), the final design is measured in full;
a round's finisher stops once the largest edge mismatch is below ``round_isometry_tol`` (half the accepted
``DesignParameters.isometry_accept_tol``), and the design that is kept is polished once at the end
(:meth:`CutLoop.polish_and_measure`).

The designer may give a budget for the total cut length (``max_cut_length``, ``fab design --max-cut-length``):
a cut that would take the total past it is not tried; the benchmark compares the modes at equal length that
way (``boundary@hybrid``, ``hybrid@boundary``).

Slits closed in the pattern (``glue_slits``, off by default). Around a hyperbolic vertex there is more than 2 pi of
angle, so a slit through it, laid flat, has sides that may cross over each other. Closed in the pattern instead,
the slit opens in the fold: the gap adds to the length of every circle around the vertex, which is what a
hyperbolic surface has more of. Its two sides are then one set of pattern vertices (design.flatten's ``glue``),
and pattern.obj gives both sides the same positions; the cut records of those say ``closed_in_pattern``. It is
off by default: measured on the face and the saddle it relieved no more per length than boundary cuts, and the
exactification of closed slits was fragile (benchmarks/results_cuts.md, commits d7100b0 and 7b503dd).

Safety. After each round the whole pattern is checked for overlap (design.overlap), flipped faces and isometry; a
round that fails, or makes the Hausdorff mean worse, is undone (design.rounds.pair_verdict).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, replace

import numpy as np

from design.constraints import CutConstraints
from design.cut_round import CutRounds, CutState, RoundLog
from design.cut_search import CutKind, CutRecord, CutSearch, Routine, total_length
from design.cuts import open_edges
from design.errors import DesignError
from design.exactify import ExactMethod, SolveOptions
from design.fold_angles import fold_angles
from design.hausdorff import vertex_errors
from design.joint_isometry import joint_isometry
from design.mesh import Mesh
from design.optimize import Design, DesignParameters, design_surface
from design.pair_metrics import PairMetrics
from design.resolve import Resolver
from design.rounds import Stop, StopRules, run_rounds
from design.threads import one_blas_thread

log = logging.getLogger(__name__)

MODES = ("none", "interior", "hybrid", "boundary")


@dataclass(frozen=True)
class CutParameters:
    """Parameters of the outer loop. Lengths relative to the input's bounding-box diagonal."""

    mode: str = "hybrid"
    tolerance: float | None = None          # epsilon on the largest vertex error, model units (None: tolerance_rel)
    tolerance_rel: float = 0.01
    xi_rad: float = np.pi / 16              # the paper's fuzzy band around 2 pi
    radius_rel: float = 0.15                # disk over which angle defects are summed (see design.cut_candidates)
    slit_half_rel: float = 0.2              # half-length of an interior slit
    separation_rel: float = 0.15            # between cut vertices of one round
    clearance_rel: float = 0.02             # a new cut's vertex keeps this far from every vertex of earlier cuts
    cuts_per_round: int = 4
    max_rounds: int = 8                     # accepted rounds per routine at most
    # a routine stops after this many rejected rounds in a row (a kept round starts the count again): rounds
    # rejected late are the costly ones that pass the screen and fail their exactification
    # (benchmarks/results_cuts.md, commit acf5b52)
    max_failures: int = 3
    # mixed rounds of B broken by their slits before B stops cutting slits; None: it never stops. Since such a
    # round is screened it costs a few seconds, and the face keeps slits late (benchmarks/results_cuts.md,
    # commit ad56bc2)
    slit_strikes: int | None = None
    # hybrid runs routine A once more after B, when B kept a cut: where boundary cuts have relieved the elliptic
    # regions, slits that overlapped before can fit (benchmarks/results_cuts.md, commit ad56bc2)
    slits_after_b: bool = True
    round_inner_iterations: int = 5         # flatten/fold rounds of the inner loop after a cut, at most
    round_samples: int = 5000
    round_isometry_tol: float = 5e-4        # a round's finisher stops below this mismatch; the final pair is polished
    round_joint_iterations: int = 40        # a round's joint finisher steps at most (a round that needs more fails)
    # local/global steps of each fold of a round's inner loop, at most: a cut round's folds keep the 100 the
    # uncut design's first fold has (DesignParameters.round_fold_iterations is 30); with 30 the face's later
    # rounds' weak patterns overlapped and both hybrid and the baseline stopped early (benchmarks/results_cuts.md,
    # 2026-12-15, commit 508ae39)
    round_fold_iterations: int = 100
    time_budget_s: float | None = None      # no new round starts after this long in the cut loop
    # the designer's budget for the total cut length (cuts leave artifacts on the folded part): model units, or
    # relative to the diagonal; a cut that would take the total past it is not tried. None: no budget
    max_cut_length: float | None = None
    max_cut_length_rel: float | None = None
    undo_overlaps: bool = True              # False only to show what unchecked cuts do (the benchmark's baseline)
    screen_overlaps: bool = True            # undo a warm round whose weak-form pattern overlaps, unexactified
    glue_slits: bool = False                # retry a slit whose sides cross in the pattern closed there, open in 3D

    def __post_init__(self):
        if self.mode not in MODES:
            raise DesignError(f"cuts mode must be one of {', '.join(MODES)}, got '{self.mode}'")
        if self.tolerance is not None and not self.tolerance > 0:
            raise DesignError(f"tolerance must be positive, got {self.tolerance}")
        for key in ("max_cut_length", "max_cut_length_rel"):
            v = getattr(self, key)
            if v is not None and not v > 0:
                raise DesignError(f"{key} must be positive, got {v}")

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def parse_length(text: str, option: str = "--tolerance") -> tuple[float | None, float | None]:
    """A length given as '0.5' (model units) or '2%' (of the bounding-box diagonal) -> (absolute, relative):
    ``--tolerance``, ``--max-cut-length``; ``option`` names the setting in the error."""
    s = str(text).strip()
    try:
        if s.endswith("%"):
            v = float(s[:-1]) / 100.0
            if not 0 < v < math.inf:
                raise ValueError
            return None, v
        v = float(s)
        if not 0 < v < math.inf:
            raise ValueError
        return v, None
    except ValueError:
        raise DesignError(f"{option} must be a positive, finite length or a percentage like 2%, got '{text}'") from None


def round_parameters(params: DesignParameters, cut: CutParameters) -> DesignParameters:
    """The solver parameters of a cut round: a short inner loop, fewer Hausdorff samples, a looser finisher."""
    return replace(params, max_inner_iterations=min(cut.round_inner_iterations, params.max_inner_iterations),
                   hausdorff_samples=cut.round_samples,
                   isometry_tol=max(cut.round_isometry_tol, params.isometry_tol),
                   joint_iterations=min(cut.round_joint_iterations, params.joint_iterations),
                   round_fold_iterations=cut.round_fold_iterations)


class CutLoop:
    """Runs the outer loop on one input mesh; see the module docstring.

    ``base``: the uncut design of ``mesh`` with ``params`` (design.optimize.design_surface), when already
    computed (the benchmark shares it between modes).
    """

    def __init__(self, mesh: Mesh, params: DesignParameters, cut: CutParameters,
                 constraints: CutConstraints | None = None, progress=None, base: Design | None = None):
        self.mesh, self.params, self.cut, self.base, self.progress = mesh, params, cut, base, progress
        self.cons = constraints or CutConstraints.none(len(mesh.V))
        self.resolver = Resolver(mesh)
        self.diag = mesh.bbox_diagonal
        self.eps = cut.tolerance if cut.tolerance is not None else cut.tolerance_rel * self.diag
        max_length = (cut.max_cut_length if cut.max_cut_length is not None
                      else cut.max_cut_length_rel * self.diag if cut.max_cut_length_rel is not None else np.inf)
        self.search = CutSearch(mesh, cut, self.cons, max_length)
        self.round_params = round_parameters(params, cut)
        self.record = RoundLog()
        self.timings: dict[str, float] = {}
        self.t0 = time.perf_counter()

    def measure(self, P, X, F, source, samples, overlap=None) -> tuple[PairMetrics, float]:
        return self.resolver.measure(P, X, F, source, samples, overlap=overlap)

    def routine(self, st: CutState, routine: Routine) -> CutState:
        """Rounds of ``routine`` from ``st`` (design.rounds.run_rounds); the state of the last round kept."""
        client = CutRounds(routine, self.search, self.resolver, self.round_params, self.cut, self.eps,
                           self.record, self.progress)
        result = run_rounds(st, client, StopRules(self.cut.max_rounds, self.cut.max_failures,
                                                  self.cut.time_budget_s), started_s=self.t0)
        if result.stop is Stop.TIME:
            log.info("cut loop time budget of %.0f s spent", self.cut.time_budget_s)
        return result.state

    # ---- the whole run -------------------------------------------------------------------------------------
    def run(self) -> Design:
        with one_blas_thread():  # design.threads
            return self._run()

    def _run(self) -> Design:
        base = self.base or design_surface(self.mesh, self.params, self.progress)
        self.t0 = time.perf_counter()
        stages = [_stage("before optimization (M1)", base.figures["M1"], 0, 0.0),
                  _stage("shape optimization", base.figures["final"], 0, 0.0)]
        src = np.arange(len(self.mesh.V))
        # the loop compares rounds with the same (smaller) Hausdorff sample, so measure the uncut design with it
        m0, e0 = self.measure(base.P, base.X, base.F, src, self.cut.round_samples) if self.cut.mode != "none" \
            else (base.figures["final"], float(vertex_errors(base.X, self.resolver.tree).max()))
        st = CutState(F=base.F, source=src, P=base.P, X=base.X, metrics=m0, max_error=e0,
                      warm=base.final_method is not ExactMethod.FLOW)
        if self.cons.manual_cuts:
            st = self.apply_manual(st)
            stages.append(_stage("hand-picked cuts", st.metrics, len(st.cuts), total_length(st.cuts)))
        if self.cut.mode in ("interior", "hybrid"):
            n0 = len(st.cuts)
            st = self.routine(st, Routine.A)
            stages.append(_stage("interior cuts", self._stage_metrics(st, base, n0), len(st.cuts),
                                 total_length(st.cuts)))
        if self.cut.mode == "hybrid":
            n0 = len(st.cuts)
            st = self.routine(st, Routine.B)
            if self.cut.slits_after_b and len(st.cuts) > n0:
                st = self.routine(st, Routine.A)
            stages.append(_stage("interior and boundary cuts", st.metrics, len(st.cuts), total_length(st.cuts)))
        if self.cut.mode == "boundary":
            st = self.routine(st, Routine.BOUNDARY)
            stages.append(_stage("boundary cuts", st.metrics, len(st.cuts), total_length(st.cuts)))
        t = time.perf_counter()
        method = base.final_method
        if st.cuts:
            st, final, emax = self.polish_and_measure(st)
            method = _method(st)
        else:
            final, emax = base.figures["final"], st.max_error
        final = final.with_max_vertex_error(emax)
        stages[-1].update(hausdorff_mean=final.hausdorff_mean, hausdorff_max=final.hausdorff_max,
                          hausdorff_mean_rel=final.hausdorff_mean_rel, hausdorff_max_rel=final.hausdorff_max_rel,
                          iso_rel_max=final.iso_rel_max)
        polish_s = self.timings.get("polish_s", 0.0)
        timings = dict(base.timings, cut_search_s=self.search.seconds, cut_solve_s=self.record.solve_s,
                       cut_check_s=self.record.check_s, **self.timings,
                       final_metrics_s=time.perf_counter() - t - polish_s)
        # the uncut design's solver time, then the whole cut loop with the final polish (its measuring excluded)
        timings["solver_s"] = base.timings.get("solver_s", 0.0) + (t - self.t0) + polish_s
        iterations = dict(base.iterations, cut_rounds=self.record.tries, screened_rounds=self.record.screened_rounds)
        return Design(input=self.mesh, P=st.P, X=st.X, F=st.F, vertex_source=st.source,
                      hinges=fold_angles(st.X, st.F), figures=dict(base.figures, final=final),
                      iterations=iterations, timings=timings, parameters=self.params,
                      cuts=[c.as_dict() for c in st.cuts], stages=stages, shapes=base.shapes,
                      cut_parameters=self.cut.as_dict(), final_method=method)

    def polish_and_measure(self, st: CutState) -> tuple[CutState, PairMetrics, float]:
        """The final cut design, polished toward exact isometry, with its full-sample figures and its largest
        vertex error.

        A round's finisher stops once the largest edge mismatch is below ``round_isometry_tol``: the last steps are
        the slow ones, and every round would pay for them. The design that is kept gets them once, here (the
        joint finisher with the full tolerance); a polished pair that overlaps or flips a face is not taken."""
        t = time.perf_counter()
        before = st.metrics.iso_rel_max
        # polish_s is the finisher's time only; the measuring after it is the final measuring (final_metrics_s)
        self.timings["polish_s"] = 0.0
        if before > self.params.isometry_tol:
            jt = joint_isometry(st.X, st.P, st.F, tol=self.params.isometry_tol,
                                max_iterations=self.params.joint_iterations, good_enough=self.params.joint_good_enough,
                                glue=st.glue)
            self.timings["polish_s"] = time.perf_counter() - t
            if jt.max_rel_error < before:
                m, emax = self.measure(jt.P, jt.X, st.F, st.source, self.params.hausdorff_samples)
                if not m.flipped_faces and not (m.overlaps and self.cut.undo_overlaps):
                    log.info("final pair polished: largest edge mismatch %.2g -> %.2g", before, m.iso_rel_max)
                    polished = replace(st, P=jt.P, X=jt.X, metrics=m, max_error=emax,
                                       solve=dict(st.solve, method=ExactMethod.JOINT.value))
                    return polished, m, emax
        m, emax = self.measure(st.P, st.X, st.F, st.source, self.params.hausdorff_samples)
        return st, m, emax

    def _stage_metrics(self, st: CutState, base: Design, n_before: int) -> PairMetrics:
        """Full-sample figures of a stage (the uncut design's own when the routine cut nothing)."""
        if len(st.cuts) == n_before == 0:
            return base.figures["final"]
        if len(st.cuts) == n_before:
            return st.metrics
        return self.measure(st.P, st.X, st.F, st.source, self.params.hausdorff_samples)[0]

    def apply_manual(self, st: CutState) -> CutState:
        """Open the designer's hand-picked cuts (input vertex ids) on the uncut mesh and solve once."""
        edges = np.vstack(self.cons.manual_cuts)
        cm = open_edges(st.F, len(st.source), edges)
        src = st.source[cm.parent]
        res = self.resolver.solve(cm.F, src, st.P[cm.parent] if st.warm else None, st.X[cm.parent], self.params,
                                  SolveOptions())
        m, emax = self.measure(res.P, res.X, cm.F, src, self.cut.round_samples)
        recs = tuple(CutRecord(kind=CutKind.MANUAL, vertices=tuple(_polyline(e)),
                               length=float(np.linalg.norm(self.mesh.V[e[:, 0]] - self.mesh.V[e[:, 1]], axis=1).sum()))
                     for e in self.cons.manual_cuts)
        return CutState(F=cm.F, source=src, P=res.P, X=res.X, metrics=m, max_error=emax, cuts=st.cuts + recs,
                        warm=res.method is not ExactMethod.FLOW, solve=res.record(0.0))


def _method(st: CutState) -> ExactMethod | None:
    """How a cut state's pair was made exact (None when its record does not say)."""
    values = {m.value: m for m in ExactMethod}
    return values.get(st.solve.get("method"))


def _polyline(e: np.ndarray) -> list[int]:
    """Vertex ids of an edge list given in path order ([a, b], [b, c], ... -> [a, b, c]); else all ends listed."""
    out = [int(e[0, 0]), int(e[0, 1])]
    for a, b in e[1:]:
        if int(a) == out[-1]:
            out.append(int(b))
        elif int(b) == out[-1]:
            out.append(int(a))
        else:
            out += [int(a), int(b)]
    return out


def _stage(name: str, m: PairMetrics, n_cuts: int, length: float) -> dict:
    """A stage of the report (the paper's Table 2): its figures, cuts and cut length."""
    return dict(name=name, hausdorff_mean=m.hausdorff_mean, hausdorff_max=m.hausdorff_max,
                hausdorff_mean_rel=m.hausdorff_mean_rel, hausdorff_max_rel=m.hausdorff_max_rel,
                iso_rel_max=m.iso_rel_max, cuts=n_cuts, cut_length=length)


def design_kirigami(mesh: Mesh, params: DesignParameters = DesignParameters(), cut: CutParameters = CutParameters(),
                    constraints: CutConstraints | None = None, progress=None, base: Design | None = None) -> Design:
    """Shape optimization, then cut insertion by ``cut.mode``; see the module docstring.

    ``base``, the uncut design of ``mesh`` with ``params`` (design.optimize.design_surface), is reused if given.
    """
    return CutLoop(mesh, params, cut, constraints, progress, base).run()
