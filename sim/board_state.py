"""The simulated board's power state."""

from __future__ import annotations

import enum


class BoardState(enum.Enum):
    OFF = "off"  # not powered yet: the first open of the port powers it
    BOOTING = "booting"  # after a reset, for FirmwareConfig.boot_s: received bytes are lost
    RUNNING = "running"
    STOPPED = "stopped"  # a firmware error (Marlin's kill() short of M112): commands are answered, not run
    KILLED = "killed"  # after M112: only M999 is heard
