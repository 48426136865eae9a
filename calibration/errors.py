"""Errors that whoever runs calibration can fix (a bad run file, a photo without a hinge's markers)."""


class CalibrationError(ValueError):
    """An expected, user-fixable calibration problem; the message names the file, key or value and what was expected."""

    exit_code = 1
