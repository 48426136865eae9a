"""calibration: the angle-width law of hinges, calibration runs, fitting, and angles measured from photos.

Public API used by fab::

    from calibration import Calibration, CalibrationError, LawModel, ReachableFolds, WidthResult
    cal = Calibration.paper_default()        # or Calibration.load(path); cal.model is LawModel.LINEAR/MONOTONE
    cal.angle_rad(width_mm); cal.width_for_angle(angle_rad, policy="error", pitch_mm=None)
    cal.widths_for_angles(angles_rad, policy="error", pitch_mm=None)   # -> WidthResults (arrays)
    cal.reachable_set(pitch_mm)              # -> ReachableFolds: rigid threshold, range, quantized angles
    cal.refused(angles_rad, policy)          # -> which angles a policy refuses; POLICIES: the policies
    cal.sha256                               # the calibration's identity (hex), for a design bundle
"""

from calibration.errors import CalibrationError
from calibration.law import Calibration, LawModel, Materials
from calibration.reachable import ReachableFolds
from calibration.widths import POLICIES, STATUSES, WidthResult, WidthResults

__all__ = ["POLICIES", "STATUSES", "Calibration", "CalibrationError", "LawModel", "Materials", "ReachableFolds",
           "WidthResult", "WidthResults"]
