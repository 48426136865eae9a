"""`fab make`: design -> plan -> print --sim -> report in one command, its summary, and its usage errors."""

import json

import pytest

from fab.cli import main
from tests.e2e.conftest import CUBE, PRINTER


def make(out, *extra):
    return main(["-q", "make", str(CUBE), "--printer", str(PRINTER), "--samples", "2000", "--unit-mm", "20",
                 "-o", str(out), *extra])


def test_make_sim_end_to_end_json(tmp_path, capsys):
    out = tmp_path / "out"
    assert make(out, "--sim", "--yes", "--json") == 0
    s = json.loads(capsys.readouterr().out)
    assert s["steps"] == ["design", "plan", "print", "report"] and s["printed"] is True
    for key, name in (("design", "folded.obj"), ("job", "job.yaml"), ("run", "journal.jsonl")):
        assert (out / key / name).is_file() and s[key] == str(out / key)
    assert (out / "report.html").is_file() and s["report_images"] == 3 + 4  # pair, heat map, predicted print, 4 masks
    assert json.loads((out / "make.json").read_text()) == s
    assert '"event": "completed"' in (out / "run" / "journal.jsonl").read_text().splitlines()[-1]
    # again into the same folder: refused without --force
    assert make(out, "--sim", "--yes") == 1
    assert "pass --force" in capsys.readouterr().err


def test_make_without_printer_stops_after_plan(tmp_path, capsys):
    out = tmp_path / "out"
    assert make(out) == 0
    stdout = capsys.readouterr().out
    assert "design -> plan -> report" in stdout and "nothing printed" in stdout
    assert f"report:        {out / 'report.html'}" in stdout
    assert (out / "job" / "job.yaml").is_file() and not (out / "run").exists()


@pytest.mark.parametrize("extra,needle", [
    (["--sim", "--port", "/dev/ttyACM0"], "--sim does not go with"),
    (["--port", "/dev/ttyACM0"], "needs both --port and --projector"),
])
def test_option_conflicts_are_usage_errors(tmp_path, capsys, extra, needle):
    assert make(tmp_path / "out", *extra) == 2
    assert needle in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_missing_mesh_is_a_user_error(tmp_path, capsys):
    rc = main(["make", str(tmp_path / "nope.obj"), "--printer", str(PRINTER), "-o", str(tmp_path / "o")])
    assert rc == 1
    err = capsys.readouterr().err
    assert err == f"fab make: error: mesh {tmp_path / 'nope.obj'} does not exist\n"
    assert not (tmp_path / "o").exists()


def test_bad_printer_profile_is_found_first(tmp_path, capsys):
    (tmp_path / "p.yaml").write_text("projector: [1, 2\n")
    assert main(["make", str(CUBE), "--printer", str(tmp_path / "p.yaml"), "-o", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("fab make: error:") and "$ fab design" not in err


def test_make_designs_for_the_printer_unless_geometric(tmp_path):
    printed = tmp_path / "printer"
    assert make(printed) == 0
    rep = json.loads((printed / "design" / "report.json").read_text())
    assert rep["printer"]["name"] and rep["printable"]["panels_vanished"] == 0
    job = json.loads((printed / "job" / "report.json").read_text())
    assert job["hinges"]["unreachable"] == [] and job["panels_vanished"] == 0
    geo = tmp_path / "geometric"
    assert make(geo, "--geometric") == 0
    assert "printer" not in json.loads((geo / "design" / "report.json").read_text())
