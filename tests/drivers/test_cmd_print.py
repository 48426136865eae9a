"""`fab print` in-process: dry runs against the simulator, exit codes, the run folder."""

import json
import time

import pytest

pytest.importorskip("sim")

import fab.cli  # noqa: E402
from driver_jobs import make_job  # noqa: E402


@pytest.fixture
def fab_main(monkeypatch):
    # only this branch's subcommand: the CLI skeleton may list modules other branches provide
    monkeypatch.setattr(fab.cli, "COMMANDS", {"print": "fab.cmd_print"})
    return fab.cli.main


def test_dry_run_prints_the_run_folder_and_matches_the_ledger(fab_main, tmp_path, capsys):
    job = make_job(tmp_path / "job", layers=4, flip_at=2)
    rc = fab_main(["print", str(job), "--sim", "--yes", "--run-dir", str(tmp_path / "run")])
    out, err = capsys.readouterr()
    assert rc == 0, err
    assert out.strip() == str(tmp_path / "run")
    assert "ledger matches the job" in err and "4/4 layers" in err
    for name in ("run.json", "run.log", "journal.jsonl", "serial.log", "ledger.json", "frames/index.csv"):
        assert (tmp_path / "run" / name).exists(), name
    assert json.loads((tmp_path / "run" / "run.json").read_text())["config"]["sim"] is True


def test_dry_run_with_recoverable_faults(fab_main, tmp_path, capsys):
    job = make_job(tmp_path / "job", layers=4)
    rc = fab_main(["print", str(job), "--sim", "--yes", "--faults", "checksum:0.1,lost_ok:0.05", "--seed", "3",
                   "--run-dir", str(tmp_path / "run")])
    assert rc == 0, capsys.readouterr().err


def test_a_printer_fault_exits_3_and_says_where_the_run_is(fab_main, tmp_path, capsys):
    job = make_job(tmp_path / "job", layers=4)
    rc = fab_main(["print", str(job), "--sim", "--yes", "--faults", "fatal@20", "--run-dir", str(tmp_path / "run")])
    err = capsys.readouterr().err
    assert rc == 3
    assert "fab print: error: the printer halted" in err and str(tmp_path / "run") in err
    assert "Traceback" not in err


def test_a_bad_job_exits_1_with_one_line(fab_main, tmp_path, capsys):
    job = make_job(tmp_path / "job", layers=2)
    (job / "masks/0001.png").unlink()
    rc = fab_main(["print", str(job), "--sim", "--yes", "--run-dir", str(tmp_path / "run")])
    err = capsys.readouterr().err
    assert rc == 1 and "mask file not found" in err
    assert not (tmp_path / "run" / "journal.jsonl").exists()


@pytest.mark.parametrize("argv, fragment", [
    (["print"], "JOB_DIR is required"),
    (["print", "J"], "needs --port PORT and --projector SPEC"),
    (["print", "J", "--sim", "--port", "/dev/ttyACM0"], "exclude each other"),
    (["print", "J", "--faults", "checksum:0.1", "--port", "p", "--projector", "record:x"], "only apply with --sim"),
    (["print", "--resume", "R", "--sim"], "--resume cannot use --sim"),
    (["print", "J", "--sim", "--projector", "window:1"], "--projector does not apply"),
])
def test_option_errors_are_usage_errors(fab_main, argv, fragment, capsys):
    assert fab_main(argv) == 2
    assert fragment in capsys.readouterr().err


def test_a_bad_fault_spec_is_a_usage_error(fab_main, tmp_path, capsys):
    job = make_job(tmp_path / "job", layers=2)
    with pytest.raises(SystemExit) as e:
        fab_main(["print", str(job), "--sim", "--faults", "chekcsum:0.1", "--run-dir", str(tmp_path / "r")])
    assert e.value.code == 2 and not (tmp_path / "r").exists()
    assert "did you mean" in capsys.readouterr().err


def test_unknown_option_is_usage(fab_main):
    with pytest.raises(SystemExit) as e:
        fab_main(["print", "--no-such"])
    assert e.value.code == 2


def test_a_40_minute_job_dry_runs_in_seconds(fab_main, tmp_path, capsys):
    """Benchmark figure, not a timed assertion: 240 layers x 10 s = 40 min of exposure, plus moves."""
    job = make_job(tmp_path / "job", layers=240, exposure_s=10.0, size=(64, 36), flip_at=120)
    t0 = time.perf_counter()
    rc = fab_main(["-q", "print", str(job), "--sim", "--yes", "--run-dir", str(tmp_path / "run")])
    wall = time.perf_counter() - t0
    journal = [json.loads(line) for line in (tmp_path / "run" / "journal.jsonl").read_text().splitlines()]
    virtual = journal[-1]["t"] - journal[0]["t"]
    capsys.readouterr()
    assert rc == 0 and virtual > 40 * 60
    print(f"\n40-minute job: {virtual / 60:.1f} min of virtual print time dry-ran in {wall:.2f} s wall")


def test_keys_pause_resume_and_abort(capsys):
    from drivers.controls import Controls
    from fab.cmd_print import _Keyboard
    controls = Controls()
    keyboard = _Keyboard(controls, prompting=True)  # no reader thread: drive it by hand
    try:
        keyboard.key("p\n")
        assert controls.paused
        keyboard.key("r\n")
        keyboard.key(" Q \n")
        assert not controls.paused and controls.aborted
        keyboard._on_tstp(None, None)  # Ctrl-Z toggles pause, never suspends
        assert controls.paused
    finally:
        keyboard.close()


def test_an_operator_prompt_reads_enter_or_q(monkeypatch, capsys):
    import io

    from fab.cmd_print import _prompt
    monkeypatch.setattr("sys.stdin", io.StringIO("\n"))
    assert _prompt("Flip the film") is True
    monkeypatch.setattr("sys.stdin", io.StringIO("q\n"))
    assert _prompt("Flip the film") is False
    monkeypatch.setattr("sys.stdin", io.StringIO(""))
    assert _prompt("Flip the film") is False  # end of input: never continue unattended
    assert "Flip the film" in capsys.readouterr().err
