"""Serve a :class:`~sim.simulator.Simulator` on a pty pair in real time: ``python -m sim --pty``.

The host opens the slave end (``/dev/pts/N``) with pyserial like any device; this process owns the master end,
runs the firmware's events on a :class:`~sim.clock.RealClock` as they fall due, and feeds it what the host
writes. The slave is kept open here too, so the host may close and reopen it. A ``disconnect`` fault closes
the pair (the host's next read or write fails) and serves a new one, whose path is printed like the first.
"""

from __future__ import annotations

import errno
import logging
import os
import select
import termios
import tty

from sim.clock import RealClock

__all__ = ["PtyServer"]

log = logging.getLogger(__name__)


class PtyServer:
    """The master side of a pty, bridging bytes to and from a simulator that runs on a RealClock.

    Parameters
    ----------
    simulator : Simulator
        On a RealClock.
    announce : callable(str)
        Called with every new device path (the first, and one after each disconnect fault).
    """

    def __init__(self, simulator, announce):
        if simulator.clock.is_virtual:
            raise ValueError("a pty serves in real time: build the Simulator with clock=RealClock()")
        self.sim = simulator
        self.announce = announce
        self._stop = False
        self.master = self.slave = None
        self._pending = bytearray()
        self.sim.firmware._on_disconnect = self._fault_disconnect
        self._disconnect_requested = False

    def _open_pair(self) -> None:
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave, termios.TCSANOW)  # no echo, no line discipline: bytes pass as they are
        os.set_blocking(self.master, False)
        self.path = os.ttyname(self.slave)
        self.sim.connect()
        self.announce(self.path)

    def _close_pair(self) -> None:
        for fd in (self.master, self.slave):
            if fd is not None:
                try:
                    os.close(fd)
                except OSError:
                    pass
        self.master = self.slave = None
        self._pending.clear()

    def _fault_disconnect(self) -> None:
        self._disconnect_requested = True

    def stop(self) -> None:
        self._stop = True

    def serve(self) -> None:
        """Run until :meth:`stop` (a signal handler calls it)."""
        clock: RealClock = self.sim.clock
        self._open_pair()
        try:
            while not self._stop:
                clock.run_due()
                if self._disconnect_requested:
                    self._disconnect_requested = False
                    self.sim.drop_link("fault: pty closed")
                    self._close_pair()
                    self._open_pair()
                    continue
                self._pending += self.sim.read(1 << 16, timeout=0) if self.sim.connected else b""
                nxt = clock.next_event_time()
                # select waits in wall seconds, the queue is in board seconds
                wait = 0.2 if nxt is None else max(0.0, min(0.2, (nxt - clock.monotonic()) / clock.scale))
                wlist = [self.master] if self._pending else []
                try:
                    r, w, _ = select.select([self.master], wlist, [], wait)
                except InterruptedError:
                    continue
                if w and self._pending:
                    try:
                        n = os.write(self.master, self._pending)
                        del self._pending[:n]
                    except BlockingIOError:
                        pass
                if r:
                    try:
                        data = os.read(self.master, 4096)
                    except BlockingIOError:
                        continue
                    except OSError as e:
                        if e.errno == errno.EIO:
                            continue
                        raise
                    if data:
                        self.sim.write(data)
        finally:
            self._close_pair()
