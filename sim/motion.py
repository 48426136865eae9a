"""Single-axis trapezoidal motion: how long a move takes and where the axis is meanwhile.

A move starts and ends at rest (no junction speed carried between moves; zero jerk), accelerates at ``a`` up
to the feed ``v``, cruises, and decelerates at ``a``. When the distance is too short to reach ``v`` the profile
is a triangle with peak speed ``sqrt(d a)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["Profile", "trapezoid"]


@dataclass(frozen=True)
class Profile:
    """A planned move of ``distance_mm`` >= 0: phases in seconds, the peak speed in mm/s."""

    distance_mm: float
    accel_s: float
    cruise_s: float
    peak_mm_s: float
    accel_mm_s2: float

    @property
    def duration_s(self) -> float:
        return 2 * self.accel_s + self.cruise_s

    def travelled_mm(self, t_s: float) -> float:
        """Distance covered ``t_s`` seconds after the start (clamped to [0, distance])."""
        a, ta, tc = self.accel_mm_s2, self.accel_s, self.cruise_s
        if t_s <= 0:
            return 0.0
        if t_s >= self.duration_s:
            return self.distance_mm
        if t_s < ta:
            return 0.5 * a * t_s * t_s
        d_acc = 0.5 * a * ta * ta
        if t_s < ta + tc:
            return d_acc + self.peak_mm_s * (t_s - ta)
        td = self.duration_s - t_s
        return self.distance_mm - 0.5 * a * td * td


def trapezoid(distance_mm: float, feed_mm_s: float, accel_mm_s2: float) -> Profile:
    """The profile of a move: ``d >= v^2/a``: ``T = d/v + v/a``; otherwise ``T = 2 sqrt(d/a)``.

    Raises
    ------
    ValueError
        If feed or acceleration is not positive.
    """
    d, v, a = abs(float(distance_mm)), float(feed_mm_s), float(accel_mm_s2)
    if v <= 0 or a <= 0:
        raise ValueError(f"feed and acceleration must be positive (got {v} mm/s, {a} mm/s^2)")
    if d == 0:
        return Profile(0.0, 0.0, 0.0, 0.0, a)
    if d >= v * v / a:
        ta = v / a
        return Profile(d, ta, (d - v * v / a) / v, v, a)
    ta = math.sqrt(d / a)
    return Profile(d, ta, 0.0, a * ta, a)
