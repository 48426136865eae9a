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
import re
from dataclasses import dataclass, field
from decimal import Decimal
from typing import Callable

from sim.dialects import Dialect, MARLIN
from sim.errors import SimError
from sim.faults import FaultPlan
from sim.ledger import Ledger
from sim.lines import clean, parse_envelope, parse_words
from sim.motion import Profile, trapezoid

__all__ = ["FirmwareConfig", "Firmware"]

log = logging.getLogger(__name__)

_EMERGENCY = re.compile(r"^\s*(?:N\s*-?\d+\s*)?M112(?!\d)")


@dataclass(frozen=True)
class FirmwareConfig:
    """The simulated machine. Speeds in mm/s, accelerations in mm/s^2, times in seconds.

    ``light_on``/``light_off``: the G-codes that switch the UV light (the profile's; Marlin's fan by default),
    ``light_on`` taking ``S0..255`` (S0 is off). ``require_homing``: refuse Z moves before ``G28`` (Marlin's
    NO_MOTION_BEFORE_HOMING). ``boot_s``: a reset's reboot time, during which received bytes are lost.
    ``line_latency_s``: time from a line's arrival to its execution.
    """

    z_min_mm: float = 0.0
    z_max_mm: float = 150.0
    z_max_feedrate_mm_s: float = 10.0
    z_accel_mm_s2: float = 50.0
    homing_feedrate_mm_s: float = 5.0
    default_feedrate_mm_s: float = 5.0
    steps_per_mm: float = 400.0
    planner_slots: int = 16
    command_slots: int = 4
    keepalive_s: float = 2.0
    line_latency_s: float = 0.0005
    boot_s: float = 1.0
    require_homing: bool = True
    start_z_mm: float = 40.0
    light_on: tuple[str, ...] = ("M106",)
    light_off: tuple[str, ...] = ("M107",)

    def __post_init__(self):
        positive = ("z_max_feedrate_mm_s", "z_accel_mm_s2", "homing_feedrate_mm_s", "default_feedrate_mm_s",
                    "steps_per_mm")
        for name in positive:
            if not getattr(self, name) > 0:
                raise SimError(f"FirmwareConfig.{name} must be positive, got {getattr(self, name)!r}")
        for name in ("keepalive_s", "line_latency_s", "boot_s"):
            if getattr(self, name) < 0:
                raise SimError(f"FirmwareConfig.{name} must be >= 0, got {getattr(self, name)!r}")
        if self.planner_slots < 1 or self.command_slots < 1:
            raise SimError("FirmwareConfig.planner_slots and command_slots must be >= 1")
        if not self.z_min_mm < self.z_max_mm:
            raise SimError(f"FirmwareConfig z range [{self.z_min_mm}, {self.z_max_mm}] is empty")
        if not self.z_min_mm <= self.start_z_mm <= self.z_max_mm:
            raise SimError(f"FirmwareConfig.start_z_mm {self.start_z_mm} is outside the Z range")


@dataclass
class _Move:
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


@dataclass
class _Result:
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


def _um(z_mm: float) -> int:
    return int(round(z_mm * 1000.0))


class Firmware:
    """The simulated board. Build it, call :meth:`power_on`, then feed it bytes.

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
        self.state = "off"  # off, booting, running, stopped, killed
        self.lines_received = 0
        self._phys_rest_mm = self.config.start_z_mm
        self._moves: list[_Move] = []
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
        self._offset_mm = self._phys_rest_mm  # physical = belief + offset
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
        t = self.now() if t is None else t
        z = self._phys_rest_mm
        for m in self._moves:
            if t < m.t0:
                break
            z = m.z_at(t)
        return z

    def _planner_end(self) -> float:
        return max([self.now()] + [m.t1 for m in self._moves])

    def _prune(self) -> None:
        now = self.now()
        while self._moves and self._moves[0].t1 <= now:
            self._phys_rest_mm = self._moves.pop(0).z1_mm

    # ---------------------------------------------------------------- power, reset, halt

    def power_on(self) -> None:
        """Start the board now: it sends ``start`` and its banner at once and schedules the timed faults."""
        if self.state != "off":
            return
        self.ledger.add(self.now(), "power_on", _um(self._phys_rest_mm))
        self._booted()
        t0 = self.now()
        for t, kind, dur in self.faults.timed():
            self.clock.call_at(t0 + t, lambda kind=kind, dur=dur: self._timed_fault(kind, dur))

    def _booted(self) -> None:
        self.state = "running"
        self.ledger.add(self.now(), "boot", _um(self.phys_z_mm()))
        for line in self.dialect.banner:
            self._emit(line)
        self._start_idle_wait()
        self._kick()

    def _boot(self, boot_s: float) -> None:
        self.state = "booting"
        self._at(self.now() + boot_s, self._booted)

    def _abort_motion(self) -> None:
        t = self.now()
        z = self.phys_z_mm(t)
        if any(m.t0 <= t < m.t1 for m in self._moves):
            self.ledger.add(t, "motion_aborted", _um(z))
        self._moves.clear()
        self._phys_rest_mm = z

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
        self.ledger.add(self.now(), "reset", _um(self._phys_rest_mm), detail=reason)
        self._reset_software_state()
        self._boot(self.config.boot_s)

    def _halt(self, state: str, lines: tuple[str, ...], kind: str) -> None:
        self._light(0)
        self._abort_motion()
        self.ledger.add(self.now(), kind, _um(self._phys_rest_mm))
        # the firmware still believes the planned position; the plate stopped short of it
        self._offset_mm = self._phys_rest_mm - self.belief_z_mm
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
        if self.state in ("off", "booting"):
            return
        self._halt("killed", self.dialect.killed, "kill")

    def fatal(self) -> None:
        """A firmware error (think thermal runaway): stopped until ``M999``; commands are answered, not run."""
        if self.state in ("off", "booting", "killed"):
            return
        self._halt("stopped", self.dialect.fatal, "fatal")

    def _timed_fault(self, kind: str, dur: float | None) -> None:
        if self.state == "off":
            return
        if kind == "reset":
            self.reset("fault")
        elif kind == "fatal":
            self.fatal()
        elif kind == "disconnect":
            self._on_disconnect()
        elif kind == "stall":
            self._stall_until = max(self._stall_until, self.now() + dur)

    # ---------------------------------------------------------------- input

    def receive(self, data: bytes) -> None:
        """Bytes from the host, at the clock's current time. Bytes that arrive while booting are lost."""
        if self.state in ("off", "booting"):
            return
        for b in data:
            if b in (10, 13):
                line = self._partial.decode("latin-1")
                self._partial.clear()
                self._line_in(line)
            else:
                self._partial.append(b)

    def _line_in(self, line: str) -> None:
        if _EMERGENCY.match(line):
            self.kill()
            return
        if not clean(line):
            return
        self._rx.append(line)
        self._idle_since = None
        self._kick()

    def _kick(self) -> None:
        if self._processing or not self._rx or self.state in ("off", "booting"):
            return
        self._processing = True
        t = max(self.now(), self._stall_until) + self.config.line_latency_s
        self._at(t, self._process_next)

    def _done(self) -> None:
        self._processing = False
        self._idle_since = self.now()
        self._kick()

    def _process_next(self) -> None:
        if self.now() < self._stall_until:  # a timed stall began after this line was scheduled
            self._at(self._stall_until, self._process_next)
            return
        raw = self._rx.popleft()
        self.lines_received += 1
        hit = self.faults.for_line(self.lines_received)
        if "reset" in hit:
            self.reset("fault")
            return
        if "fatal" in hit and self.state == "running":
            self.fatal()
            return
        if "disconnect" in hit:
            self._on_disconnect()
        if "stall" in hit:
            self._stall_until = self.now() + hit.pop("stall")
            self._at(self._stall_until, lambda: self._execute(raw, hit))
            return
        self._execute(raw, hit)

    # ---------------------------------------------------------------- line checks

    def _line_error(self, template: str, env, resend_ok: bool = True) -> None:
        d = self.dialect
        if template:  # Smoothieware asks for the line with its resend request alone
            self._emit(template.format(last=self.last_n, expected=self.last_n + 1, got=env.number))
        self._emit(d.resend.format(n=self.last_n + 1))
        if resend_ok and d.resend_ok:
            self._emit(self._ok_line(None))
        self._rx.clear()
        self._done()

    def _execute(self, raw: str, hit: dict) -> None:
        text = clean(raw)
        env = parse_envelope(text)
        d = self.dialect
        if self.state == "killed":  # dead to the world: no line checks, no errors, only M999 is heard
            if parse_words(env.command)[0] != "M999":
                return self._done()
            if env.number is not None:
                self.last_n = env.number
            return self._command(env.command, env.number, hit)
        if d.line_check == "marlin":
            if env.number is not None:
                if env.number != self.last_n + 1 and not env.is_m110:
                    return self._line_error(d.err_line, env)
                if env.given is None:
                    return self._line_error(d.err_no_checksum, env)
                if not env.checksum_ok or "checksum" in hit:
                    return self._line_error(d.err_checksum, env)
                if "resend_no_ok" in hit:
                    return self._line_error(d.err_checksum, env, resend_ok=False)
                self.last_n = env.number
            elif env.given is not None:
                return self._line_error(d.err_no_line, env)
        elif d.line_check == "checksum_drop":
            if env.given is not None and (not env.checksum_ok or "checksum" in hit or "resend_no_ok" in hit):
                log.debug("reprap drops %r (bad checksum)", text)
                return self._done()
            if env.number is not None:
                self.last_n = env.number
        self._command(env.command, env.number if env.number is not None and d.line_check != "none" else None, hit)

    # ---------------------------------------------------------------- commands

    def _command(self, command: str, n: int | None, hit: dict) -> None:
        code, words = parse_words(command)
        if self.state == "killed" and code != "M999":
            return self._done()  # a killed board hears nothing
        if self.state == "stopped" and code not in ("M999", "M105", "M114", "M115", "M110", "M113", "M107"):
            res = _Result(lines_before=[self.dialect.stopped])
        elif code in self.config.light_on:
            res = self._cmd_light_on(words)
        elif code in self.config.light_off:
            res = self._cmd_light_off(words)
        else:
            handler = self._HANDLERS.get(code)
            if handler is None:
                res = _Result(lines_before=[self.dialect.unknown.format(cmd=command)])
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

    def _finish(self, res: _Result, n: int | None) -> None:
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
            self._prune()
            nn = f" N{n}" if n is not None else ""
            free_b = max(0, self.config.command_slots - 1 - len(self._rx))
            return f"ok{nn} P{self.config.planner_slots - len(self._moves)} B{free_b}"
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
            if (self.state == "running" and not self._processing and not self._rx and self._idle_since is not None
                    and self.now() - self._idle_since >= period - 1e-9 and self.now() >= self._stall_until):
                self._emit("wait")
            self._at(self.now() + period, tick)
        self._at(self.now() + period, tick)

    # -- motion

    def _plan(self, target_phys_mm: float, feed_mm_s: float) -> float:
        """Queue a move to a physical height; returns when its ``ok`` may go (a planner slot is free)."""
        self._prune()
        now = self.now()
        # the frame ends at the mechanical limits whatever the firmware believes (an unhomed move stalls there)
        target_phys_mm = min(max(target_phys_mm, self.config.z_min_mm), self.config.z_max_mm)
        z0 = self._moves[-1].z1_mm if self._moves else self._phys_rest_mm
        ok_at = now
        if len(self._moves) >= self.config.planner_slots:
            ok_at = self._moves[len(self._moves) - self.config.planner_slots].t1
        if abs(target_phys_mm - z0) < 0.5 / self.config.steps_per_mm:
            return ok_at  # Marlin drops a move of no whole step
        prof = trapezoid(target_phys_mm - z0, min(feed_mm_s, self.config.z_max_feedrate_mm_s),
                         self.config.z_accel_mm_s2)
        move = _Move(max(now, self._planner_end()), z0, target_phys_mm, prof)
        self._moves.append(move)
        self._at(move.t1, lambda: self.ledger.add(self.now(), "z", _um(target_phys_mm)))
        return ok_at

    def _cmd_move(self, w) -> _Result:
        if w.get("F") is not None and w["F"] > 0:
            self.feed_mm_s = float(w["F"]) / 60.0
        if "Z" not in w or w["Z"] is None:
            return _Result()
        if self.config.require_homing and not self.homed:
            return _Result(lines_before=[self.dialect.home_first])
        target = float(w["Z"]) + (self.belief_z_mm if self.relative else 0.0)
        if self.homed:  # software endstops apply to a homed axis
            target = min(max(target, self.config.z_min_mm), self.config.z_max_mm)
        self.belief_z_mm = target
        return _Result(done_at=self._plan(target + self._offset_mm, self.feed_mm_s))

    def _cmd_home(self, w) -> _Result:
        start = self._planner_end()
        z0 = self.phys_z_mm(start)
        prof = trapezoid(z0 - self.config.z_min_mm, self.config.homing_feedrate_mm_s, self.config.z_accel_mm_s2)
        self._moves.append(_Move(start, z0, self.config.z_min_mm, prof))

        def homed():
            self._prune()
            self.homed = True
            self.belief_z_mm = self.config.z_min_mm
            self._offset_mm = 0.0
            self.ledger.add(self.now(), "homed", _um(self.config.z_min_mm))
        return _Result(done_at=start + prof.duration_s, finish=homed)

    def _cmd_dwell(self, w) -> _Result:
        dwell = 0.0
        if w.get("P") is not None:
            dwell = float(w["P"]) / 1000.0
        if w.get("S") is not None:
            dwell = float(w["S"])
        return _Result(done_at=self._planner_end() + max(0.0, dwell))

    def _cmd_sync(self, w) -> _Result:
        return _Result(done_at=self._planner_end())

    def _cmd_m114(self, w) -> _Result:
        def report():
            z = self.belief_z_mm
            return [self.dialect.m114.format(z=z + 0.0, count=int(round(z * self.config.steps_per_mm)))]
        return _Result(done_at=self._planner_end(), report=report, report_at=self.dialect.position_at)

    def _cmd_m105(self, w) -> _Result:
        return _Result(report=lambda: [self.dialect.temps], report_at=self.dialect.temps_at)

    def _cmd_light_on(self, w) -> _Result:
        s = w.get("S")
        self._light(255 if s is None else int(s))
        return _Result()

    def _cmd_light_off(self, w) -> _Result:
        self._light(0)
        return _Result()

    def _cmd_m110(self, w) -> _Result:
        if w.get("N") is not None:
            self.last_n = int(w["N"])
        return _Result()

    def _cmd_m112(self, w) -> _Result:
        self.kill()
        return _Result(ok=False)

    def _cmd_m113(self, w) -> _Result:
        if w.get("S") is not None:
            self.keepalive_s = max(0.0, min(60.0, float(w["S"])))
            return _Result()
        return _Result(lines_before=[f"echo:M113 S{self.keepalive_s:g}"])

    def _cmd_m155(self, w) -> _Result:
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
        return _Result()

    def _cmd_m115(self, w) -> _Result:
        return _Result(report=lambda: list(self.dialect.m115), report_at=self.dialect.info_at)

    def _cmd_m999(self, w) -> _Result:
        if self.state in ("killed", "stopped"):
            self.ledger.add(self.now(), "restart", _um(self.phys_z_mm()))
            self.state = "running"
        return _Result(lines_before=[self.dialect.resend.format(n=self.last_n + 1)] if self.dialect.resend else [])

    def _cmd_g90(self, w) -> _Result:
        self.relative = False
        return _Result()

    def _cmd_g91(self, w) -> _Result:
        self.relative = True
        return _Result()

    def _cmd_g92(self, w) -> _Result:
        if w.get("Z") is not None:
            end_phys = self._moves[-1].z1_mm if self._moves else self._phys_rest_mm
            self.belief_z_mm = float(w["Z"])
            self._offset_mm = end_phys - self.belief_z_mm
        return _Result()

    def _cmd_noop(self, w) -> _Result:
        return _Result()

    _HANDLERS = {
        "G0": _cmd_move, "G1": _cmd_move, "G4": _cmd_dwell, "G28": _cmd_home, "G90": _cmd_g90, "G91": _cmd_g91,
        "G92": _cmd_g92, "M400": _cmd_sync, "M114": _cmd_m114, "M105": _cmd_m105, "M110": _cmd_m110,
        "M112": _cmd_m112, "M113": _cmd_m113, "M115": _cmd_m115, "M155": _cmd_m155, "M999": _cmd_m999,
        "M17": _cmd_noop, "M18": _cmd_noop, "M84": _cmd_noop, "M82": _cmd_noop, "M83": _cmd_noop,
        "M117": _cmd_noop, "M106": _cmd_noop, "M107": _cmd_noop,  # the fan, when the light is something else
    }


def config_from_strings(options: dict[str, str], base: FirmwareConfig | None = None) -> FirmwareConfig:
    """A :class:`FirmwareConfig` with fields given as text (URL query values, ``--set KEY=VALUE``).

    Numbers as usual, booleans as 0/1/true/false, the light commands as comma-separated codes (``M3,M5``
    is not one field: ``light_on=M3&light_off=M5``).

    Raises
    ------
    SimError
        For an unknown field (with the closest known one) or a value of the wrong type.
    """
    import dataclasses
    import difflib

    base = base or FirmwareConfig()
    fields = {f.name: getattr(base, f.name) for f in dataclasses.fields(FirmwareConfig)}
    changes = {}
    for key, text in options.items():
        if key not in fields:
            near = difflib.get_close_matches(key, fields, n=1)
            hint = f"; did you mean {near[0]!r}?" if near else ""
            raise SimError(f"unknown firmware setting {key!r}{hint}")
        default = fields[key]
        try:
            if isinstance(default, bool):
                if text.lower() not in ("1", "0", "true", "false", "yes", "no", "on", "off"):
                    raise ValueError(text)
                value = text.lower() in ("1", "true", "yes", "on")
            elif isinstance(default, int):
                value = int(text)
            elif isinstance(default, float):
                value = float(text)
            else:
                value = tuple(c.strip().upper() for c in text.split(",") if c.strip())
                if not value:
                    raise ValueError(text)
        except ValueError:
            raise SimError(f"firmware setting {key}={text!r} is not a {type(default).__name__}") from None
        changes[key] = value
    return dataclasses.replace(base, **changes)
