"""calibration: the angle-width law of hinges, calibration runs, fitting, and angles measured from photos.

Public API used by fab::

    from calibration import Calibration, CalibrationError, WidthResult
    cal = Calibration.paper_default()        # or Calibration.load(path)
    cal.angle_rad(width_mm); cal.width_for_angle(angle_rad, policy="error", pitch_mm=None)
    cal.widths_for_angles(angles_rad, policy="error", pitch_mm=None)   # -> WidthResults (arrays)
"""

from calibration.errors import CalibrationError
from calibration.law import Calibration, Materials, WidthResult, WidthResults

__all__ = ["Calibration", "CalibrationError", "Materials", "WidthResult", "WidthResults"]
