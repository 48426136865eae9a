"""The simulated printer behind a serial port: firmware, clock, faults and ledger in one object.

A host talks to it through the ``sim://`` pyserial URL (:mod:`sim.protocol_sim`) or a pty (:mod:`sim.pty`);
tests may also call :meth:`Simulator.write` and :meth:`Simulator.read` directly. What the host reads obeys the
clock contract of docs/sim.md: with a :class:`~sim.clock.VirtualClock`, a read that finds too few bytes
advances virtual time event by event until the bytes are there or the read's timeout has passed.
"""

from __future__ import annotations

import logging

import serial

from sim.board_state import BoardState
from sim.clock import RealClock, VirtualClock
from sim.dialects import Dialect, dialect_named
from sim.errors import SimError
from sim.faults import FaultPlan, parse_faults
from sim.firmware import Firmware
from sim.firmware_config import FirmwareConfig
from sim.ledger import Ledger

__all__ = ["Simulator"]

log = logging.getLogger(__name__)


class Simulator:
    """A simulated resin printer board on a serial line.

    Parameters
    ----------
    dialect : str or Dialect
        ``marlin`` (default), ``marlin-advanced-ok``, ``repetier``, ``reprap`` or ``klipper``.
    faults : str
        A fault spec (:mod:`sim.faults`, docs/sim.md), e.g. ``"checksum:0.05,reset@120"``.
    seed : int
        Seeds every random fault; same seed, same spec, same host => same transcript.
    clock : VirtualClock or RealClock, optional
        Default: a new :class:`VirtualClock` at t=0. Hand the same object to the host.
    config : FirmwareConfig, optional
        The machine: travel, speeds, acceleration, planner depth, light commands.
    advanced_ok : bool
        Marlin's ADVANCED_OK (``ok N<n> P<planner free> B<buffer free>``).
    reset_on_open : bool
        Reopening the port resets the board (an Arduino's DTR auto-reset). The first open powers the board on
        (``start`` and the banner at once), so the host always sees a banner first.

    Raises
    ------
    SimError
        For a bad fault spec, dialect or configuration.
    """

    def __init__(self, dialect: str | Dialect = "marlin", faults: str = "", seed: int = 0, clock=None,
                 config: FirmwareConfig | None = None, advanced_ok: bool = False, reset_on_open: bool = False):
        self.dialect = dialect if isinstance(dialect, Dialect) else dialect_named(dialect, advanced_ok)
        self.fault_spec = parse_faults(faults)
        try:
            self.seed = int(seed)
        except (TypeError, ValueError):
            raise SimError(f"seed must be an integer, got {seed!r}") from None
        self.clock = clock if clock is not None else VirtualClock()
        if not hasattr(self.clock, "call_at"):
            raise SimError(f"clock must be a sim.clock.VirtualClock or RealClock, got {type(self.clock).__name__}")
        self.config = config or FirmwareConfig()
        self.reset_on_open = bool(reset_on_open)
        self.ledger = Ledger()
        self.transcript: list[tuple[float, str, str]] = []
        self.connected = False
        self.opens = 0
        self._out = bytearray()
        self._in_partial = bytearray()
        self.firmware = Firmware(self.clock, self._firmware_says, self.dialect, self.config,
                                 FaultPlan(self.fault_spec, self.seed), self.ledger, self._fault_disconnect)

    def __repr__(self) -> str:
        return (f"Simulator(dialect={self.dialect.name!r}, faults={self.fault_spec.text!r}, seed={self.seed}, "
                f"state={self.firmware.state.value!r}, t={self.clock.monotonic():.3f})")

    # ------------------------------------------------------------ link

    def _firmware_says(self, line: str) -> None:
        self.transcript.append((self.clock.event_time(), "<", line))
        if self.connected:
            self._out += line.encode("latin-1") + b"\n"

    def _fault_disconnect(self) -> None:
        self.drop_link("fault")

    def drop_link(self, detail: str) -> None:
        """The link goes down (a fault, or the host closing the port); the board runs on."""
        with self.clock.lock:
            if self.connected:
                self.connected = False
                self.ledger.add(self.clock.event_time(), "disconnect", detail=detail)
            self._out.clear()

    def connect(self) -> None:
        """The host opens the port (a reopen after a disconnect fault reconnects)."""
        with self.clock.lock:
            self.opens += 1
            self.connected = True
            self._out.clear()
            self.ledger.add(self.clock.event_time(), "connect")
            if self.firmware.state is BoardState.OFF:  # the first open powers the board: the host sees its banner
                self.firmware.power_on()
            elif self.reset_on_open:
                self.firmware.reset("port opened (DTR)")

    def hangup(self) -> None:
        """The host closes the port; the board keeps running what it has."""
        self.drop_link("host closed the port")

    # ------------------------------------------------------------ host I/O

    def _check(self) -> None:
        if not self.connected:
            raise serial.SerialException("sim: the device disconnected (read or write on a lost link)")

    def write(self, data: bytes) -> int:
        """Bytes from the host, delivered at the clock's current time.

        Raises
        ------
        serial.SerialException
            After a disconnect.
        """
        with self.clock.lock:
            if not self.clock.is_virtual:
                self.clock.run_due()
            self._check()
            data = bytes(data)
            self._record_host(data)
            self.firmware.receive(data)
            return len(data)

    def _record_host(self, data: bytes) -> None:
        for b in data:
            if b in (10, 13):
                if self._in_partial:
                    self.transcript.append((self.clock.event_time(), ">", self._in_partial.decode("latin-1")))
                self._in_partial.clear()
            else:
                self._in_partial.append(b)

    def in_waiting(self) -> int:
        """Bytes ready now (runs the events due, never advances time)."""
        with self.clock.lock:
            self.clock.run_due()
            self._check()
            return len(self._out)

    def read(self, size: int = 1, timeout: float | None = None) -> bytes:
        """Up to ``size`` bytes, as pyserial reads: returns when ``size`` bytes are there or ``timeout`` seconds
        (clock time) have passed; ``timeout=0`` never waits; ``timeout=None`` waits for ``size`` bytes.

        Raises
        ------
        serial.SerialException
            After a disconnect (also one that happens during the wait).
        SimError
            ``timeout=None`` on a virtual clock with nothing scheduled: it would hang forever.
        """
        with self.clock.lock:
            deadline = None if timeout is None else self.clock.monotonic() + timeout
            if timeout == 0:
                self.clock.run_due()
            else:
                self.clock.wait_until(lambda: len(self._out) >= size or not self.connected, deadline)
            self._check()
            chunk = bytes(self._out[:size])
            del self._out[:size]
            return chunk

    def reset_input_buffer(self) -> None:
        with self.clock.lock:
            self._out.clear()

    # ------------------------------------------------------------ conveniences for tests and tools

    def host_lines(self) -> list[str]:
        return [line for _, d, line in self.transcript if d == ">"]

    def board_lines(self) -> list[str]:
        return [line for _, d, line in self.transcript if d == "<"]

    def transcript_text(self) -> str:
        """The conversation, one ``<t> > line`` or ``<t> < line`` per line (a golden-file format)."""
        return "".join(f"{t:12.6f} {d} {line}\n" for t, d, line in self.transcript)


def make_clock(name: str):
    """``virtual`` or ``real``, as the URL's ``clock=`` option names them."""
    if name == "virtual":
        return VirtualClock()
    if name == "real":
        return RealClock()
    raise SimError(f"clock must be 'virtual' or 'real', got {name!r}")
