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
