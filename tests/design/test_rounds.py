"""The round engine (design.rounds): stop rules, counting, the order of a round's tries, the usual verdict.

The client here is made up: its state is the list of items kept so far, a proposal a tuple of items, and each
try's outcome comes from a script. That is how a second outer loop plugs in (design.rounds' docstring).
"""

from dataclasses import dataclass, field

import numpy as np
import pytest

from design.rounds import (Decision, Reject, RoundOutcome, Stop, StopRules, Tally, pair_verdict,
                           retry_without_culprits, run_round, run_rounds, stop_reason)
from tests.conftest import figures


@dataclass
class Scripted:
    """A client whose proposals are numbered rounds of items, judged by ``verdict(items) -> (kept, blamed)``."""

    verdict: object
    size: int = 2
    rounds: int = 0
    tried: list = field(default_factory=list)
    banned: set = field(default_factory=set)
    goal: int | None = None
    last: int | None = None

    def target_met(self, state):
        return self.goal is not None and len(state) >= self.goal

    def propose(self, state):
        if self.last is not None and self.rounds >= self.last:
            return None
        self.rounds += 1
        items = tuple(f"{self.rounds}{chr(97 + k)}" for k in range(self.size))
        return tuple(i for i in items if i not in self.banned) or None

    def attempt(self, state, proposal):
        self.tried.append(proposal)
        kept, blamed = self.verdict(proposal)
        if kept:
            return RoundOutcome(trial=state + list(proposal))
        return RoundOutcome(trial=state + list(proposal), reasons=(Reject.OVERLAP,), why="overlaps", blamed=blamed)

    def decide(self, state, tries):
        return retry_without_culprits(tries, retry="rest")

    def follow(self, state, tries, decision):
        proposal, _ = tries[-1]
        self.banned |= {proposal[i] for i in decision.ban}
        if decision.retry is None:
            return None
        rest = tuple(x for i, x in enumerate(proposal) if i not in decision.ban)
        return rest or None


def test_a_rejected_round_bans_its_culprit_and_keeps_the_others():
    # a proposal holding 'b' is rejected, and blames 'b'
    client = Scripted(lambda items: (not any(i.endswith("b") for i in items),
                                     tuple(k for k, i in enumerate(items) if i.endswith("b"))))
    out = run_rounds([], client, StopRules(max_rounds=2, max_failures=1))
    assert client.tried == [("1a", "1b"), ("1a",), ("2a", "2b"), ("2a",)]
    assert out.state == ["1a", "2a"] and out.stop is Stop.ROUNDS and out.tally == Tally(kept=2, failures=0)
    assert client.banned == {"1b", "2b"}


def test_a_loop_stops_after_max_failures_rejected_rounds_in_a_row():
    """A kept round starts the count of rejected rounds again: kept only in rounds 2, 4 and 6, a loop allowed
    2 failures goes on through round 8 (rejected with 7), where counting every rejection would stop at round 3."""
    kept_rounds = {2, 4, 6}
    client = Scripted(lambda items: (int(items[0][:-1]) in kept_rounds, None), size=1)
    out = run_rounds([], client, StopRules(max_rounds=8, max_failures=2))
    assert client.rounds == 8 and out.state == ["2a", "4a", "6a"]
    assert out.stop is Stop.FAILURES and out.tally == Tally(kept=3, failures=2)


def test_a_loop_stops_at_its_target_when_nothing_is_left_or_when_its_time_is_spent():
    client = Scripted(lambda items: (True, None), size=1, goal=3)
    out = run_rounds([], client, StopRules(max_rounds=10, max_failures=1))
    assert out.stop is Stop.TARGET and out.state == ["1a", "2a", "3a"]
    client = Scripted(lambda items: (True, None), size=1, last=2)
    out = run_rounds([], client, StopRules(max_rounds=10, max_failures=1))
    assert out.stop is Stop.EXHAUSTED and out.state == ["1a", "2a"]
    # a clock read once a round, 10 s later each time: a budget of 25 s lets rounds start at 0, 10 and 20 s
    t = iter(range(0, 1000, 10))
    client = Scripted(lambda items: (True, None), size=1)
    out = run_rounds([], client, StopRules(max_rounds=10, max_failures=1, time_budget_s=25.0), started_s=0.0,
                     clock=lambda: float(next(t)))
    assert out.stop is Stop.TIME and out.state == ["1a", "2a", "3a"]


@pytest.mark.parametrize("tally, elapsed, stop", [
    (Tally(0, 0), 0.0, None),
    (Tally(3, 0), 0.0, Stop.ROUNDS),
    (Tally(1, 2), 0.0, Stop.FAILURES),
    (Tally(1, 1), 100.0, Stop.TIME),
    (Tally(3, 2), 100.0, Stop.ROUNDS),   # the rules in their order
])
def test_stop_rules(tally, elapsed, stop):
    assert stop_reason(tally, StopRules(max_rounds=3, max_failures=2, time_budget_s=50.0), elapsed) is stop


def test_a_policy_that_stops_ends_the_loop_where_it_was():
    class Stopping(Scripted):
        def decide(self, state, tries):
            return Decision(stop=True)

    client = Stopping(lambda items: (items[0].startswith("1"), None))
    out = run_rounds([], client, StopRules(max_rounds=5, max_failures=5))
    assert out.stop is Stop.POLICY and out.state == ["1a", "1b"] and out.tally == Tally(kept=1)
    assert client.tried == [("1a", "1b"), ("2a", "2b")]


def test_a_round_tries_what_its_decisions_ask_for_until_one_is_kept():
    # every try holding 'b' or 'c' fails and blames both: the policy's one retry is 'a' alone
    client = Scripted(lambda items: (items == ("1a",), tuple(k for k, i in enumerate(items) if i[-1] in "bc")),
                      size=3)
    result = run_round([], ("1a", "1b", "1c"), client)
    assert result.outcome.kept and result.outcome.trial == ["1a"] and not result.stopped
    assert [p for p, _ in result.tries] == [("1a", "1b", "1c"), ("1a",)]
    # a retry that fails too ends the round, its culprits banned
    client = Scripted(lambda items: (False, (0,)), size=2)
    result = run_round([], ("1a", "1b"), client)
    assert not result.outcome.kept and len(result.tries) == 2 and client.banned == {"1a", "1b"}


def test_the_usual_verdict():
    ok = figures(hausdorff_mean=1.0)
    assert pair_verdict(ok, figures(hausdorff_mean=0.9), 1e-3) == ((), "")
    reasons, why = pair_verdict(ok, figures(hausdorff_mean=1.1, iso_rel_max=2e-3, flipped_faces=2,
                                            overlap_area=0.5, overlapping_face_pairs=[[0, 1], [2, 3]]), 1e-3)
    assert reasons == (Reject.OVERLAP, Reject.FLIPPED, Reject.NOT_ISOMETRIC, Reject.WORSE)
    assert why == "pattern overlaps (2 face pairs); 2 flipped faces; isometry 2.0e-03; Hausdorff mean grew"
    # overlaps allowed (the benchmark's unchecked baseline)
    assert pair_verdict(ok, figures(overlap_area=0.5), 1e-3, undo_overlaps=False) == ((), "")
    # from a design that is not isometric, a round closer to isometric is progress, even farther from the input
    loose = figures(iso_rel_max=5e-2, hausdorff_mean=1.0)
    assert pair_verdict(loose, figures(iso_rel_max=2e-2, hausdorff_mean=1.5), 1e-3) == ((), "")
    assert pair_verdict(loose, figures(iso_rel_max=6e-2), 1e-3)[0] == (Reject.NOT_ISOMETRIC,)


def test_an_outcome_says_whether_it_was_tried_all_the_way():
    screened = RoundOutcome(trial="t", reasons=(Reject.SCREENED,))
    assert screened.screened and not screened.unexact and not screened.kept
    failed = RoundOutcome(trial=None, reasons=(Reject.SOLVER_FAILED,))
    assert failed.unexact and not failed.kept
    kept = RoundOutcome(trial="t", exact=True)
    assert kept.kept and not kept.unexact
    assert retry_without_culprits([(("x",), failed)], retry="r") == Decision(retry="r", ban=())
    assert np.array_equal(figures(overlapping_face_pairs=[[1, 2]]).overlap_pairs, [[1, 2]])
