"""pyserial's handler for ``sim://`` URLs: ``serial.serial_for_url("sim://NAME?...")`` after ``sim.register()``.

The port object also offers ``.simulator`` and ``.clock``, so a host that opened a URL can find the clock its
timeouts run on.
"""

from __future__ import annotations

from serial.serialutil import PortNotOpenError, SerialBase, SerialException

from sim.errors import SimError
from sim.registry import simulator_for_url

__all__ = ["Serial"]


class Serial(SerialBase):
    """A serial port whose other end is a :class:`~sim.simulator.Simulator`."""

    simulator = None

    def open(self):
        if self._port is None:
            raise SerialException("Port must be configured before it can be used.")
        if self.is_open:
            raise SerialException("Port is already open.")
        try:
            self.simulator = simulator_for_url(self._port)
        except SimError as e:
            raise SerialException(f"could not open {self._port!r}: {e}") from e
        self.simulator.connect()
        self.is_open = True

    def close(self):
        if self.is_open and self.simulator is not None:
            self.simulator.hangup()
        self.is_open = False

    @property
    def clock(self):
        return self.simulator.clock if self.simulator is not None else None

    def _reconfigure_port(self):  # baud rate, parity...: a simulated line has none
        pass

    @property
    def in_waiting(self):
        if not self.is_open:
            raise PortNotOpenError()
        return self.simulator.in_waiting()

    def read(self, size=1):
        if not self.is_open:
            raise PortNotOpenError()
        if size <= 0:
            return bytes()
        return self.simulator.read(size, self._timeout)

    def write(self, data):
        if not self.is_open:
            raise PortNotOpenError()
        return self.simulator.write(bytes(data))

    def flush(self):
        if not self.is_open:
            raise PortNotOpenError()

    def reset_input_buffer(self):
        if not self.is_open:
            raise PortNotOpenError()
        self.simulator.reset_input_buffer()

    def reset_output_buffer(self):
        if not self.is_open:
            raise PortNotOpenError()

    @property
    def out_waiting(self):
        return 0

    def send_break(self, duration=0.25):
        if not self.is_open:
            raise PortNotOpenError()

    def _update_break_state(self):
        pass

    def _update_rts_state(self):
        pass

    def _update_dtr_state(self):
        pass

    @property
    def cts(self):
        return True

    @property
    def dsr(self):
        return True

    @property
    def ri(self):
        return False

    @property
    def cd(self):
        return True
