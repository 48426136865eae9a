"""calibration: the angle-width law of hinges, calibration runs, fitting, and angles measured from photos."""
