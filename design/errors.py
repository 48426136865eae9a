"""Errors that a designer can fix (a broken mesh, a bad constraint file)."""


class DesignError(ValueError):
    """An expected, user-fixable problem with a design input; the message names the file, key or value."""

    exit_code = 1
