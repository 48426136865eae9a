"""Errors that an operator can fix in the fabrication inputs (a printer profile, a bundle, a pattern too big)."""


class FabError(ValueError):
    """An expected, user-fixable problem in fabrication; the message names the file, key or value and a hint."""

    exit_code = 1
