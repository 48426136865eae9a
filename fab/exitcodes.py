"""The documented exit codes of every `fab` subcommand, and the one place that maps errors onto them.

Each package raises its own error type for expected, user-fixable conditions; every such type carries an
``exit_code`` class attribute (1: a problem the user can fix, 3: printer or hardware). Anything else is a bug
and keeps its traceback.
"""

OK = 0
USER_ERROR = 1
USAGE = 2
HARDWARE = 3
INTERRUPTED = 130


def exit_code_of(exc: BaseException) -> int | None:
    """The exit code for an expected error, or None when ``exc`` is a bug."""
    if isinstance(exc, KeyboardInterrupt):
        return INTERRUPTED
    code = getattr(type(exc), "exit_code", None)
    return code if isinstance(code, int) else None
