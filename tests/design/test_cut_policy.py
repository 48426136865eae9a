"""The cut loop's policy (design.cut_policy): what follows a rejected round, from made-up outcomes.

First the pure rules (``decide``); then the same rules as the round engine runs them, with the cut loop's own
client (design.cut_round.CutRounds) whose search and tries are scripted: the decisions and what follows them
(bans, strikes, retries) are the real ones.
"""

from dataclasses import dataclass, field

import numpy as np

from design.cut_policy import CutProposal, CutRetry, decide
from design.cut_round import CutRounds, CutState, RoundLog
from design.cut_search import CutCandidate, CutKind, Routine
from design.kirigami import CutParameters
from design.mesh import Mesh
from design.optimize import DesignParameters
from design.resolve import Resolver
from design.rounds import Decision, Reject, RoundOutcome, StopRules, run_rounds
from tests.conftest import figures, grid_mesh

INTERIOR, BOUNDARY = CutKind.INTERIOR, CutKind.BOUNDARY


def cut(kind, path):
    return CutCandidate(kind=kind, path=np.array(path), input_path=np.array(path), length=0.1)


def rejected(trial=True, screened=False, exact=True, blamed=None):
    reasons = (Reject.SCREENED,) if screened else (Reject.OVERLAP,)
    return RoundOutcome(trial="trial" if trial else None, reasons=reasons if trial else (Reject.SOLVER_FAILED,),
                        exact=exact and not screened and trial, blamed=blamed if trial else None)


def first(routine, *cuts):
    return CutProposal(routine, tuple(cuts))


SLIT, EDGE = cut(INTERIOR, [1, 2]), cut(BOUNDARY, [3, 4])


def test_a_rejected_round_bans_what_it_blames_and_tries_the_rest():
    p = first(Routine.A, SLIT, cut(INTERIOR, [5, 6]))
    assert decide([(p, rejected(blamed=(1,)))], start_warm=True, glue_slits=False) == \
        Decision(retry=CutRetry.WITHOUT_CULPRITS, ban=(1,))
    # no trial to blame with (the solver failed): every cut of the round is to blame
    assert decide([(p, rejected(trial=False))], start_warm=True, glue_slits=False) == \
        Decision(retry=CutRetry.WITHOUT_CULPRITS, ban=(0, 1))
    # a retry that fails too bans what it blames and ends the round
    retry = CutProposal(Routine.A, (SLIT,), CutRetry.WITHOUT_CULPRITS)
    tries = [(p, rejected(blamed=(1,))), (retry, rejected(blamed=(0,)))]
    assert decide(tries, start_warm=True, glue_slits=False) == Decision(ban=(0,))
    tries[-1] = (retry, rejected(trial=False))
    assert decide(tries, start_warm=True, glue_slits=False) == Decision()


def test_routine_a_stops_when_interior_cuts_cannot_make_a_flow_design_exact():
    p = first(Routine.A, SLIT)
    unexact = rejected(exact=False, blamed=(0,))
    assert decide([(p, unexact)], start_warm=False, glue_slits=False) == Decision(stop=True)
    # from an exact design, or a round screened before it was tried, or one made exact but undone otherwise:
    # the round's cuts are blamed as usual
    for start_warm, outcome in ((True, unexact), (False, rejected(screened=True, blamed=(0,))),
                                (False, rejected(exact=True, blamed=(0,)))):
        assert decide([(p, outcome)], start_warm=start_warm, glue_slits=False) == \
            Decision(retry=CutRetry.WITHOUT_CULPRITS, ban=(0,))


def test_a_mixed_round_of_b_is_retried_from_the_boundary():
    mixed = first(Routine.B, EDGE, SLIT)
    # not made exact: its boundary cuts alone
    d = decide([(mixed, rejected(exact=False, blamed=(0, 1)))], start_warm=True, glue_slits=False)
    assert d == Decision(retry=CutRetry.BOUNDARY_ONLY, ban=(0, 1)) and d.retry.slit_strike
    # its weak pattern overlaps at its slit: a new search, every pick from the boundary
    d = decide([(mixed, rejected(screened=True, blamed=(1,)))], start_warm=True, glue_slits=False)
    assert d == Decision(retry=CutRetry.FROM_BOUNDARY, ban=(1,)) and d.retry.slit_strike
    # ... but at its boundary cut only: the usual retry
    assert decide([(mixed, rejected(screened=True, blamed=(0,)))], start_warm=True, glue_slits=False) == \
        Decision(retry=CutRetry.WITHOUT_CULPRITS, ban=(0,))
    # a round of boundary cuts only, or of routine A, is no mixed round
    for p in (first(Routine.B, EDGE, cut(BOUNDARY, [7, 8])), first(Routine.A, SLIT, cut(INTERIOR, [7, 8]))):
        d = decide([(p, rejected(exact=False, blamed=(0,)))], start_warm=True, glue_slits=False)
        assert d.retry is CutRetry.WITHOUT_CULPRITS and not d.retry.slit_strike


def test_slits_whose_sides_cross_are_tried_again_closed_in_the_pattern():
    p = first(Routine.A, SLIT)
    screened = rejected(screened=True, blamed=(0,))
    assert decide([(p, screened)], start_warm=True, glue_slits=True) == Decision(retry=CutRetry.GLUED)
    assert decide([(p, screened)], start_warm=True, glue_slits=False).retry is CutRetry.WITHOUT_CULPRITS
    # closed already: blamed as a first try is
    glued = CutProposal(Routine.A, (SLIT.closed_in_pattern(),), CutRetry.GLUED)
    assert decide([(p, screened), (glued, screened)], start_warm=True, glue_slits=True) == \
        Decision(retry=CutRetry.WITHOUT_CULPRITS, ban=(0,))
    assert SLIT.closed_in_pattern().glued and not EDGE.closed_in_pattern().glued


# ---- the policy as the engine runs it ----------------------------------------------------------------------
V, F = grid_mesh(21, 21, size=2.0)
MESH = Mesh(V, F)


@dataclass
class FakeSearch:
    """The candidate search's part the client uses, scripted: round k offers ``kinds`` cuts at 100 k, 100 k + 1,
    ... (``slits=False``: all from the boundary); banned cuts are not offered again as the same kind."""

    kinds: tuple
    rounds: int = 0
    banned: set = field(default_factory=set)
    slit_failures: int = 0

    def candidates(self, st, routine, slits=True):
        self.rounds += slits
        out = [cut(INTERIOR if kind == "interior" and slits else BOUNDARY, [100 * self.rounds + k, k])
               for k, kind in enumerate(self.kinds)]
        return [c for c in out if (c.kind, tuple(c.input_path)) not in self.banned]

    def ban(self, cands):
        self.banned |= {(c.kind, tuple(c.input_path)) for c in cands}


@dataclass
class Scripted:
    """The cut loop's client (real decide and follow) with its tries decided by ``verdict(cuts) -> outcome``."""

    rounds: CutRounds
    verdict: object
    tried: list = field(default_factory=list)

    def target_met(self, st):
        return self.rounds.target_met(st)

    def propose(self, st):
        return self.rounds.propose(st)

    def attempt(self, st, proposal):
        self.tried.append([(c.kind.value, int(c.path[0]), c.glued) for c in proposal.cuts])
        return self.verdict(st, proposal.cuts)

    def decide(self, st, tries):
        return self.rounds.decide(st, tries)

    def follow(self, st, tries, decision):
        return self.rounds.follow(st, tries, decision)


def client(routine, kinds, verdict, **cut_kw):
    search = FakeSearch(kinds)
    rounds = CutRounds(routine, search, Resolver(MESH), DesignParameters(), CutParameters(**cut_kw), eps=0.0,
                       record=RoundLog())
    return Scripted(rounds, verdict), search


def start(warm=True):
    return CutState(F=F, source=np.arange(len(V)), P=V[:, :2], X=V, metrics=figures(), max_error=1.0, warm=warm)


def after(st, cuts):
    return CutState(F=st.F, source=st.source, P=st.P, X=st.X, metrics=st.metrics, max_error=st.max_error / 2,
                    cuts=st.cuts + tuple(c.record() for c in cuts))


def test_a_round_with_one_bad_cut_keeps_the_others():
    """A round undone for one cut's overlap is tried again at once without it, and the bad cut is banned."""
    def verdict(st, cuts):
        bad = [i for i, c in enumerate(cuts) if c.path[1] == 1]
        return RoundOutcome(after(st, cuts), (Reject.OVERLAP,), blamed=tuple(bad)) if bad else \
            RoundOutcome(after(st, cuts), exact=True)

    c, search = client(Routine.A, ("interior", "interior"), verdict, max_rounds=1, max_failures=1)
    out = run_rounds(start(), c, StopRules(1, 1))
    assert c.tried == [[("interior", 100, False), ("interior", 101, False)], [("interior", 100, False)]]
    assert [r.vertices for r in out.state.cuts] == [(100, 0)]
    assert search.banned == {(INTERIOR, (101, 1))}


def test_a_failed_mixed_round_is_tried_again_with_its_boundary_cuts_alone():
    # anything with a slit is not made exact; boundary cuts alone are kept
    def verdict(st, cuts):
        if any(c.is_slit for c in cuts):
            return RoundOutcome(after(st, cuts), (Reject.NOT_ISOMETRIC,), blamed=(0, 1, 2))
        return RoundOutcome(after(st, cuts), exact=True)

    c, search = client(Routine.B, ("boundary", "interior", "boundary"), verdict)
    out = run_rounds(start(), c, StopRules(1, 1))
    assert c.tried == [[("boundary", 100, False), ("interior", 101, False), ("boundary", 102, False)],
                       [("boundary", 100, False), ("boundary", 102, False)]]
    assert len(out.state.cuts) == 2 and search.slit_failures == 1


def test_routine_a_from_a_flow_design_stops_at_its_first_failed_round():
    def verdict(st, cuts):  # never made exact
        return RoundOutcome(after(st, cuts), (Reject.NOT_ISOMETRIC,), exact=False, blamed=(0,))

    for warm, rounds in ((False, 1), (True, 3)):
        c, search = client(Routine.A, ("interior", "interior"), verdict)
        out = run_rounds(start(warm), c, StopRules(max_rounds=4, max_failures=3))
        # from a design only the isometric flow made exact, one failed round ends routine A and bans nothing;
        # from an exact design, it uses its whole failure budget
        assert search.rounds == rounds and out.state.cuts == ()
        assert bool(search.banned) == warm


def test_mixed_rounds_broken_by_their_slits_are_strikes_and_are_cut_from_the_boundary():
    """A screened mixed round that blames its slit is retried with every pick cut from the boundary, the slit's
    own pick included (as the baseline would cut it), and counts as a strike against slits."""
    def verdict(st, cuts):
        slit = [i for i, c in enumerate(cuts) if c.is_slit]
        if slit:
            return RoundOutcome(after(st, cuts), (Reject.SCREENED,), blamed=tuple(slit))
        return RoundOutcome(after(st, cuts), exact=True)

    c, search = client(Routine.B, ("boundary", "interior"), verdict)
    out = run_rounds(start(), c, StopRules(max_rounds=2, max_failures=2))
    assert search.slit_failures == 2
    assert c.tried == [[("boundary", 100, False), ("interior", 101, False)],
                       [("boundary", 100, False), ("boundary", 101, False)],
                       [("boundary", 200, False), ("interior", 201, False)],
                       [("boundary", 200, False), ("boundary", 201, False)]]
    assert len(out.state.cuts) == 4


def test_a_round_whose_slits_overlap_is_kept_closed_in_the_pattern():
    def verdict(st, cuts):
        if any(c.is_slit and not c.glued for c in cuts):
            return RoundOutcome(after(st, cuts), (Reject.SCREENED,), blamed=(0,))
        return RoundOutcome(after(st, cuts), exact=True)

    for glue in (True, False):
        c, _ = client(Routine.A, ("interior",), verdict, glue_slits=glue)
        out = run_rounds(start(), c, StopRules(max_rounds=1, max_failures=1))
        if glue:
            assert c.tried == [[("interior", 100, False)], [("interior", 100, True)]]
            assert [r.as_dict() for r in out.state.cuts] == [
                dict(type="interior", vertices=[100, 0], length=0.1, closed_in_pattern=True)]
        else:
            assert c.tried == [[("interior", 100, False)]]
            assert out.state.cuts == ()
