"""Where a print run is: the phases the session and the runner go through (a stop records its phase's value)."""

from __future__ import annotations

import enum


class Phase(enum.Enum):
    CONNECTING = "connecting"  # the session opens the port and handshakes
    PREPARING = "preparing"  # the Z stage's preparation (absolute mode, ...)
    CHECKING_RESUME = "checking resume"  # a resume compares the board's position with the journal's
    IDLE = "idle"  # the runner, before its first layer
    PAUSED = "paused"  # between layers, until the operator resumes
    OPERATOR = "operator"  # the operator's step before a layer
    HOMING = "homing"
    MOVING = "moving"
    VERIFYING = "verifying"  # reading the position after the move
    EXPOSING = "exposing"
    CHECKING = "checking"  # reading the position after the exposure
    LAYER_DONE = "layer_done"
    DONE = "done"

    @property
    def moves(self) -> bool:
        """Whether the stage may be moving in this phase."""
        return self in (Phase.HOMING, Phase.MOVING)
