"""sim: the printer's side of the wire in software: simulated firmware, a virtual serial port, faults.

    >>> import sim, serial
    >>> printer = sim.Simulator(faults="checksum:0.05", seed=1)
    >>> port = serial.serial_for_url(sim.open_url(printer), timeout=2.0)
    >>> # the host must wait on printer.clock (port.clock), not on time.monotonic
    >>> printer.ledger.exposures()
    []

Imports no other package of this project: the two ends of the wire are written independently.
"""

from sim.clock import RealClock, VirtualClock
from sim.errors import SimError
from sim.faults import parse_faults
from sim.firmware_config import FirmwareConfig
from sim.ledger import Event, Exposure, Ledger, LightInterval
from sim.lines import checksum, numbered
from sim.registry import forget, lookup, open_url, register
from sim.simulator import Simulator

__all__ = ["Simulator", "FirmwareConfig", "VirtualClock", "RealClock", "SimError", "Ledger", "Event", "Exposure",
           "LightInterval", "open_url", "register", "lookup", "forget", "parse_faults", "checksum", "numbered"]
