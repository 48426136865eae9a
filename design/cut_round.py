"""One round of the cut loop: open a proposal's cuts, solve warm-started, measure, judge (design.rounds' client).

:class:`CutRounds` is the cut loop's client of the round engine (design.rounds) for one routine:

- ``propose``: the candidate search's next cuts (design.cut_search);
- ``attempt``: open the cuts (:func:`open_cuts`), solve the cut mesh from the previous exact pair
  (design.resolve), measure it with the round's smaller Hausdorff sample, and judge it
  (design.rounds.pair_verdict); a rejected try blames the cuts nearest its overlapping faces (:func:`culprits`);
- ``decide``: the cut policy (design.cut_policy, pure);
- ``follow``: the bans, the slit strikes, and the retry's cuts.

A round warm-starts from an exact design: positions copied onto the duplicated vertices, a short flattening of
the input geometry with the new cuts, a short inner loop, then the exactification. Such a round gets neither the
isometric flow (its nearly flat pair, far from the input, would be undone anyway, and it is the slowest step) nor
the fallbacks after the joint finisher (they made no round of the cut benchmark exact), and it is screened: when
its inner loop's pattern overlaps, it is undone before the exactification (design.resolve). From a design that is
not exact (the surface does not fold without cuts), a round starts from the cut mesh's LSCM and may use the
fallbacks. A round the finishers cannot make exact is undone for its isometry.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from design.cut_policy import CutProposal, CutRetry, decide
from design.cut_search import CutCandidate, CutKind, CutRecord, CutSearch, Routine, total_length
from design.cuts import CutMesh, open_edges, path_edges
from design.errors import DesignError
from design.exactify import ExactMethod, SolveOptions
from design.optimize import DesignParameters
from design.pair_metrics import PairMetrics
from design.resolve import Resolver
from design.rounds import Decision, Reject, RoundOutcome, pair_verdict

log = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class CutState:
    """A solved cut design: the cut mesh (faces F on vertices that map to the input by ``source``), its pair,
    its figures, and the cuts made so far.

    Attributes
    ----------
    F : (m, 3) int;  source : (n,) int;  P : (n, 2) float;  X : (n, 3) float
    metrics : PairMetrics
    max_error : float
        The largest distance of a folded vertex to the input (the loop's tolerance measure), model units.
    cuts : tuple of CutRecord
    warm : bool
        Made exact by the finishers, so later rounds may start from it; False for a pair made exact only by the
        isometric flow (exact, but far from the input): rounds start afresh from the cut mesh's LSCM then.
    screened : bool
        The weak form's pair of a round undone for its overlap before its exactification: it says nothing about
        whether the round could have been made exact.
    solve : dict
        How the pair was made (the report's ``solve`` entry: method and seconds).
    glue : (n,) int or None
        The pattern vertex of each vertex where slits are closed in the pattern (design.flatten).
    """

    F: np.ndarray
    source: np.ndarray
    P: np.ndarray
    X: np.ndarray
    metrics: PairMetrics
    max_error: float
    cuts: tuple[CutRecord, ...] = ()
    warm: bool = True
    screened: bool = False
    solve: dict = field(default_factory=dict)
    glue: np.ndarray | None = None


def open_cuts(st: CutState, cuts) -> tuple[CutMesh, np.ndarray | None]:
    """The cut mesh of ``st`` with ``cuts`` (CutCandidate) opened, and its glue (design.flatten), or None when
    nothing is glued.

    The glued slits are opened first and their copies glued to the vertex they came from, then the other cuts,
    whose copies are new pattern vertices (they open in the pattern). The cuts of a round share no vertex and keep
    clear of earlier cuts, so no glued vertex is split again.

    Raises
    ------
    DesignError
        A cut that cannot be opened (design.cuts.open_edges).
    """
    glued = [path_edges(c.path) for c in cuts if c.glued]
    free = [path_edges(c.path) for c in cuts if not c.glued]
    n = len(st.source)
    F, parent = st.F, np.arange(n)
    g = st.glue if st.glue is not None else np.arange(n)
    if glued:
        cm = open_edges(F, n, np.vstack(glued))
        F, parent, g = cm.F, cm.parent, g[cm.parent]
    if free:
        cm = open_edges(F, len(parent), np.vstack(free))
        fresh = np.arange(len(cm.parent)) >= len(parent)  # the copies a boundary cut made
        g = np.where(fresh, g.max() + 1 + np.cumsum(fresh) - 1, g[cm.parent])
        F, parent = cm.F, parent[cm.parent]
    glue = np.unique(g, return_inverse=True)[1].reshape(-1)
    if len(glue) and glue.max() + 1 == len(glue):
        glue = None  # every vertex its own pattern vertex
    return CutMesh(F=F, parent=parent), glue


def culprits(V: np.ndarray, trial: CutState, cuts) -> tuple[int, ...]:
    """Indices of ``cuts`` near the trial's overlapping faces (all of them when none is near, or nothing
    overlaps). ``V``: the input's vertices.

    Each overlapping face is blamed on the cut nearest to it (in the input); a cut is a culprit when it is
    nearest to a tenth of them or more, so one bad cut does not get the good ones of its round banned.
    """
    pairs = trial.metrics.overlap_pairs
    if not len(pairs):
        return tuple(range(len(cuts)))
    centres = V[trial.source[trial.F[np.unique(pairs)]]].mean(axis=1)
    dist = np.column_stack([cKDTree(V[c.input_path]).query(centres)[0] for c in cuts])
    share = np.bincount(dist.argmin(axis=1), minlength=len(cuts)) / len(centres)
    hit = tuple(i for i in range(len(cuts)) if share[i] >= 0.1)
    return hit or tuple(range(len(cuts)))


@dataclass
class RoundLog:
    """What the cut loop records of its rounds: every try (the report's ``iterations.cut_rounds``), the rounds
    screened before their exactification, and the seconds spent solving and checking."""

    tries: list = field(default_factory=list)
    screened_rounds: int = 0
    solve_s: float = 0.0
    check_s: float = 0.0


class CutRounds:
    """The cut loop's client of the round engine for one routine (module docstring).

    Parameters
    ----------
    routine : Routine
    search : CutSearch
        Shared by the routines of one loop (its bans and strikes carry over).
    resolver : Resolver
    params : DesignParameters
        The rounds' solver parameters (design.kirigami: a short inner loop, a looser finisher).
    cut : design.kirigami.CutParameters
    eps : float
        The loop's target: the largest vertex error allowed, model units.
    record : RoundLog
    progress : callable, optional
    """

    def __init__(self, routine: Routine, search: CutSearch, resolver: Resolver, params: DesignParameters, cut,
                 eps: float, record: RoundLog, progress=None):
        self.routine, self.search, self.resolver, self.params, self.cut = routine, search, resolver, params, cut
        self.eps, self.record, self.progress = eps, record, progress
        self.accept = params.isometry_accept_tol

    # ---- the engine's client -------------------------------------------------------------------------------
    def target_met(self, st: CutState) -> bool:
        if st.max_error <= self.eps:
            log.info("largest vertex error %.4g within tolerance %.4g", st.max_error, self.eps)
            return True
        return False

    def propose(self, st: CutState) -> CutProposal | None:
        cands = self.search.candidates(st, self.routine)
        if not cands:
            return None
        if self.progress:
            self.progress("cuts", None, f"routine {self.routine.value}: trying {len(cands)} cuts "
                          f"({', '.join(c.kind.value for c in cands)})")
        return CutProposal(self.routine, tuple(cands))

    def attempt(self, st: CutState, proposal: CutProposal) -> RoundOutcome[CutState]:
        outcome = self._attempt(st, proposal.cuts)
        self._log(proposal, outcome)
        return outcome

    def decide(self, st: CutState, tries) -> Decision[CutRetry]:
        return decide(tries, start_warm=st.warm, glue_slits=self.cut.glue_slits)

    def follow(self, st: CutState, tries, decision: Decision[CutRetry]) -> CutProposal | None:
        proposal, outcome = tries[-1]
        if decision.retry is CutRetry.GLUED:
            return CutProposal(self.routine, tuple(c.closed_in_pattern() for c in proposal.cuts), CutRetry.GLUED)
        if proposal.retry in (None, CutRetry.GLUED):
            log.info("round undone: %s", outcome.why)
        if decision.stop:
            log.info("interior cuts do not make the design exact; routine A stops")
            if self.progress:
                then = "; on to routine B" if self.cut.mode == "hybrid" else ""
                self.progress("cuts", None, f"routine A: interior cuts alone do not make this surface "
                              f"foldable{then}")
            return None
        self.search.ban([proposal.cuts[i] for i in decision.ban])
        if decision.retry is None:
            return None
        if decision.retry is CutRetry.BOUNDARY_ONLY:
            rest = [c for c in proposal.cuts if c.kind is CutKind.BOUNDARY]
        elif decision.retry is CutRetry.FROM_BOUNDARY:
            rest = self.search.candidates(st, self.routine, slits=False)
        else:
            rest = [c for i, c in enumerate(proposal.cuts) if i not in decision.ban]
        if decision.retry.slit_strike:
            self.search.slit_failures += 1
            if self.search.slit_failures == self.cut.slit_strikes:
                log.info("slits kept %d mixed rounds from being made exact; routine B cuts only elliptic "
                         "regions from now on", self.search.slit_failures)
        return CutProposal(self.routine, tuple(rest), decision.retry) if rest else None

    # ---- one try -------------------------------------------------------------------------------------------
    def solve_options(self, st: CutState, cuts, glue) -> SolveOptions:
        """How a round from ``st`` is solved (module docstring). Glued slits alone leave no caps (those come
        with boundary cuts), so their finisher refuses flipping steps rather than shortening them."""
        warm = self.starts_warm(st)
        glued_only = glue is not None and all(c.is_slit for c in cuts)
        return SolveOptions(flow=False, fallbacks=not warm,
                            screen=warm and self.cut.undo_overlaps and self.cut.screen_overlaps,
                            shorten_flips=not glued_only, glue=glue)

    def starts_warm(self, st: CutState) -> bool:
        """Whether a round from ``st`` starts from its pattern (an exact, flip-free design)."""
        return st.warm and st.metrics.iso_rel_max <= self.accept and not st.metrics.flipped_faces

    def _attempt(self, st: CutState, cuts: tuple[CutCandidate, ...]) -> RoundOutcome[CutState]:
        t = time.perf_counter()
        try:
            cm, glue = open_cuts(st, cuts)
        except DesignError as exc:
            return RoundOutcome(None, (Reject.INVALID,), str(exc))
        src = st.source[cm.parent]
        options = self.solve_options(st, cuts, glue)
        try:
            res = self.resolver.solve(cm.F, src, st.P[cm.parent] if self.starts_warm(st) else None,
                                      st.X[cm.parent], self.params, options)
        except (ValueError, np.linalg.LinAlgError) as exc:  # a degenerate fold (factorization failed): undo
            log.info("round solve failed: %s", exc)
            self.record.solve_s += time.perf_counter() - t
            return RoundOutcome(None, (Reject.SOLVER_FAILED,), f"solver failed ({exc})")
        t1 = time.perf_counter()
        self.record.solve_s += t1 - t
        cut_records = st.cuts + tuple(c.record() for c in cuts)
        m, emax = self.resolver.measure(res.P, res.X, cm.F, src, self.cut.round_samples, overlap=res.screened)
        self.record.check_s += time.perf_counter() - t1
        if res.screened is not None:
            # the weak form's pattern overlaps: the round is undone without its exactification, the costliest
            # step; the overlapping pairs blame the culprits as an exact pattern's would
            self.record.screened_rounds += 1
            trial = CutState(F=cm.F, source=src, P=res.P, X=res.X, metrics=m, max_error=emax, cuts=cut_records,
                             screened=True, solve=res.record(t1 - t), glue=glue)
            return RoundOutcome(trial, (Reject.SCREENED,), f"weak-form pattern overlaps "
                                f"({len(res.screened.pairs)} face pairs), not exactified",
                                blamed=culprits(self.resolver.mesh.V, trial, cuts))
        warm = res.method is not ExactMethod.FLOW
        trial = CutState(F=cm.F, source=src, P=res.P, X=res.X, metrics=m, max_error=emax, cuts=cut_records,
                         warm=warm, solve=res.record(t1 - t), glue=glue)
        reasons, why = pair_verdict(st.metrics, m, self.accept, self.cut.undo_overlaps)
        exact = warm and m.iso_rel_max <= self.accept
        if not reasons:
            return RoundOutcome(trial, exact=exact)
        return RoundOutcome(trial, reasons, why, exact=exact, blamed=culprits(self.resolver.mesh.V, trial, cuts))

    def _log(self, proposal: CutProposal, outcome: RoundOutcome[CutState]) -> None:
        trial = outcome.trial
        self.record.tries.append(dict(
            routine=proposal.routine.value, cuts=len(proposal.cuts), types=[c.kind.value for c in proposal.cuts],
            length=total_length(proposal.cuts), accepted=outcome.kept, reason=outcome.why,
            hausdorff_mean=trial.metrics.hausdorff_mean if trial else None,
            max_vertex_error=trial.max_error if trial else None, solve=trial.solve if trial else {}))
        if self.progress:
            self.progress("cuts", None, ("kept" if outcome.kept else f"undone ({outcome.why})")
                          + (f": Hausdorff mean {trial.metrics.hausdorff_mean:.4g}" if trial else ""))
