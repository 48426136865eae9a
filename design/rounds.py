"""The round engine: an outer loop that proposes a change to a solved design, tries it, and keeps or undoes it.

The cut loop (design.kirigami: proposals are sets of cuts) is built on it, and any outer loop of the same shape
can be (a proposal of hinges to make rigid, say). The engine owns what such loops share: the stop rules, the
count of kept and rejected rounds, and the order of a round's tries. What a state, a proposal and a retry are,
and how a proposal is tried, the client says.

Contract
--------
The client defines three types: its state S (a solved design; the engine never looks inside), its proposal P (what
one round changes), and its retry R (how a rejected round is tried again, in its own terms: an Enum, say). It
implements :class:`RoundClient`:

``target_met(state) -> bool``
    The loop's goal is reached: no more rounds.
``propose(state) -> P | None``
    The next round's proposal; None when there is nothing left to try.
``attempt(state, proposal) -> RoundOutcome[S]``
    Apply the proposal, solve warm-started from ``state``, measure, and judge (:func:`pair_verdict` judges the
    usual way). A rejected outcome keeps its trial state (None when the round never got that far) and
    ``blamed``, the indices of the proposal's items it blames, so that the policy can ban them and retry the
    rest without looking at geometry.
``decide(state, tries) -> Decision[R]``
    The policy: a pure function of the round's tries so far (each a (proposal, outcome) pair, the last one
    rejected) and of ``state``. It says what to ban, whether to try again at once and how (``retry``), and
    whether to stop the whole loop. It must not change anything; tests call it with made-up outcomes.
    :func:`retry_without_culprits` is the plain policy: ban the blamed items, try the others once more.
``follow(state, tries, decision) -> P | None``
    Carry the decision out: record the bans, and build the retry's proposal (None: the round has failed). It is
    called for every decision, a stopping one included (to say why it stops).

A round (:func:`run_round`) is its first proposal followed by the retries its decisions ask for, until one is
kept, a decision asks for no retry, or a decision stops the loop. :func:`run_rounds` runs rounds from ``state``
until :class:`StopRules` say so, the target is met, nothing is proposed or the policy stops, and returns the state
of the last round kept with why it stopped (:class:`RoutineResult`). Kept rounds and rejected rounds in a row are
counted by :class:`Tally`; the stop rules are pure (:func:`stop_reason`).

A second client plugs in by writing those five methods. For a proposal of hinges to make rigid, say: ``propose``
picks the hinges; ``attempt`` adds their constraints, re-solves warm-started from ``state`` (design.resolve's
Resolver does that for the cut loop; its solve would take the extra constraints), measures
(``Resolver.measure``) and judges: :func:`pair_verdict` undoes any round that moves the design away from its
input, so a client that accepts a bounded loss judges with its own tolerance; ``decide`` is
``retry_without_culprits(tries, retry=...)`` or a policy of its own that retries smaller subsets; ``follow``
records the bans and returns the subset; then ``run_rounds(state, client, StopRules(max_rounds, max_failures))``.
The engine itself never needs to change for it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from enum import Enum
from typing import Callable, Generic, Protocol, Sequence, TypeVar

from design.pair_metrics import PairMetrics

S = TypeVar("S")
P = TypeVar("P")
R = TypeVar("R")


class Reject(Enum):
    """Why a round was undone (the value is the report's wording)."""

    INVALID = "could not be applied"
    SOLVER_FAILED = "solver failed"
    SCREENED = "weak-form pattern overlaps"
    OVERLAP = "pattern overlaps"
    FLIPPED = "flipped faces"
    NOT_ISOMETRIC = "isometry"
    WORSE = "Hausdorff mean grew"
    THIN_PANELS = "no fewer panels vanish under their hinges"


@dataclass(frozen=True)
class RoundOutcome(Generic[S]):
    """One try of a proposal.

    Attributes
    ----------
    trial : S or None
        The state the try reached (kept or not); None when it never got that far (the proposal could not be
        applied, the solver failed).
    reasons : tuple of Reject
        Why it was undone; empty when it is kept.
    why : str
        The same in words, with figures (the report's ``reason``).
    exact : bool
        The trial reached the accepted isometry by the solver's finishers (not by a last resort far from the
        input, not screened before its exactification).
    blamed : tuple of int, or None
        Indices of the proposal's items to blame for the rejection (every item when nothing points at some);
        None when there was no trial to blame with.
    """

    trial: S | None
    reasons: tuple[Reject, ...] = ()
    why: str = ""
    exact: bool = False
    blamed: tuple[int, ...] | None = None

    @property
    def kept(self) -> bool:
        return not self.reasons and self.trial is not None

    @property
    def screened(self) -> bool:
        """Undone for its weak pattern's overlap, before its exactification."""
        return Reject.SCREENED in self.reasons

    @property
    def unexact(self) -> bool:
        """Tried all the way and not made exact (a screened try was never tried: it is neither)."""
        return not self.screened and not self.exact


@dataclass(frozen=True)
class Decision(Generic[R]):
    """The policy's word on a rejected try: ban these items of its proposal, then ``retry`` (the client's kind
    of retry; None: the round has failed), or stop the whole loop."""

    retry: R | None = None
    ban: tuple[int, ...] = ()
    stop: bool = False


class Stop(Enum):
    """Why a loop of rounds ended."""

    ROUNDS = "kept rounds at most"
    FAILURES = "rejected rounds in a row"
    TIME = "time budget spent"
    TARGET = "target met"
    EXHAUSTED = "nothing left to propose"
    POLICY = "the policy stopped it"


@dataclass(frozen=True)
class StopRules:
    """A loop stops after ``max_rounds`` kept rounds, after ``max_failures`` rejected rounds in a row, or once
    ``time_budget_s`` has passed (no new round starts then)."""

    max_rounds: int
    max_failures: int
    time_budget_s: float | None = None


@dataclass(frozen=True)
class Tally:
    """Rounds kept, and rounds rejected in a row (a kept round starts that count again)."""

    kept: int = 0
    failures: int = 0

    def after(self, kept: bool) -> Tally:
        return Tally(self.kept + 1, 0) if kept else replace(self, failures=self.failures + 1)


def stop_reason(tally: Tally, rules: StopRules, elapsed_s: float) -> Stop | None:
    """Whether the stop rules end the loop before its next round, and why."""
    if tally.kept >= rules.max_rounds:
        return Stop.ROUNDS
    if tally.failures >= rules.max_failures:
        return Stop.FAILURES
    if rules.time_budget_s is not None and elapsed_s > rules.time_budget_s:
        return Stop.TIME
    return None


Tries = Sequence[tuple[P, RoundOutcome[S]]]


class RoundClient(Protocol[S, P, R]):
    """What a client of the engine implements (module docstring)."""

    def target_met(self, state: S) -> bool: ...

    def propose(self, state: S) -> P | None: ...

    def attempt(self, state: S, proposal: P) -> RoundOutcome[S]: ...

    def decide(self, state: S, tries: Tries) -> Decision[R]: ...

    def follow(self, state: S, tries: Tries, decision: Decision[R]) -> P | None: ...


@dataclass(frozen=True)
class RoundResult(Generic[S]):
    """A round: its last outcome (the kept one, if any), every try, and whether the policy stopped the loop."""

    outcome: RoundOutcome[S]
    tries: tuple
    stopped: bool = False


@dataclass(frozen=True)
class RoutineResult(Generic[S]):
    """A loop of rounds: the state of its last kept round (the start if none), why it stopped, its tally."""

    state: S
    stop: Stop
    tally: Tally


def run_round(state: S, proposal: P, client: RoundClient) -> RoundResult[S]:
    """One round from ``state``: ``proposal``, then the retries the client's decisions ask for (module
    docstring)."""
    tries = []
    while True:
        outcome = client.attempt(state, proposal)
        tries.append((proposal, outcome))
        if outcome.kept:
            return RoundResult(outcome, tuple(tries))
        decision = client.decide(state, tuple(tries))
        proposal = client.follow(state, tuple(tries), decision)
        if decision.stop:
            return RoundResult(outcome, tuple(tries), stopped=True)
        if proposal is None:
            return RoundResult(outcome, tuple(tries))


def run_rounds(state: S, client: RoundClient, rules: StopRules, *, started_s: float | None = None,
               clock: Callable[[], float] = time.perf_counter) -> RoutineResult[S]:
    """Rounds from ``state`` until the rules, the target, the proposals or the policy stop them.

    ``started_s``: the ``clock()`` reading the time budget counts from (default: now).
    """
    started_s = clock() if started_s is None else started_s
    tally = Tally()
    while True:
        stop = stop_reason(tally, rules, clock() - started_s)
        if stop is None and client.target_met(state):
            stop = Stop.TARGET
        if stop is not None:
            return RoutineResult(state, stop, tally)
        proposal = client.propose(state)
        if proposal is None:
            return RoutineResult(state, Stop.EXHAUSTED, tally)
        result = run_round(state, proposal, client)
        if result.stopped:
            return RoutineResult(state, Stop.POLICY, tally)
        tally = tally.after(result.outcome.kept)
        if result.outcome.kept:
            state = result.outcome.trial


def retry_without_culprits(tries: Tries, retry: R) -> Decision[R]:
    """The plain policy: after a round's first try, ban the items it blames and ``retry`` the others once; after
    a retry, ban what it blames and give the round up."""
    _, outcome = tries[-1]
    blamed = outcome.blamed or ()
    if len(tries) == 1:
        return Decision(retry=retry, ban=blamed)
    return Decision(ban=blamed)


def pair_verdict(before: PairMetrics, after: PairMetrics, accept_tol: float,
                 undo_overlaps: bool = True) -> tuple[tuple[Reject, ...], str]:
    """Why a round from a design with figures ``before`` to one with ``after`` must be undone (nothing: kept).

    Undone when the pattern overlaps (if ``undo_overlaps``), has flipped faces, or is not isometric: beyond
    ``accept_tol``, or, from a design that was itself not isometric, less isometric than before (a round that
    gets closer is progress there); or when its Hausdorff mean grew from an isometric design (from one that is
    not, the weak form's stretch is no reference).
    """
    reasons, words = [], []
    if after.overlaps and undo_overlaps:
        reasons.append(Reject.OVERLAP)
        words.append(f"pattern overlaps ({len(after.overlap_pairs)} face pairs)")
    if after.flipped_faces:
        reasons.append(Reject.FLIPPED)
        words.append(f"{after.flipped_faces} flipped faces")
    was_isometric = before.iso_rel_max <= accept_tol
    if after.iso_rel_max > (accept_tol if was_isometric else before.iso_rel_max):
        reasons.append(Reject.NOT_ISOMETRIC)
        words.append(f"isometry {after.iso_rel_max:.1e}")
    if after.hausdorff_mean > before.hausdorff_mean and was_isometric:
        reasons.append(Reject.WORSE)
        words.append("Hausdorff mean grew")
    return tuple(reasons), "; ".join(words)
