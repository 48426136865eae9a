"""Hinge selection (design.printable, step 2): the outer loop that makes a design's dead-band hinges rigid.

A client of design.rounds: each round makes the weakest dead-band hinges rigid (the smallest folds first, a
fraction ``batch_fraction`` of them) and solves the pair exactly again with those faces coplanar, pulled toward the
surface (design.panel_fold). A round whose solve is not exact is retried with the first half of its hinges; a
single hinge that cannot be made rigid is tried once with the dead-band hinges that share a vertex with it, then
banned. When only banned hinges are left, the largest are held at alpha_min instead (``push``). Once no hinge is
in the band, a panel that keeps no solid material beside its hinge gaps (design.panels, with the widths the
printer gives its folds) is joined to its neighbour across its longest free edge, or has its largest fold
lowered, and every solve holds each face to ``keep_area`` of its area, so that none is squeezed to a sliver the
gaps consume. The loop stops when
no hinge is left outside the printer's folds and no panel vanishes, when a dozen proposals in a row left as many
to fix, or after the time budget; then the last resorts of :func:`select_hinges` (all the remaining dead-band
hinges rigid at once, every free fold held in range) are tried before it gives up. Panels that still vanish
then are reported, not refused: fab plan names them.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from design.closest_point import ClosestPoint
from design.errors import DesignError
from design.fold_angles import Hinges, fold_angles
from design.panel_fold import HingeFrame, panel_fold
from design.panels import PanelCheck, check_panels
from design.printable import PrinterFolds, PrintableParameters
from design.rounds import Decision, Reject, RoundOutcome, StopRules, run_rounds
from design.topology import Topology, topology


@dataclass(frozen=True)
class SelectionState:
    """A printable design in progress: an exact pair, its rigid hinges (over ``frame``'s hinges) and the largest
    fold each free hinge may have (None: the printer's alpha_max for all)."""

    P: np.ndarray
    X: np.ndarray
    rigid: np.ndarray
    cap: np.ndarray | None = None


@dataclass(frozen=True)
class RigidProposal:
    """Hinges to change in one round (indices into the frame's hinges, smallest fold first): made rigid, or
    (``push``) held at alpha_min or more, or (``lower``, one fold each) held at or below a smaller largest fold,
    so that their gaps narrow."""

    hinges: tuple[int, ...]
    push: bool = False
    absorbed: bool = False    # a refused single hinge with the dead-band hinges beside it
    join: bool = False        # rigid hinges that join vanished panels to their neighbours
    lower: tuple[float, ...] = ()


class HingeSelection:
    """The hinge-selection loop as a client of design.rounds (module docstring, step 2)."""

    def __init__(self, F: np.ndarray, topo: Topology, frame: HingeFrame, folds: PrinterFolds,
                 target: ClosestPoint, params: PrintableParameters, progress=None, unit_mm: float | None = None):
        self.F = F
        self.frame = frame
        self.topo = topo
        self.unit_mm = unit_mm
        self.folds = folds
        self.target = target
        self.params = params
        self.progress = progress or (lambda *a, **k: None)
        self.rounds: list[dict] = []
        self.banned: set[int] = set()       # hinges that could not be made rigid
        self.unpushable: set[int] = set()   # ... nor held at alpha_min
        self.uncappable: set[int] = set()   # hinges whose largest fold could not be lowered
        self._left: list[int] = []          # hinges left to fix at each proposal (the stall rule)
        self._phase = "band"                # what _left counts: dead-band hinges, or (none left) vanished panels

    def band(self, state: SelectionState) -> np.ndarray:
        """(h,) the free hinges folding by less than alpha_min (the dead band)."""
        th = np.abs(self.frame.angles(state.X))
        return ~state.rigid & (th < self.folds.alpha_min_rad * (1 - 1e-6))

    def caps(self, state: SelectionState) -> np.ndarray:
        """(h,) the largest fold each hinge may have."""
        return (np.full(len(state.rigid), self.folds.alpha_max_rad) if state.cap is None else state.cap)

    def over(self, state: SelectionState) -> np.ndarray:
        """(h,) the free hinges folding by more than their largest fold (alpha_max, or lowered for a panel)."""
        th = np.abs(self.frame.angles(state.X))
        return ~state.rigid & (th > self.caps(state) * (1 + 1e-6))

    def panels(self, state: SelectionState) -> PanelCheck | None:
        """The panels of ``state`` with the gaps the printer gives its folds (None without ``unit_mm``)."""
        if self.unit_mm is None:
            return None
        th = np.where(state.rigid, 0.0, self.frame.angles(state.X))
        half = np.zeros(len(self.topo.E))
        half[self.frame.edge] = self.folds.width_mm(self.folds.realized(th)) / 2
        return check_panels(state.P * self.unit_mm, self.F, self.topo, half, self.folds.panel_margin_mm)

    def thin_panels(self, state: SelectionState, check: PanelCheck) -> RigidProposal | None:
        """A round for the vanished panels. A panel is joined to its neighbour across its longest free edge (that
        hinge made rigid): on a sliver, the long edges' folds barely move the panel, and its neighbour lends it
        material. Where that was refused, the panel's largest fold is lowered by a quarter, down to alpha_min,
        so that its gap narrows."""
        th = np.abs(self.frame.angles(state.X))
        fr = self.frame
        length = np.linalg.norm(state.P[fr.a] - state.P[fr.b], axis=1)
        p1, p2 = check.face_panel[fr.f1], check.face_panel[fr.f2]
        lower: dict[int, float] = {}
        rigid: list[int] = []
        a_min = self.folds.alpha_min_rad
        for k in check.vanished:
            own = np.flatnonzero(~state.rigid & ((p1 == k) | (p2 == k)))
            joins = [int(h) for h in own[np.argsort(-length[own], kind="stable")] if h not in self.banned]
            if joins:
                if joins[0] not in rigid:
                    rigid.append(joins[0])
                continue
            big = [int(h) for h in own[np.argsort(-th[own], kind="stable")]
                   if h not in self.uncappable and th[h] > a_min * 1.02]
            if big:
                lower.setdefault(big[0], max(a_min, 0.75 * float(th[big[0]])))
        if rigid:
            return RigidProposal(tuple(sorted(rigid, key=lambda h: th[h])), join=True)
        if lower:
            order = sorted(lower, key=lambda h: -th[h])
            return RigidProposal(tuple(order), lower=tuple(lower[h] for h in order))
        return None

    def target_met(self, state: SelectionState) -> bool:
        if self.band(state).any() or self.over(state).any():
            return False
        check = self.panels(state)
        return check is None or not len(check.vanished)

    def propose(self, state: SelectionState) -> RigidProposal | None:
        th = np.abs(self.frame.angles(state.X))
        band = self.band(state)
        check = None if band.any() else self.panels(state)
        vanished = 0 if check is None else len(check.vanished)
        phase = "band" if band.any() else "panels"
        if phase != self._phase:
            # the count changes meaning (rigid hinges traded for panels their neighbours' gaps consume, or a
            # join's folds back in the band): the stall rule counts the new kind afresh
            self._phase, self._left = phase, []
        self._left.append(int(band.sum() + self.over(state).sum()) + vanished)
        n = self.params.stall_rounds
        if len(self._left) > n and self._left[-1] >= self._left[-1 - n]:
            return None   # no progress over the last rounds: the last resorts of select_hinges take over
        k = max(1, int(self.params.batch_fraction * band.sum()))
        cand = np.array([h for h in np.flatnonzero(band) if h not in self.banned], dtype=np.int64)
        if len(cand):
            cand = cand[np.argsort(th[cand], kind="stable")]
            return RigidProposal(tuple(int(h) for h in cand[:k]))
        if vanished and not self.over(state).any():
            thin = self.thin_panels(state, check)
            if thin is not None:
                return thin
        # every dead-band hinge left was refused as rigid: hold the largest ones at alpha_min instead (and the
        # folds beyond alpha_max at alpha_max)
        out = band | self.over(state)
        cand = np.array([h for h in np.flatnonzero(out) if h not in self.unpushable], dtype=np.int64)
        if not len(cand):
            return None
        cand = cand[np.argsort(-np.where(th[cand] > self.caps(state)[cand], 10.0, th[cand]), kind="stable")]
        return RigidProposal(tuple(int(h) for h in cand[:max(1, int(self.params.batch_fraction * out.sum()))]),
                             push=True)

    def absorb(self, state: SelectionState, h: int) -> tuple[int, ...]:
        """h with the dead-band hinges that share a vertex with it, smallest fold first (a vertex left with
        three free hinges cannot fold: a developable degree-3 vertex is flat)."""
        fr = self.frame
        ends = {int(fr.a[h]), int(fr.b[h])}
        band = self.band(state)
        th = np.abs(fr.angles(state.X))
        near = [int(k) for k in np.flatnonzero(band) if k != h and ({int(fr.a[k]), int(fr.b[k])} & ends)]
        return (h,) + tuple(sorted(near, key=lambda k: th[k]))

    def attempt(self, state: SelectionState, proposal: RigidProposal) -> RoundOutcome[SelectionState]:
        rigid = state.rigid.copy()
        th = np.abs(self.frame.angles(state.X))
        push = np.zeros(len(rigid), dtype=bool)
        cap = self.caps(state).copy()
        if proposal.lower:
            cap[list(proposal.hinges)] = proposal.lower
            push = ~rigid
        elif proposal.push:
            push[list(proposal.hinges)] = True
            push |= ~rigid & (th >= self.folds.alpha_min_rad)     # and keep the reachable ones there
        else:
            rigid[list(proposal.hinges)] = True
            if not proposal.join and not (~rigid & (th < self.folds.alpha_min_rad)).any():
                push = ~rigid   # a join may leave folds in the band: the next rounds take them
        r = panel_fold(state.X, state.P, self.F, rigid, self.folds.alpha_min_rad, cap,
                       target=self.target, w_pull=self.params.pull, w_band=1.0,
                       iterations=self.params.solve_iterations, exact_iterations=self.params.exact_iterations,
                       frame=self.frame, push=push, zero_ok=False, keep_area=self.params.keep_area)
        trial = SelectionState(P=r.P, X=r.X, rigid=rigid, cap=None if state.cap is None and not proposal.lower
                               else cap)
        thn = np.abs(self.frame.angles(r.X))
        exact = r.max_rel_error <= 1e-8 and r.rigid_angle_max <= 1e-6
        lo, hi = self.folds.alpha_min_rad * (1 - 1e-6), cap * (1 + 1e-6)
        if proposal.lower:
            exact = exact and bool(((thn[~rigid] >= lo) & (thn[~rigid] <= hi[~rigid])).all())
        elif proposal.push:
            sel = list(proposal.hinges)
            exact = exact and bool(((thn[sel] >= lo) & (thn[sel] <= hi[sel])).all())
        elif push.any():   # the last rigid round: every free hinge within the range
            exact = exact and bool(((thn[~rigid] >= lo) & (thn[~rigid] <= hi[~rigid])).all())
        reasons = () if exact else (Reject.NOT_ISOMETRIC,)
        why = "" if exact else (f"not exact: edge error {r.max_rel_error:.1e}, rigid hinges folded up to "
                                f"{np.degrees(r.rigid_angle_max):.2g} deg")
        if exact and self.unit_mm is not None and (proposal.join or proposal.lower):
            before, after = self.panels(state), self.panels(trial)
            if len(after.vanished) >= len(before.vanished):
                # a round for the panels that leaves as many vanished (the solve squeezed another face to a
                # sliver that its hinges' gaps consume) is no progress
                exact, reasons = False, (Reject.THIN_PANELS,)
                why = f"{len(after.vanished)} panels vanish, {len(before.vanished)} before"
        self.rounds.append({"hinges": len(proposal.hinges), "kept": exact, "why": why,
                            "rigid": int(rigid.sum()), "iterations": r.iterations})
        self.progress("printable", None, f"{int(rigid.sum())} hinges rigid, "
                                         f"{int(self.band(trial).sum()) if exact else '?'} in the dead band"
                                         + ("" if exact else f" (round of {len(proposal.hinges)} undone: {why})"))
        return RoundOutcome(trial=trial, reasons=reasons, why=why, exact=exact,
                            blamed=tuple(range(len(proposal.hinges))))

    def decide(self, state: SelectionState, tries) -> Decision[str]:
        """Halve a refused proposal; a single hinge refused as rigid is tried once with the dead-band hinges
        beside it (``absorb``), then banned; a single hinge that cannot be held out of the band is banned."""
        proposal, _ = tries[-1]
        if proposal.absorbed:
            return Decision(ban=(0,))
        if len(proposal.hinges) > 1:
            return Decision(retry="half")
        return (Decision(ban=(0,)) if proposal.push or proposal.lower or proposal.join
                else Decision(retry="absorb"))

    def follow(self, state: SelectionState, tries, decision: Decision[str]) -> RigidProposal | None:
        proposal, _ = tries[-1]
        if decision.ban:
            (self.uncappable if proposal.lower else self.unpushable if proposal.push
             else self.banned).add(proposal.hinges[0])
            return None
        if decision.retry == "half":
            k = max(1, len(proposal.hinges) // 2)
            return replace(proposal, hinges=proposal.hinges[:k], lower=proposal.lower[:k])
        if decision.retry == "absorb":
            group = self.absorb(state, proposal.hinges[0])
            if len(group) > 1:
                return RigidProposal(group, absorbed=True)
            self.banned.add(proposal.hinges[0])
        return None


@dataclass(frozen=True)
class PrintableResult:
    """A printable pair: pattern P, folded X, faces F, the rigid hinges, and what the loop did."""

    P: np.ndarray
    X: np.ndarray
    F: np.ndarray
    frame: HingeFrame
    rigid: np.ndarray
    stop: str
    rounds: list
    elapsed_s: float
    panels_vanished: int | None = None   # panels that keep no solid material (None: not checked)

    def hinges(self) -> Hinges:
        """Every interior edge as a hinge, rigid ones at exactly 0 (they print without a gap)."""
        h = fold_angles(self.X, self.F)
        edge_of = topology(self.F, len(self.P)).E
        key = {tuple(sorted(e)): k for k, e in enumerate(edge_of[self.frame.edge].tolist())}
        rows = np.array([key[tuple(sorted((int(a), int(b))))] for a, b in zip(h.v0, h.v1)], dtype=np.int64)
        angle = np.where(self.rigid[rows], 0.0, h.angle_rad)
        return replace(h, angle_rad=angle)


def select_hinges(P: np.ndarray, X: np.ndarray, F: np.ndarray, folds: PrinterFolds, target: ClosestPoint,
                  params: PrintableParameters = PrintableParameters(), progress=None,
                  unit_mm: float | None = None) -> PrintableResult:
    """Step 2 of the module docstring on an exact pair (P, X, F); with ``unit_mm`` (mm per model unit) the
    panels are checked too.

    Raises
    ------
    DesignError
        When the loop ends with dead-band hinges it could neither make rigid nor push out of the band.
    """
    t0 = time.perf_counter()
    F = np.asarray(F, dtype=np.int64)
    topo = topology(F, len(P))
    frame = HingeFrame.of(F, topo)
    client = HingeSelection(F, topo, frame, folds, target, params, progress, unit_mm=unit_mm)
    start = SelectionState(P=np.asarray(P, float)[:, :2].copy(), X=np.asarray(X, float).copy(),
                           rigid=np.zeros(len(frame.edge), dtype=bool))
    rules = StopRules(max_rounds=10 * len(frame.edge) + 10, max_failures=params.max_failures,
                      time_budget_s=params.time_budget_s)
    res = run_rounds(start, client, rules)
    state = res.state
    band = client.band(state) | client.over(state)
    if band.any():
        # the last resorts: every remaining dead-band hinge rigid at once; then every free hinge held at
        # alpha_min or more
        rigid = state.rigid | client.band(state)
        r = panel_fold(state.X, state.P, F, rigid, folds.alpha_min_rad, client.caps(state), target=target,
                       w_pull=params.pull, w_band=1.0, iterations=params.solve_iterations,
                       exact_iterations=params.exact_iterations, frame=frame, push=~rigid, zero_ok=False,
                       keep_area=params.keep_area)
        if r.converged:
            state = replace(state, P=r.P, X=r.X, rigid=rigid)
            band = client.band(state) | client.over(state)
    if band.any():
        r = panel_fold(state.X, state.P, F, state.rigid, folds.alpha_min_rad, client.caps(state), target=target,
                       w_pull=params.pull, w_band=1.0, iterations=params.solve_iterations,
                       exact_iterations=params.exact_iterations, frame=frame, keep_area=params.keep_area)
        if r.converged:
            state = replace(state, P=r.P, X=r.X)
            band = client.band(state) | client.over(state)
    if band.any():
        th = np.degrees(np.abs(frame.angles(state.X))[band])
        raise DesignError(f"{int(band.sum())} hinge(s) stay outside the printer's folds "
                          f"({th.min():.1f}-{th.max():.1f} deg, printable 0 or "
                          f"{np.degrees(folds.alpha_min_rad):.1f}-{np.degrees(folds.alpha_max_rad):.1f} deg) after "
                          f"{res.tally.kept} rounds ({res.stop.value}); try a larger panel size or cuts")
    check = client.panels(state)
    return PrintableResult(P=state.P, X=state.X, F=F, frame=frame, rigid=state.rigid, stop=res.stop.value,
                           rounds=client.rounds, elapsed_s=time.perf_counter() - t0,
                           panels_vanished=None if check is None else int(len(check.vanished)))
