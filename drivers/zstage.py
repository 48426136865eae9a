"""The Z stage over G-code: home, absolute moves in integer micrometres, the motion barrier, position checks.

Every command is given its expected duration (distance / feed for a move, the travel for homing), from which the
client derives its deadline; the barrier ``M400`` gets the motion still pending. Positions are integers in
micrometres on the host side so that hundreds of layers never drift; ``G1 Z`` is written with three decimals,
exactly the micrometre.
"""

from __future__ import annotations

import logging

from drivers import gcode
from drivers.errors import JobError, PrinterError

log = logging.getLogger(__name__)


class ZStage:
    """A Z axis driven through a :class:`drivers.client.GcodeClient`.

    Parameters
    ----------
    client : GcodeClient
    min_um, max_um : int
        Travel limits; a move outside them is refused before anything is sent.
    feed_mm_min : float
        Feed of layer moves.
    home_gcode : str
        The homing command (``G28 Z``); after it the stage is at ``home_um``.
    home_um : int or None
        Where homing leaves the stage (``min_um`` when None).
    home_feed_mm_min : float or None
        The firmware's homing feed, for the homing deadline (``feed_mm_min`` when None).
    tolerance_um : int
        Largest accepted difference between the planned and the reported Z (never below the report's rounding).
    """

    def __init__(self, client, *, min_um: int, max_um: int, feed_mm_min: float, home_gcode: str = "G28 Z",
                 home_um: int | None = None, home_feed_mm_min: float | None = None, tolerance_um: int = 2):
        self.client = client
        self.min_um = int(min_um)
        self.max_um = int(max_um)
        self.feed_mm_min = float(feed_mm_min)
        self.home_gcode = home_gcode
        self.home_um = self.min_um if home_um is None else int(home_um)
        self.home_feed_mm_min = float(home_feed_mm_min or feed_mm_min)
        self.tolerance_um = tolerance_um
        self.homed = False
        self.z_um: int | None = None  # planned position
        self.pending_s = 0.0  # motion time sent but not yet waited for with M400
        self.moving = False

    def travel_s(self, from_um: int | None, to_um: int, feed_mm_min: float | None = None) -> float:
        """Seconds to move between two heights at the feed (the full travel when ``from_um`` is unknown)."""
        distance_um = abs(to_um - from_um) if from_um is not None else self.max_um - self.min_um
        return distance_um / 1000.0 / (feed_mm_min or self.feed_mm_min) * 60.0

    def prepare(self) -> None:
        """Absolute positioning (``G90``), once after connecting."""
        self.client.command("G90")

    def adopt(self, z_um: int) -> None:
        """Take over a stage homed by an earlier run (``fab print --resume``) once its position is verified."""
        self.verify(z_um)
        self.homed, self.z_um = True, z_um

    def home(self) -> int:
        """Home Z, wait for it and verify the position; returns the Z reached (micrometres)."""
        duration = 1.5 * self.travel_s(self.z_um, self.home_um, self.home_feed_mm_min) + 2.0
        self.moving = True
        self.homed = False
        self.client.command(self.home_gcode, duration_s=duration)
        self.z_um = self.home_um
        self.pending_s = 0.0
        self.wait()
        self.verify(self.home_um)
        self.homed = True
        return self.home_um

    def move_to(self, z_um: int) -> None:
        """Start an absolute move to ``z_um``; follow with :meth:`wait` (the ``ok`` of ``G1`` means planned).

        Raises
        ------
        JobError
            If ``z_um`` is not an integer within the travel limits.
        PrinterError
            If the stage was not homed.
        """
        if isinstance(z_um, bool) or not isinstance(z_um, int):
            raise JobError(f"Z must be an integer number of micrometres, got {z_um!r}")
        if not self.min_um <= z_um <= self.max_um:
            raise JobError(f"Z {z_um} um is outside the travel {self.min_um}..{self.max_um} um")
        if not self.homed:
            raise PrinterError("the Z stage is not homed: refusing to move it")
        duration = self.travel_s(self.z_um, z_um)
        self.moving = True
        self.client.command(f"G1 Z{z_um / 1000:.3f} F{self.feed_mm_min:g}", duration_s=duration)
        self.z_um = z_um
        self.pending_s += duration

    def wait(self) -> None:
        """The motion barrier: ``M400`` answers once every move has finished."""
        self.client.command("M400", duration_s=self.pending_s)
        self.pending_s = 0.0
        self.moving = False

    def position(self) -> gcode.Position:
        """The position ``M114`` reports (send after :meth:`wait`: it is the planned position)."""
        for attempt in range(2):
            response = self.client.command("M114", expect=r"\bZ:\s*-?\d")
            for line in response.lines + [response.ok]:
                pos = gcode.parse_position(line)
                if pos is not None:
                    return pos
            log.warning("M114 answered without a position (%r); asking again", response.lines)
        raise PrinterError(f"M114 reported no Z position (got {response.lines + [response.ok]!r})")

    def verify(self, expected_um: int) -> int:
        """Check that the firmware's Z equals ``expected_um``; returns the reported Z in micrometres.

        Raises
        ------
        PrinterError
            If the reported Z differs by more than the tolerance (or the report's own rounding).
        """
        pos = self.position()
        tolerance = max(self.tolerance_um, pos.resolution_um + 0.5)
        if abs(pos.z_mm * 1000.0 - expected_um) > tolerance:
            raise PrinterError(f"the printer reports Z = {pos.z_mm} mm, expected {expected_um / 1000:.3f} mm "
                               f"(tolerance {tolerance:g} um): the stage lost steps or the firmware lost a command")
        return pos.z_um
