"""A tiny stand-in for ``calibration.Calibration`` with the promised API (tests only)."""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class WidthResult:
    width_mm: float
    width_lo_mm: float
    width_hi_mm: float
    status: str
    quantized_width_mm: float
    realized_angle_rad: float
    quantization_error_rad: float


class FakeCalibration:
    """alpha = a + b * L over L in [L_min, L_max] mm; rigid below ``rigid_below_rad``."""

    def __init__(self, a=0.46, b=0.1 * np.sqrt(0.3 / 0.3 ** 3), L_min=0.2, L_max=6.0, rigid_below_rad=np.radians(5)):
        self.a, self.b, self.L_min, self.L_max, self.rigid_below_rad = a, b, L_min, L_max, rigid_below_rad

    def angle_rad(self, width_mm):
        return self.a + self.b * np.asarray(width_mm, float)

    def width_for_angle(self, angle_rad, policy="error", pitch_mm=None):
        a = abs(float(angle_rad))
        if a < self.rigid_below_rad:
            return WidthResult(0.0, 0.0, 0.0, "rigid", 0.0, 0.0, -a)
        L = (a - self.a) / self.b
        status = "ok"
        if L < self.L_min or L > self.L_max:
            if policy == "error":
                raise ValueError(f"angle {a} outside the calibrated range")
            if policy == "rigid":
                return WidthResult(0.0, 0.0, 0.0, "rigid", 0.0, 0.0, -a)
            L = min(max(L, self.L_min), self.L_max)
            status = "clamped" if policy == "clamp" else "snapped"
        q = L if pitch_mm is None else round(L / pitch_mm) * pitch_mm
        ra = float(self.angle_rad(q))
        return WidthResult(L, L, L, status, q, ra, ra - a)

    def widths_for_angles(self, angles_rad, policy="error", pitch_mm=None):
        return [self.width_for_angle(a, policy, pitch_mm) for a in np.asarray(angles_rad).ravel()]
