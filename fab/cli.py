"""The operator's command line: ``fab SUBCOMMAND ...``.

Every subcommand lives in its own module ``fab.cmd_<name>`` with ``add_parser(subparsers)`` and ``run(args)``.
Results go to stdout, progress and diagnostics to stderr. A user error is one line on stderr and an exit code
from :mod:`fab.exitcodes`, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import re
import sys
import warnings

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
    """Usage errors in one line that names the (sub)command, with a did-you-mean; no abbreviated options."""

    def __init__(self, *args, **kwargs):
        # `--tol` must not silently mean `--tolerance` (nor stop working when a `--tolerance-x` is added)
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def parse_known_args(self, args=None, namespace=None):
        self._argv = list(sys.argv[1:] if args is None else args)  # for error(): the options this parser saw
        return super().parse_known_args(args, namespace)

    def unknown_options(self, tokens) -> list[str]:
        """The tokens that look like options (``--x``, ``--x=v``, ``-x``; not numbers) this parser does not have."""
        known = {o for a in self._actions for o in a.option_strings}
        out = []
        for t in tokens:
            if t == "--":
                break
            word = t.split("=", 1)[0]
            if t.startswith("-") and len(t) > 1 and word not in known and not _is_number(t):
                out.append(word)
        return out

    def unknown_option_message(self, word: str) -> str:
        from fab.config_keys import closest

        hint = closest(word, [o for a in self._actions for o in a.option_strings])
        return f"unrecognized option {word}" + (f"; did you mean {hint}?" if hint else f" (see {self.prog} --help)")

    def error(self, message):  # usage errors: one line, exit 2
        if message.startswith("the following arguments are required"):
            # a mistyped required option (`--printr`) is the cause: say that, not that --printer is missing
            unknown = self.unknown_options(getattr(self, "_argv", []))
            if unknown:
                message = self.unknown_option_message(unknown[0])
        m = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)$", message)
        if m:
            from fab.config_keys import closest

            hint = closest(m.group(1), re.findall(r"'([^']*)'", m.group(2)))
            message += f"; did you mean '{hint}'?" if hint else ""
        self.exit(USAGE, f"{self.prog}: error: {message}\n")


def _deepest_parser(parser: argparse.ArgumentParser, args) -> argparse.ArgumentParser:
    """The parser of the (sub)subcommand ``args`` was parsed for (``fab calibrate fit`` -> fit's)."""
    while True:
        subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        name = getattr(args, subs[0].dest, None) if subs else None
        if not subs or name not in subs[0].choices:
            return parser
        parser = subs[0].choices[name]


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def _refuse_unknown(parser: argparse.ArgumentParser, args, extra: list[str]) -> None:
    """Exit 2 naming the subcommand, the first unknown option and the option of that subcommand it is closest to."""
    target = _deepest_parser(parser, args)
    unknown = target.unknown_options(extra)
    if unknown:
        target.error(target.unknown_option_message(unknown[0]))
    target.error(f"unrecognized argument(s): {' '.join(extra)}")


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
    args, extra = parser.parse_known_args(argv)
    if extra:
        _refuse_unknown(parser, args, extra)
    if args.command is None:
        parser.print_help(sys.stderr)
        return USAGE
    _configure_logging(args.verbose, args.quiet)
    try:
        with warnings.catch_warnings():
            if args.quiet:  # errors only: library warnings (numpy, ezdxf, ...) too are silenced
                warnings.simplefilter("ignore")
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
