"""A Marlin-like firmware model for a resin printer's Z stage and UV light, driven by a clock's event queue.

The host's bytes go in through :meth:`Firmware.receive`; reply lines come out through the ``emit`` callback.
Nothing here blocks: every wait (a move, a dwell, a full planner) is an event scheduled on the clock, so the
same model serves a virtual-time test and a real-time pty.

Faithful to Marlin where a host can tell the difference:

- ``GCodeQueue`` line checks, in Marlin's order: line number first, then checksum; every error answers with
  ``Error:...`` + ``Resend: <last+1>`` + ``ok``, and clears the receive buffer.
- ``G0``/``G1`` answer ``ok`` as soon as the move is in the planner (``planner_slots`` deep; a full planner
  delays the ``ok`` until a slot frees); ``M400``, ``G4``, ``G28`` and ``M114`` wait for the planner to empty
  (``M114`` as with ``M114_LEGACY``), sending ``echo:busy: processing`` every ``M113`` interval meanwhile.
- ``M106``/``M107`` act at once, not in planner order, like Marlin's fan: a host that switches the light on
  without ``M400`` exposes during the move, and the ledger shows it.
- The emergency parser: ``M112`` acts the moment its line arrives, even while a command is running.
- After a reset Marlin believes Z is 0 and not homed; the plate has not moved. The model keeps both.

Liberties, documented in docs/sim.md: moves start and end at rest (no junction blending); after ``M112`` the
board ignores everything but ``M999`` (real Marlin needs the reset button).
"""

from __future__ import annotations

import collections
import logging
from typing import Callable

from sim.board_state import BoardState
from sim.commands import GcodeCommands, Result
from sim.dialects import Dialect, MARLIN
from sim.faults import FaultPlan
from sim.firmware_config import FirmwareConfig
from sim.gcode_queue import GcodeQueue
from sim.ledger import Ledger, to_um as _um
from sim.lines import parse_words
from sim.planner import Planner

__all__ = ["FirmwareConfig", "Firmware"]

log = logging.getLogger(__name__)

# what a stopped board (a firmware error) still runs: everything else is answered with the dialect's "stopped"
_RUN_WHEN_STOPPED = ("M999", "M105", "M114", "M115", "M110", "M113", "M107")


class Firmware(GcodeQueue, GcodeCommands):
    """The simulated board. Build it, call :meth:`power_on`, then feed it bytes.

    Its input side (bytes, the line queue, Marlin's line checks) is :class:`sim.gcode_queue.GcodeQueue`, its
    commands :class:`sim.commands.GcodeCommands`; here are its state, power, resets and halts, and its replies.

    Parameters
    ----------
    clock : VirtualClock or RealClock
        Where every wait is scheduled.
    emit : callable(str)
        Called with each reply line (no line ending) when the board sends it.
    dialect : Dialect
        Reply formats and line checking (:mod:`sim.dialects`).
    config : FirmwareConfig
    faults : FaultPlan
    ledger : Ledger
        Receives what physically happens.
    on_disconnect : callable()
        Called when a ``disconnect`` fault fires; the port drops the link.
    """

    def __init__(self, clock, emit: Callable[[str], None], dialect: Dialect = MARLIN,
                 config: FirmwareConfig | None = None, faults: FaultPlan | None = None,
                 ledger: Ledger | None = None, on_disconnect: Callable[[], None] | None = None):
        self.clock = clock
        self._emit_cb = emit
        self.dialect = dialect
        self.config = config or FirmwareConfig()
        self.faults = faults or FaultPlan("")
        self.ledger = ledger if ledger is not None else Ledger()
        self._on_disconnect = on_disconnect or (lambda: None)
        self.state = BoardState.OFF
        self.lines_received = 0
        self.planner = Planner(self.config)  # the plate: its moves and where it rests
        self._reset_software_state()

    # ---------------------------------------------------------------- state

    def _reset_software_state(self) -> None:
        self.epoch = getattr(self, "epoch", 0) + 1
        self.last_n = 0
        self.homed = False
        self.relative = False
        self.feed_mm_s = self.config.default_feedrate_mm_s
        self.keepalive_s = self.config.keepalive_s
        self.belief_z_mm = 0.0
        self._offset_mm = self.planner.rest_mm  # physical = belief + offset
        self.light_power = 0
        self._rx: collections.deque[str] = collections.deque()
        self._partial = bytearray()
        self._processing = False
        self._stall_until = 0.0
        self._keepalive_ev = None
        self._autoreport_ev = None
        self._idle_since = None
        self._held: list[str] = []

    def now(self) -> float:
        return self.clock.event_time()

    def _at(self, t: float, fn: Callable[[], None]):
        """Schedule ``fn`` at ``t``, dropped if the board resets or halts before then."""
        epoch = self.epoch

        def guarded():
            if self.epoch == epoch:
                fn()
        return self.clock.call_at(t, guarded)

    def _emit(self, line: str) -> None:
        # a stalled board says nothing; what it would have said comes out when the stall ends
        if self.now() < self._stall_until:
            if not self._held:
                self._at(self._stall_until, self._release_held)
            self._held.append(line)
            return
        self._emit_cb(line)

    def _release_held(self) -> None:
        held, self._held = self._held, []
        for line in held:
            self._emit(line)

    def phys_z_mm(self, t: float | None = None) -> float:
        """The plate's real height at ``t`` (default now)."""
        return self.planner.z_at(self.now() if t is None else t)

    # ---------------------------------------------------------------- power, reset, halt

    def power_on(self) -> None:
        """Start the board now: it sends ``start`` and its banner at once and schedules the timed faults."""
        if self.state is not BoardState.OFF:
            return
        self.ledger.add(self.now(), "power_on", _um(self.planner.rest_mm))
        self._booted()
        t0 = self.now()
        for t, kind, dur in self.faults.timed():
            self.clock.call_at(t0 + t, lambda kind=kind, dur=dur: self._timed_fault(kind, dur))

    def _booted(self) -> None:
        self.state = BoardState.RUNNING
        self.ledger.add(self.now(), "boot", _um(self.phys_z_mm()))
        for line in self.dialect.banner:
            self._emit(line)
        self._start_idle_wait()
        self._kick()

    def _boot(self, boot_s: float) -> None:
        self.state = BoardState.BOOTING
        self._at(self.now() + boot_s, self._booted)

    def _abort_motion(self) -> None:
        t = self.now()
        if self.planner.moving(t):
            self.ledger.add(t, "motion_aborted", _um(self.phys_z_mm(t)))
        self.planner.abort(t)

    def _light(self, power: int) -> None:
        power = max(0, min(255, int(power)))
        t = self.now()
        if power and not self.light_power:
            self.ledger.add(t, "light_on", _um(self.phys_z_mm(t)), power=power)
        elif not power and self.light_power:
            self.ledger.add(t, "light_off", _um(self.phys_z_mm(t)))
        self.light_power = power

    def reset(self, reason: str = "reset") -> None:
        """A board reset: motion stops where it is, the light goes off, everything the firmware knew is lost,
        and after ``boot_s`` it sends ``start`` and its banner again."""
        self._light(0)
        self._abort_motion()
        self.ledger.add(self.now(), "reset", _um(self.planner.rest_mm), detail=reason)
        self._reset_software_state()
        self._boot(self.config.boot_s)

    def _halt(self, state: BoardState, lines: tuple[str, ...], kind: str) -> None:
        self._light(0)
        self._abort_motion()
        self.ledger.add(self.now(), kind, _um(self.planner.rest_mm))
        # the firmware still believes the planned position; the plate stopped short of it
        self._offset_mm = self.planner.rest_mm - self.belief_z_mm
        self.epoch += 1
        self._cancel_keepalive()
        self.state = state
        self.homed = False
        self._rx.clear()
        self._processing = False
        for line in lines:
            self._emit(line)
        self._start_idle_wait()
        self._kick()

    def kill(self) -> None:
        """``M112``: light off, motion stopped, position lost; only ``M999`` is heard afterwards."""
        if self.state in (BoardState.OFF, BoardState.BOOTING):
            return
        self._halt(BoardState.KILLED, self.dialect.killed, "kill")

    def fatal(self) -> None:
        """A firmware error (think thermal runaway): stopped until ``M999``; commands are answered, not run."""
        if self.state in (BoardState.OFF, BoardState.BOOTING, BoardState.KILLED):
            return
        self._halt(BoardState.STOPPED, self.dialect.fatal, "fatal")

    def _timed_fault(self, kind: str, dur: float | None) -> None:
        if self.state is BoardState.OFF:
            return
        if kind == "reset":
            self.reset("fault")
        elif kind == "fatal":
            self.fatal()
        elif kind == "disconnect":
            self._on_disconnect()
        elif kind == "stall":
            self._stall_until = max(self._stall_until, self.now() + dur)

    # ---------------------------------------------------------------- commands

    def _command(self, command: str, n: int | None, hit: dict) -> None:
        code, words = parse_words(command)
        if self.state is BoardState.KILLED and code != "M999":
            return self._done()  # a killed board hears nothing
        if self.state is BoardState.STOPPED and code not in _RUN_WHEN_STOPPED:
            res = Result(lines_before=[self.dialect.stopped])
        elif code in self.config.light_on:
            res = self._cmd_light_on(words)
        elif code in self.config.light_off:
            res = self._cmd_light_off(words)
        else:
            handler = self._HANDLERS.get(code)
            if handler is None:
                res = Result(lines_before=[self.dialect.unknown.format(cmd=command)])
            else:
                res = handler(self, words)
        for line in res.lines_before:
            self._emit(line)
        done_at = self.now() if res.done_at is None else max(self.now(), res.done_at)
        if "busy" in hit:
            done_at += hit["busy"]
        if "lost_ok" in hit:
            res.ok = False
        if done_at > self.now():
            # the finish first: a keep-alive due at the same instant must not precede the ok
            self._at(done_at, lambda: self._finish(res, n))
            self._start_keepalive()
        else:
            self._finish(res, n)

    def _finish(self, res: Result, n: int | None) -> None:
        self._cancel_keepalive()
        if res.finish:
            res.finish()
        answer = res.report() if res.report else []
        ok_data = res.ok_data
        if res.report_at == "ok_line" and len(answer) == 1:
            ok_data, answer = answer[0], []
        if res.report_at != "after":
            for line in answer:
                self._emit(line)
        if res.ok:
            self._emit(self._ok_line(n, ok_data))
        if res.report_at == "after":
            for line in answer:
                self._emit(line)
        self._done()

    def _ok_line(self, n: int | None, data: str = "") -> str:
        style = self.dialect.ok_style
        if data:
            return f"ok {data}"
        if style == "advanced":
            self.planner.prune(self.now())
            nn = f" N{n}" if n is not None else ""
            free_b = max(0, self.config.command_slots - 1 - len(self._rx))
            return f"ok{nn} P{self.config.planner_slots - len(self.planner.moves)} B{free_b}"
        if style == "line" and n is not None:
            return f"ok {n}"
        return "ok"

    def _start_keepalive(self) -> None:
        self._cancel_keepalive()
        if not self.dialect.busy or self.keepalive_s <= 0:
            return

        def tick():
            if self.now() >= self._stall_until:
                self._emit(self.dialect.busy)
            self._keepalive_ev = self._at(self.now() + self.keepalive_s, tick)
        self._keepalive_ev = self._at(self.now() + self.keepalive_s, tick)

    def _cancel_keepalive(self) -> None:
        if self._keepalive_ev is not None:
            self.clock.cancel(self._keepalive_ev)
            self._keepalive_ev = None

    def _start_idle_wait(self) -> None:
        period = self.dialect.idle_wait_s
        if not period:
            return
        self._idle_since = self.now()

        def tick():
            idle = not self._processing and not self._rx and self._idle_since is not None
            if (self.state is BoardState.RUNNING and idle and self.now() - self._idle_since >= period - 1e-9
                    and self.now() >= self._stall_until):
                self._emit("wait")
            self._at(self.now() + period, tick)
        self._at(self.now() + period, tick)

    # -- motion
