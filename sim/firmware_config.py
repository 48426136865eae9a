"""The simulated machine's settings (:class:`FirmwareConfig`), and reading them from text (URL options, --set)."""

from __future__ import annotations

import dataclasses
import difflib
from dataclasses import dataclass

from sim.errors import SimError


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


def config_from_strings(options: dict[str, str], base: FirmwareConfig | None = None) -> FirmwareConfig:
    """A :class:`FirmwareConfig` with fields given as text (URL query values, ``--set KEY=VALUE``).

    Numbers as usual, booleans as 0/1/true/false, the light commands as comma-separated codes (``M3,M5``
    is not one field: ``light_on=M3&light_off=M5``).

    Raises
    ------
    SimError
        For an unknown field (with the closest known one) or a value of the wrong type.
    """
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
