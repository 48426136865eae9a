"""`fab print` over a real pty against `python -m sim --pty` in another process, with faults switched on;
and a hard host crash (the process dies mid-job) followed by `fab print --resume`."""

import json
import signal
import subprocess
import sys

import pytest

sim = pytest.importorskip("sim")

from drivers.journal_file import read_journal  # noqa: E402
from driver_jobs import make_job  # noqa: E402

from pty_sim import ENV, FAB, stop_printer  # noqa: E402
# The host dies hard (no safe stop, no cleanup) once `layers` layers are done.
CRASHING_HOST = """
import os, sys
from drivers.clock import RealClock
from drivers.options import Connection, Operator, RunOptions
from drivers.session import print_job
def progress(done, total, eta, detail):
    if done == int(sys.argv[5]):
        os._exit(137)
print_job(sys.argv[1], RunOptions(RealClock(), Connection(sys.argv[2]), sys.argv[3],
                                  Operator(yes=True, progress=progress)), run_dir=sys.argv[4])
"""


def check_ledger(ledger, job_dir, exposures_s, frames_dir, run_dir, tolerance_s=0.1, recovery_s=0.0):
    """Wall-clock exposures over a pty. The board bounds each exposure (its light is on for the exposure and the
    guard, timed by its G4, plus ``recovery_s`` when a line of the burst had to be sent again) and the host's
    frames give the dose; the two run on different processes' clocks, so each is checked on its own, with room
    for scheduling jitter (the virtual-clock tests check the dose, their overlap, to 10 ms)."""
    import yaml
    from drivers.projector import read_record
    from drivers.runner import EXPOSURE_GUARD_S
    layers = yaml.safe_load((job_dir / "job.yaml").read_text())["layers"]
    retried = [r["layer"] for r in read_journal(run_dir / "journal.jsonl") if r["event"] == "exposure_retry"]
    intervals = ledger.light_intervals()
    # each layer lit once, and once more per retry (a light-on acknowledged too late: the mask was never shown)
    assert len(intervals) == len(layers) + len(retried)
    for layer, planned in zip(layers, exposures_s):
        mine = [iv for iv in intervals if iv.z_on_um == layer["z_um"]]
        assert len(mine) == 1 + retried.count(layer["index"])
        for iv in mine:
            lit_s = iv.t_off - iv.t_on
            assert not iv.moved and planned + EXPOSURE_GUARD_S - tolerance_s < lit_s < \
                planned + EXPOSURE_GUARD_S + recovery_s + tolerance_s, (iv, planned)
    frames = [f for f in read_record(frames_dir) if f["kind"] == "frame"]
    assert len(frames) == len(layers)
    for frame, planned in zip(frames, exposures_s):
        assert abs((frame["end_s"] - frame["start_s"]) - planned) < tolerance_s, (frame, planned)


def test_fab_print_over_a_real_pty_with_faults(pty_printer, tmp_path):
    job = make_job(tmp_path / "job", layers=3, exposure_s=0.4, feed_mm_min=600.0)
    proc, path, ledger_path = pty_printer(faults="checksum:0.1,lost_ok@14,resend_no_ok@20,busy@9", seed=2)
    run_dir = tmp_path / "run"
    out = subprocess.run([sys.executable, "-c", FAB, "print", str(job), "--port", path, "--projector",
                          f"record:{tmp_path / 'frames'}", "--yes", "--run-dir", str(run_dir)],
                         env=ENV, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == str(run_dir)
    ledger = stop_printer(proc, ledger_path)
    # resend_no_ok on a line of a burst: the client waits its 1 s grace for the ok, the light on behind black
    check_ledger(ledger, job, [0.4] * 3, tmp_path / "frames", run_dir, recovery_s=1.0)
    assert read_journal(run_dir / "journal.jsonl")[-1]["event"] == "completed"
    serial_log = (run_dir / "serial.log").read_text()
    assert "Resend" in serial_log  # the faults did happen


def test_a_hard_host_crash_resumes_with_no_layer_exposed_twice(pty_printer, tmp_path):
    job = make_job(tmp_path / "job", layers=4, exposure_s=0.3, feed_mm_min=600.0)
    proc, path, ledger_path = pty_printer(faults="checksum:0.05", seed=5)
    run_dir = tmp_path / "run"
    crashed = subprocess.run([sys.executable, "-c", CRASHING_HOST, str(job), path,
                              f"record:{tmp_path / 'frames'}", str(run_dir), "2"],
                             env=ENV, capture_output=True, text=True, timeout=120)
    assert crashed.returncode == 137, crashed.stderr
    journal = read_journal(run_dir / "journal.jsonl")
    assert [r["layer"] for r in journal if r["event"] == "layer_done"] == [0, 1]
    assert journal[-1]["event"] == "layer_done"  # no safe stop ran: the host just died
    resumed = subprocess.run([sys.executable, "-c", FAB, "print", "--resume", str(run_dir), "--port", path,
                              "--yes"], env=ENV, capture_output=True, text=True, timeout=120)
    assert resumed.returncode == 0, resumed.stderr
    ledger = stop_printer(proc, ledger_path)
    check_ledger(ledger, job, [0.3] * 4, tmp_path / "frames", run_dir)
    journal = read_journal(run_dir / "journal.jsonl")
    assert [r["layer"] for r in journal if r["event"] == "layer_done"] == [0, 1, 2, 3]
    assert json.loads((run_dir / "run.json").read_text())["port"] == path
    assert len(ledger.homings()) == 1  # resumed without homing again


def test_resume_is_refused_when_the_printer_was_restarted(pty_printer, tmp_path):
    job = make_job(tmp_path / "job", layers=3, exposure_s=0.3, feed_mm_min=600.0)
    proc, path, ledger_path = pty_printer()
    run_dir = tmp_path / "run"
    crashed = subprocess.run([sys.executable, "-c", CRASHING_HOST, str(job), path,
                              f"record:{tmp_path / 'frames'}", str(run_dir), "1"],
                             env=ENV, capture_output=True, text=True, timeout=120)
    assert crashed.returncode == 137
    stop_printer(proc, ledger_path)
    proc2, path2, _ = pty_printer()  # a new board: powered on again, its plate somewhere else
    resumed = subprocess.run([sys.executable, "-c", FAB, "print", "--resume", str(run_dir), "--port", path2,
                              "--yes"], env=ENV, capture_output=True, text=True, timeout=120)
    assert resumed.returncode == 3
    assert "rebooted" in resumed.stderr or "reports Z" in resumed.stderr, resumed.stderr


def test_ctrl_c_stops_safely_over_a_real_pty(pty_printer, tmp_path):
    job = make_job(tmp_path / "job", layers=3, exposure_s=1.5, feed_mm_min=600.0)
    proc, path, ledger_path = pty_printer()
    run_dir = tmp_path / "run"
    # started with SIGINT ignored, as a background job of a non-interactive shell (CI) or nohup starts it: the
    # print must still stop safely on SIGINT
    host = subprocess.Popen([sys.executable, "-c", FAB, "print", str(job), "--port", path, "--projector",
                             f"record:{tmp_path / 'frames'}", "--yes", "--run-dir", str(run_dir)],
                            env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    for line in host.stderr:  # progress lines: interrupt once the first layer is done
        if "1/3 layers" in line:
            host.send_signal(signal.SIGINT)
            break
    rest = host.stderr.read()
    rc = host.wait(timeout=60)
    assert rc == 130, f"exit {rc}: {rest}"
    assert "fab print: interrupted" in rest
    journal = read_journal(run_dir / "journal.jsonl")
    stopped = journal[-1]
    assert stopped["event"] == "stopped" and stopped["error"] == "KeyboardInterrupt"
    assert stopped["projector_black"] and stopped["light_off"]
    ledger = stop_printer(proc, ledger_path)
    assert not ledger.light_is_on()
    assert len(ledger.light_intervals()) in (1, 2)  # layer 0, and maybe part of layer 1
