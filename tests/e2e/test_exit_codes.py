"""The same exit codes from every subcommand (docs/exit-codes.md): 2 usage, 1 user-fixable, 3 printer, 130 Ctrl-C."""

import pytest

from fab.cli import COMMANDS, main
from tests.e2e.conftest import CUBE, PRINTER


@pytest.mark.parametrize("name", list(COMMANDS))
def test_unknown_option_is_usage_error(name, capsys):
    with pytest.raises(SystemExit) as exc:
        main([name, "--no-such-option"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "error:" in err and "Traceback" not in err


@pytest.mark.parametrize("name", list(COMMANDS))
def test_help_is_ok(name, capsys):
    with pytest.raises(SystemExit) as exc:
        main([name, "--help"])
    assert exc.value.code == 0
    assert "usage: fab " + name in capsys.readouterr().out


def test_no_command_is_usage_error(capsys):
    assert main([]) == 2


def test_ctrl_c_in_make_is_130(tmp_path, monkeypatch, capsys):
    import fab.pipeline

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(fab.pipeline, "design_mesh", interrupted)
    assert main(["make", str(CUBE), "--printer", str(PRINTER), "-o", str(tmp_path / "o")]) == 130
    assert capsys.readouterr().err.strip().endswith("fab make: interrupted")


def test_printer_trouble_in_make_is_3_and_the_report_is_still_written(tmp_path, capsys):
    out = tmp_path / "o"
    rc = main(["-q", "make", str(CUBE), "--printer", str(PRINTER), "--samples", "2000", "--unit-mm", "20",
               "--port", str(tmp_path / "no-such-port"), "--projector", f"record:{tmp_path / 'frames'}", "--yes",
               "-o", str(out)])
    assert rc == 3
    err = capsys.readouterr().err
    assert "fab make: error:" in err and "Traceback" not in err
    assert (out / "job" / "job.yaml").is_file()
    # the run stopped while connecting; the page made after it says so, and that the stop was safe
    page = (out / "report.html").read_text()
    assert "stopped at" in page and "connecting" in page and "projector black: True" in page
