"""The operator's command line: ``fab SUBCOMMAND ...``.

Every subcommand lives in its own module ``fab.cmd_<name>`` with ``add_parser(subparsers)`` and ``run(args)``.
Results go to stdout, progress and diagnostics to stderr. A user error is one line on stderr and an exit code
from :mod:`fab.exitcodes`, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

from fab import __version__
from fab.exitcodes import OK, USAGE, exit_code_of

# name -> module; the order is the order of `fab --help`
COMMANDS = {
    "design": "fab.cmd_design",
    "calibrate": "fab.cmd_calibrate",
    "plan": "fab.cmd_plan",
    "print": "fab.cmd_print",
    "make": "fab.cmd_make",
    "report": "fab.cmd_report",
    "inspect": "fab.cmd_inspect",
}

EPILOG = """exit codes: 0 ok, 1 a problem you can fix (input, configuration), 2 usage,
3 printer or hardware, 130 interrupted"""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # usage errors: one line, exit 2
        self.exit(USAGE, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="fab", description="From a freeform surface to a self-folding printed sheet.",
                     epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"fab {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more diagnostics on stderr")
    parser.add_argument("-q", "--quiet", action="store_true", help="errors only on stderr")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, module in COMMANDS.items():
        importlib.import_module(module).add_parser(sub)
    # -v and -q also after the command (``fab design MESH -o DIR -v``), as users type them; given there, they win
    for cmd in sub.choices.values():
        cmd.add_argument("-v", "--verbose", action="count", default=argparse.SUPPRESS, help="more diagnostics on stderr")
        cmd.add_argument("-q", "--quiet", action="store_true", default=argparse.SUPPRESS, help="errors only on stderr")
    return parser


def _configure_logging(verbose: int, quiet: bool) -> None:
    level = logging.ERROR if quiet else (logging.DEBUG if verbose > 1 else logging.INFO if verbose else logging.WARNING)
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
    root = logging.getLogger()
    root.handlers[:] = [handler]
    root.setLevel(level)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help(sys.stderr)
        return USAGE
    _configure_logging(args.verbose, args.quiet)
    try:
        rc = args.run(args)
    except BaseException as exc:  # noqa: BLE001 - mapped below, bugs re-raised
        code = exit_code_of(exc)
        if code is None:
            raise
        msg = str(exc) or type(exc).__name__
        print(f"fab {args.command}: error: {msg}" if not isinstance(exc, KeyboardInterrupt)
              else f"fab {args.command}: interrupted", file=sys.stderr)
        return code
    return OK if rc is None else int(rc)
