"""The cut loop's policy: what follows a rejected round, as a pure function of the round's tries.

:func:`decide` answers the round engine's question (design.rounds: ``decide(state, tries)``) for the cut loop. The
rules, in order, for a round's first try (or its retry with the slits closed):

1. With ``glue_slits``, a first try undone for its weak pattern's overlap, with slits still open, is tried again
   at once with its slits closed in the pattern (:attr:`CutRetry.GLUED`): their sides cross in the pattern, and
   closed there they open in the fold instead. Nothing is banned.
2. Routine A from a design exact only through the isometric flow (the surface does not fold without cuts) stops
   at its first round that could not be made exact either: slits relieve hyperbolic excess, not the elliptic
   deficit that blocks the exactification, and routine B comes next. Nothing is banned: a pattern that is not
   exact overlaps anywhere, which blames no cut in particular, and B may well cut there from the boundary.
3. Otherwise the cuts the try blames (every cut when it never got a trial) are banned, and:
   - a mixed round of B (slits and boundary cuts) that could not be made exact is tried again with its boundary
     cuts alone (:attr:`CutRetry.BOUNDARY_ONLY`): on a mostly elliptic surface they are what lets the
     exactification succeed at all, and its slits come back in later rounds, from an exact design;
   - a mixed round of B whose weak pattern overlaps at a blamed slit is tried again with a new search that cuts
     every pick from the boundary (:attr:`CutRetry.FROM_BOUNDARY`), the slit's own pick included, as the
     boundary-only baseline would cut it;
   - each of those two counts as a strike against slits (design.cut_search: ``slit_strikes``);
   - any other round is tried again with the cuts not to blame (:attr:`CutRetry.WITHOUT_CULPRITS`), if any.

A retry that is rejected too bans what it blames and ends the round, which counts as one rejected round.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import Sequence

from design.cut_search import CutCandidate, CutKind, Routine
from design.rounds import Decision, RoundOutcome


class CutRetry(Enum):
    """How a rejected cut round is tried again at once."""

    GLUED = "the same cuts, slits closed in the pattern"
    WITHOUT_CULPRITS = "the cuts not to blame"
    BOUNDARY_ONLY = "the round's boundary cuts alone"
    FROM_BOUNDARY = "a new search, every pick cut from the boundary"

    @property
    def slit_strike(self) -> bool:
        """Whether a retry of this kind counts against slits (the mixed round's slits broke it)."""
        return self in (CutRetry.BOUNDARY_ONLY, CutRetry.FROM_BOUNDARY)


@dataclass(frozen=True)
class CutProposal:
    """The cuts one try of a round opens, by ``routine``; ``retry``: how the try came about (None for a round's
    first)."""

    routine: Routine
    cuts: tuple[CutCandidate, ...]
    retry: CutRetry | None = None

    @property
    def kinds(self) -> frozenset[CutKind]:
        return frozenset(c.kind for c in self.cuts)


def decide(tries: Sequence[tuple[CutProposal, RoundOutcome]], *, start_warm: bool,
           glue_slits: bool) -> Decision[CutRetry]:
    """What follows the last of ``tries`` (rejected); see the module docstring.

    Parameters
    ----------
    tries : sequence of (CutProposal, RoundOutcome)
        The round's tries so far, in order.
    start_warm : bool
        The state the round starts from was made exact by the finishers (not only by the isometric flow).
    glue_slits : bool
        Slits undone for their weak pattern's overlap are tried again closed in the pattern.
    """
    proposal, outcome = tries[-1]
    if proposal.retry not in (None, CutRetry.GLUED):
        return Decision(ban=outcome.blamed or ())
    if (proposal.retry is None and glue_slits and outcome.screened
            and any(c.is_slit and not c.glued for c in proposal.cuts)):
        return Decision(retry=CutRetry.GLUED)
    if proposal.routine is Routine.A and outcome.unexact and not start_warm:
        return Decision(stop=True)
    bad = outcome.blamed if outcome.blamed is not None else tuple(range(len(proposal.cuts)))
    slit_blamed = outcome.screened and any(proposal.cuts[i].is_slit for i in bad)
    mixed = proposal.kinds == {CutKind.BOUNDARY, CutKind.INTERIOR}
    if proposal.routine is Routine.B and mixed and outcome.unexact:
        return Decision(retry=CutRetry.BOUNDARY_ONLY, ban=bad)
    if proposal.routine is Routine.B and mixed and slit_blamed:
        return Decision(retry=CutRetry.FROM_BOUNDARY, ban=bad)
    return Decision(retry=CutRetry.WITHOUT_CULPRITS, ban=bad)
