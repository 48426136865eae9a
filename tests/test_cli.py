"""The CLI's contract: --help, --version, usage errors exit 2, and user errors are one line, not a traceback."""

import pytest

from fab import __version__
from fab.cli import main


def test_version(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out.strip() == f"fab {__version__}"


def test_help_lists_subcommands(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    assert "design" in out and "exit codes" in out


def test_no_subcommand_is_usage_error(capsys):
    assert main([]) == 2


def test_unknown_option_is_usage_error(capsys):
    with pytest.raises(SystemExit) as e:
        main(["design", "--no-such-option"])
    assert e.value.code == 2


@pytest.mark.parametrize("argv, verbose, quiet", [
    (["design", "m.obj", "-o", "d"], 0, False),
    (["-v", "design", "m.obj", "-o", "d"], 1, False),
    (["design", "m.obj", "-o", "d", "-v"], 1, False),
    (["design", "m.obj", "-o", "d", "-vv"], 2, False),
    (["-q", "design", "m.obj", "-o", "d"], 0, True),
    (["plan", "b", "--printer", "p.yaml", "-o", "j", "-q"], 0, True),
])
def test_verbosity_flags_before_or_after_the_command(argv, verbose, quiet):
    from fab.cli import build_parser

    ns = build_parser().parse_args(argv)
    assert (ns.verbose, ns.quiet) == (verbose, quiet)
