"""``-q`` prints errors only, for every command: no progress, no warnings, no verdict, no step echo on stderr;
stdout keeps the results. Each case also runs without ``-q`` to show that there was something to silence."""

import json

import numpy as np
import pytest

from fab.cli import main
from tests.e2e.conftest import CUBE, PRINTER


def stderr_of(capsys, argv, rc=0) -> tuple[str, str]:
    capsys.readouterr()
    assert main(argv) == rc
    cap = capsys.readouterr()
    return cap.out, cap.err


def test_design_quiet(tmp_path, capsys):
    argv = ["design", str(CUBE), "--samples", "2000", "--unit-mm", "20"]
    out, err = stderr_of(capsys, argv + ["-o", str(tmp_path / "a")])
    assert "intake" in err  # progress
    out, err = stderr_of(capsys, ["-q"] + argv + ["-o", str(tmp_path / "b")])
    assert err == "" and "bundle written" in out


def test_plan_quiet(cube_run, tmp_path, capsys):
    d = cube_run[0]
    argv = ["plan", str(d), "--printer", str(PRINTER), "--policy", "rigid"]
    out, err = stderr_of(capsys, argv + ["-o", str(tmp_path / "a")])
    assert "warning:" in err and "fab plan: prints" in err and "[" in err  # warnings, verdict, progress
    out, err = stderr_of(capsys, argv + ["-o", str(tmp_path / "b"), "-q"])
    assert err == "" and "16 layers" in out


def test_print_quiet(cube_run, tmp_path, capsys):
    j = cube_run[1]
    argv = ["print", str(j), "--sim", "--yes"]
    out, err = stderr_of(capsys, argv + ["--run-dir", str(tmp_path / "a")])
    assert "fab print: 16 layer(s)" in err and "ledger matches" in err
    out, err = stderr_of(capsys, ["-q"] + argv + ["--run-dir", str(tmp_path / "b"), "--json"])
    assert err == ""
    s = json.loads(out)
    assert s["ledger"] == {"matches": True, "problems": []} and s["layers"] == 16 and s["clock"] == "virtual"
    assert s["run_dir"] == str(tmp_path / "b") and s["plan"]["hinges"]["count"] > 0
    assert list(s) == ["run_dir", "job_dir", "layers", "elapsed_s", "clock", "stats", "ledger", "plan", "warnings"]


def test_print_json_collects_the_drivers_warnings(cube_run, tmp_path, capsys):
    j = cube_run[1]
    out, err = stderr_of(capsys, ["-q", "print", str(j), "--sim", "--yes", "--run-dir", str(tmp_path / "r"),
                                  "--json", "--faults", "lost_ok:0.2", "--seed", "3"])
    s = json.loads(out)
    assert err == "" and s["stats"]["lost_oks_recovered"] > 0 and s["ledger"]["matches"]
    assert any("lost ok" in w for w in s["warnings"])


def test_report_and_inspect_quiet(cube_run, tmp_path, capsys):
    d, j, r = cube_run
    out, err = stderr_of(capsys, ["-q", "report", str(d), "--job", str(j), "--run", str(r),
                                  "-o", str(tmp_path / "r.html")])
    assert err == "" and "image(s)" in out
    out, err = stderr_of(capsys, ["-q", "inspect", str(j / "predicted.obj"), str(d), "--samples", "2000"])
    assert err == "" and "Hausdorff" in out


def test_make_quiet(tmp_path, capsys):
    argv = ["make", str(CUBE), "--printer", str(PRINTER), "--samples", "2000", "--unit-mm", "20"]
    out, err = stderr_of(capsys, argv + ["-o", str(tmp_path / "a")])
    assert "$ fab design" in err and "fab plan: prints" in err
    out, err = stderr_of(capsys, ["-q"] + argv + ["-o", str(tmp_path / "b")])
    assert err == "" and "design -> plan -> report" in out


def test_calibrate_quiet(tmp_path, capsys):
    from tests.calibration.test_calib_fit import synthetic_runs

    paths = synthetic_runs(tmp_path, np.random.default_rng(11), corrupt={(1, 5): 40.0})
    argv = ["calibrate", "fit", *map(str, paths)]
    out, err = stderr_of(capsys, argv + ["-o", str(tmp_path / "a.yaml")])
    assert "outlier" in err  # calibration.fit's warning
    out, err = stderr_of(capsys, ["-q"] + argv + ["-o", str(tmp_path / "b.yaml")])
    assert err == "" and "outlier" in out  # the result still names it


def test_quiet_still_prints_errors(tmp_path, capsys):
    out, err = stderr_of(capsys, ["-q", "plan", str(tmp_path / "none"), "--printer", str(PRINTER),
                                  "-o", str(tmp_path / "j")], rc=1)
    assert err.startswith("fab plan: error:") and err.count("\n") == 1 and out == ""


def test_make_forwards_max_predicted_error(tmp_path, capsys):
    out, err = stderr_of(capsys, ["-q", "make", str(CUBE), "--printer", str(PRINTER), "--samples", "2000",
                                  "--unit-mm", "20", "-o", str(tmp_path / "o"), "--max-predicted-error", "0.001"],
                         rc=1)
    assert err.startswith("fab make: error: the predicted part is ") and "--max-predicted-error 0.001 mm" in err
    assert (tmp_path / "o" / "design" / "report.json").is_file() and not (tmp_path / "o" / "job").exists()


@pytest.mark.parametrize("bad", ["x", "-1%"])
def test_make_checks_the_limit_before_designing(tmp_path, capsys, bad):
    with pytest.raises(SystemExit) as e:
        main(["make", str(CUBE), "--printer", str(PRINTER), "-o", str(tmp_path / "o"),
              f"--max-predicted-error={bad}"])
    assert e.value.code == 2 and not (tmp_path / "o").exists()
    assert capsys.readouterr().err.startswith("fab make: error: argument --max-predicted-error")
