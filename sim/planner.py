"""The plate's motion on the simulated Z axis: a queue of moves in physical heights, each starting and ending at
rest (no junction blending), and where the plate rests between them."""

from __future__ import annotations

from dataclasses import dataclass

from sim.firmware_config import FirmwareConfig
from sim.motion import Profile, trapezoid


@dataclass
class Move:
    t0: float
    z0_mm: float  # physical
    z1_mm: float
    profile: Profile

    @property
    def t1(self) -> float:
        return self.t0 + self.profile.duration_s

    def z_at(self, t: float) -> float:
        s = self.profile.travelled_mm(t - self.t0)
        return self.z0_mm + s if self.z1_mm >= self.z0_mm else self.z0_mm - s


class Planner:
    """Moves queued on the Z axis, in physical heights (what the plate does, whatever the firmware believes).

    Parameters
    ----------
    config : FirmwareConfig
        The axis: its travel, feed and acceleration limits, steps per mm, planner depth.
    """

    def __init__(self, config: FirmwareConfig):
        self.config = config
        self.rest_mm = config.start_z_mm  # where the plate rests before the first move, and after the last pruned
        self.moves: list[Move] = []

    def z_at(self, t: float) -> float:
        """The plate's height at ``t``."""
        z = self.rest_mm
        for m in self.moves:
            if t < m.t0:
                break
            z = m.z_at(t)
        return z

    def end(self, now: float) -> float:
        """When the last queued move ends (``now`` if none is left)."""
        return max([now] + [m.t1 for m in self.moves])

    def last_z_mm(self) -> float:
        """Where the plate will rest once every queued move has run."""
        return self.moves[-1].z1_mm if self.moves else self.rest_mm

    def prune(self, now: float) -> None:
        """Forget the moves that ended by ``now``."""
        while self.moves and self.moves[0].t1 <= now:
            self.rest_mm = self.moves.pop(0).z1_mm

    def moving(self, t: float) -> bool:
        return any(m.t0 <= t < m.t1 for m in self.moves)

    def abort(self, t: float) -> None:
        """Stop where the plate is at ``t``: every queued move is dropped."""
        z = self.z_at(t)
        self.moves.clear()
        self.rest_mm = z

    def plan(self, target_mm: float, feed_mm_s: float, now: float) -> tuple[float, Move | None]:
        """Queue a move to a physical height (clamped to the mechanical limits: an unhomed move stalls there).

        Returns
        -------
        (float, Move or None)
            When the move's ``ok`` may go (a planner slot is free), and the move (None: less than a step).
        """
        self.prune(now)
        target_mm = min(max(target_mm, self.config.z_min_mm), self.config.z_max_mm)
        z0 = self.last_z_mm()
        ok_at = now
        if len(self.moves) >= self.config.planner_slots:
            ok_at = self.moves[len(self.moves) - self.config.planner_slots].t1
        if abs(target_mm - z0) < 0.5 / self.config.steps_per_mm:
            return ok_at, None  # Marlin drops a move of no whole step
        prof = trapezoid(target_mm - z0, min(feed_mm_s, self.config.z_max_feedrate_mm_s), self.config.z_accel_mm_s2)
        move = Move(max(now, self.end(now)), z0, target_mm, prof)
        self.moves.append(move)
        return ok_at, move

    def home(self, now: float) -> Move:
        """Queue the homing move: down to ``z_min_mm`` at the homing feed, after every queued move."""
        start = self.end(now)
        z0 = self.z_at(start)
        prof = trapezoid(z0 - self.config.z_min_mm, self.config.homing_feedrate_mm_s, self.config.z_accel_mm_s2)
        move = Move(start, z0, self.config.z_min_mm, prof)
        self.moves.append(move)
        return move
