"""The simulator's error type: an expected, fixable problem with how the simulator was asked to run."""


class SimError(Exception):
    """A bad fault spec, URL, option or simulator configuration; the message names the offending token.

    ``exit_code`` 3 (printer or hardware), as the simulator stands in for the printer.
    """

    exit_code = 3
