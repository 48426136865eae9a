"""The simulated firmware's G-code commands: one method each, and the table that dispatches to them.

:class:`GcodeCommands` is mixed into :class:`sim.firmware.Firmware`, whose state the commands change; each
returns a :class:`Result` that says when and how the command finishes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

from sim.board_state import BoardState
from sim.ledger import to_um as _um


@dataclass
class Result:
    """How a command finishes: at ``done_at`` (None: now), ``report()`` gives its answer, sent where ``report_at``
    says ("before" the ok, on the "ok_line" when it is one line, else before it, or "after" the ok),
    ``ok_data`` is appended to the ok line, ``ok=False`` sends no ok at all (nor an answer on the ok line)."""

    done_at: float | None = None
    report: Callable[[], list[str]] | None = None
    report_at: str = "before"
    ok_data: str = ""
    ok: bool = True
    finish: Callable[[], None] | None = None
    lines_before: list[str] = field(default_factory=list)


class GcodeCommands:
    """The commands (``_cmd_*``) and their table (``_HANDLERS``, by code); see :class:`sim.firmware.Firmware`."""

    def _cmd_move(self, w) -> Result:
        if w.get("F") is not None and w["F"] > 0:
            self.feed_mm_s = float(w["F"]) / 60.0
        if "Z" not in w or w["Z"] is None:
            return Result()
        if self.config.require_homing and not self.homed:
            return Result(lines_before=[self.dialect.home_first])
        target = float(w["Z"]) + (self.belief_z_mm if self.relative else 0.0)
        if self.homed:  # software endstops apply to a homed axis
            target = min(max(target, self.config.z_min_mm), self.config.z_max_mm)
        self.belief_z_mm = target
        return Result(done_at=self._plan(target + self._offset_mm, self.feed_mm_s))

    def _cmd_home(self, w) -> Result:
        move = self.planner.home(self.now())

        def homed():
            self.planner.prune(self.now())
            self.homed = True
            self.belief_z_mm = self.config.z_min_mm
            self._offset_mm = 0.0
            self.ledger.add(self.now(), "homed", _um(self.config.z_min_mm))
        return Result(done_at=move.t1, finish=homed)

    def _cmd_dwell(self, w) -> Result:
        dwell = 0.0
        if w.get("P") is not None:
            dwell = float(w["P"]) / 1000.0
        if w.get("S") is not None:
            dwell = float(w["S"])
        return Result(done_at=self.planner.end(self.now()) + max(0.0, dwell))

    def _cmd_sync(self, w) -> Result:
        return Result(done_at=self.planner.end(self.now()))

    def _cmd_m114(self, w) -> Result:
        def report():
            z = self.belief_z_mm
            return [self.dialect.m114.format(z=z + 0.0, count=int(round(z * self.config.steps_per_mm)))]
        return Result(done_at=self.planner.end(self.now()), report=report, report_at=self.dialect.position_at)

    def _cmd_m105(self, w) -> Result:
        return Result(report=lambda: [self.dialect.temps], report_at=self.dialect.temps_at)

    def _cmd_light_on(self, w) -> Result:
        s = w.get("S")
        self._light(255 if s is None else int(s))
        return Result()

    def _cmd_light_off(self, w) -> Result:
        self._light(0)
        return Result()

    def _cmd_m110(self, w) -> Result:
        if w.get("N") is not None:
            self.last_n = int(w["N"])
        return Result()

    def _cmd_m112(self, w) -> Result:
        self.kill()
        return Result(ok=False)

    def _cmd_m113(self, w) -> Result:
        if w.get("S") is not None:
            self.keepalive_s = max(0.0, min(60.0, float(w["S"])))
            return Result()
        return Result(lines_before=[f"echo:M113 S{self.keepalive_s:g}"])

    def _cmd_m155(self, w) -> Result:
        """Temperature auto-report every S seconds (0 stops it): lines a host must not take for replies."""
        if self._autoreport_ev is not None:
            self.clock.cancel(self._autoreport_ev)
            self._autoreport_ev = None
        period = 0.0 if w.get("S") is None else max(0.0, min(60.0, float(w["S"])))
        if period > 0:
            def report():
                self._emit(" " + self.dialect.temps)
                self._autoreport_ev = self._at(self.now() + period, report)
            self._autoreport_ev = self._at(self.now() + period, report)
        return Result()

    def _cmd_m115(self, w) -> Result:
        return Result(report=lambda: list(self.dialect.m115), report_at=self.dialect.info_at)

    def _cmd_m999(self, w) -> Result:
        if self.state in (BoardState.KILLED, BoardState.STOPPED):
            self.ledger.add(self.now(), "restart", _um(self.phys_z_mm()))
            self.state = BoardState.RUNNING
        return Result(lines_before=[self.dialect.resend.format(n=self.last_n + 1)] if self.dialect.resend else [])

    def _cmd_g90(self, w) -> Result:
        self.relative = False
        return Result()

    def _cmd_g91(self, w) -> Result:
        self.relative = True
        return Result()

    def _cmd_g92(self, w) -> Result:
        if w.get("Z") is not None:
            end_phys = self.planner.last_z_mm()
            self.belief_z_mm = float(w["Z"])
            self._offset_mm = end_phys - self.belief_z_mm
        return Result()

    def _cmd_noop(self, w) -> Result:
        return Result()

    def _plan(self, target_phys_mm: float, feed_mm_s: float) -> float:
        """Queue a move to a physical height; returns when its ``ok`` may go (a planner slot is free)."""
        ok_at, move = self.planner.plan(target_phys_mm, feed_mm_s, self.now())
        if move is not None:
            self._at(move.t1, lambda: self.ledger.add(self.now(), "z", _um(move.z1_mm)))
        return ok_at

    _HANDLERS = {
        "G0": _cmd_move, "G1": _cmd_move, "G4": _cmd_dwell, "G28": _cmd_home, "G90": _cmd_g90, "G91": _cmd_g91,
        "G92": _cmd_g92, "M400": _cmd_sync, "M114": _cmd_m114, "M105": _cmd_m105, "M110": _cmd_m110,
        "M112": _cmd_m112, "M113": _cmd_m113, "M115": _cmd_m115, "M155": _cmd_m155, "M999": _cmd_m999,
        "M17": _cmd_noop, "M18": _cmd_noop, "M84": _cmd_noop, "M82": _cmd_noop, "M83": _cmd_noop,
        "M117": _cmd_noop, "M106": _cmd_noop, "M107": _cmd_noop,  # the fan, when the light is something else
    }
