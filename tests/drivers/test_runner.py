"""The runner end to end against the scripted firmware: the layer sequence, the safe stop, pause, resume."""

import json

import numpy as np
import pytest

from driver_fakes import FakeClock, FakePort, MiniMarlin
from drivers.errors import BoardReset, PrinterError, ResumeRefused, RunAborted
from drivers.job import load_job
from drivers.journal_file import read_journal
from drivers.projector import read_record
from drivers.runner import EXPOSURE_GUARD_S, Controls
from drivers.options import Connection, Operator, RunOptions
from drivers.session import print_job, resume_job
from driver_jobs import make_job


class Crash(Exception):
    """Stands in for the host dying: raised from the clock at a chosen time."""


class CrashClock(FakeClock):
    def __init__(self, crash_at=None):
        super().__init__(0.0)
        self.crash_at = crash_at

    def sleep(self, seconds):
        super().sleep(seconds)
        if self.crash_at is not None and self.t >= self.crash_at:
            self.crash_at = None
            raise Crash(f"host crashed at t={self.t:.2f}")


def run(tmp_path, job_dir, fw=None, clock=None, script=None, resume=False, yes=True, **operator):
    clock = clock or FakeClock(0.0)
    fw = fw or MiniMarlin(clock, script=script)
    opener = lambda url, baud: FakePort(fw)  # noqa: E731
    operator = Operator(yes=yes, **operator)
    if resume:  # the port and the projector are the run folder's
        return resume_job(tmp_path / "run", RunOptions(clock, Connection(opener=opener), operator=operator)), fw, clock
    options = RunOptions(clock, Connection("fake://", opener=opener), "record:@run", operator)
    return print_job(job_dir, options, run_dir=tmp_path / "run"), fw, clock


def light_intervals(fw):
    out, on = [], None
    for t, state in fw.light_log:
        if state and on is None:
            on = t
        elif not state and on is not None:
            out.append((on, t))
            on = None
    return out


def doses(fw, frames):
    """The seconds each mask was lit while the board's light was on: the overlap of the two, per frame."""
    out = []
    for row in frames:
        if row["kind"] != "frame":
            continue
        lit = sum(max(0.0, min(off, row["end_s"]) - max(on, row["start_s"])) for on, off in light_intervals(fw))
        if lit > 0:
            out.append(round(lit, 6))
    return out


def events(tmp_path):
    return read_journal(tmp_path / "run" / "journal.jsonl")


def test_a_job_runs_layer_by_layer(tmp_path):
    d = make_job(tmp_path / "job", layers=4, exposures=[6.0, 2.0, 2.5, 3.0])
    (run_dir, summary), fw, clock = run(tmp_path, d)
    job = load_job(d)
    # the firmware saw: home, move, barrier, position, light on, light off, per layer
    moves = [c for c in fw.received if c.startswith("G1")]
    assert moves == [f"G1 Z{layer.z_um / 1000:.3f} F60" for layer in job.layers]
    assert fw.received.count("G28 Z") == 1
    # the board bounds each exposure: light-on, G4 P<exposure + guard>, light-off went as one burst
    intervals = light_intervals(fw)
    assert EXPOSURE_GUARD_S == 0.5
    assert [round(b - a, 6) for a, b in intervals] == [6.5, 2.5, 3.0, 3.5]
    assert [c for c in fw.received if c.startswith("G4")] == ["G4 P6500", "G4 P2500", "G4 P3000", "G4 P3500"]
    # every exposure happened with the stage at the layer's Z and its mask on the projector, for its time
    rows = [r for r in read_record(run_dir / "frames") if r["kind"] == "frame"]
    assert len(rows) == 4
    for layer, row, (on, off) in zip(job.layers, rows, intervals):
        np.testing.assert_array_equal(np.array(__import__("PIL.Image").Image.open(run_dir / "frames" / row["file"])),
                                      job.load_mask(layer))
        assert on <= row["start_s"] and row["end_s"] <= off  # the mask only while the light is on
        assert row["end_s"] - row["start_s"] == pytest.approx(layer.exposure_s, abs=1e-9)
    assert doses(fw, rows) == [6.0, 2.0, 2.5, 3.0]
    ev = [e["event"] for e in events(tmp_path)]
    assert ev[0] == "run_start" and ev[-1] == "completed" and ev.count("layer_done") == 4
    log = (run_dir / "run.log").read_text()
    assert "job_sha256: " + job.sha256 in log and "numpy" in log
    assert json.loads((run_dir / "run.json").read_text())["job_sha256"] == job.sha256
    assert "> N0 M110 N0*125" in (run_dir / "serial.log").read_text()
    assert summary["layers"] == 4 and not fw.light


def test_projector_light_mode_exposes_by_showing(tmp_path):
    d = make_job(tmp_path / "job", layers=2, light_mode="projector", exposure_s=4.0)
    (run_dir, _), fw, clock = run(tmp_path, d)
    assert "M106 S255" not in fw.received
    rows = [r for r in read_record(run_dir / "frames") if r["kind"] == "frame"]
    assert [round(r["end_s"] - r["start_s"], 6) for r in rows] == [4.0, 4.0]


def test_a_declined_operator_step_aborts_before_any_motion(tmp_path):
    d = make_job(tmp_path / "job", layers=2)
    asked = []
    with pytest.raises(RunAborted, match="declined"):
        run(tmp_path, d, yes=False, prompt=lambda text: asked.append(text) or False)
    (stopped,) = [e for e in events(tmp_path) if e["event"] == "stopped"]
    assert asked == ["Place the film on the build plate, front side down."]
    assert stopped["phase"] == "operator" and stopped["projector_black"] and stopped["light_off"]


def test_the_operator_is_asked_at_the_film_flip(tmp_path):
    d = make_job(tmp_path / "job", layers=4, flip_at=2)
    asked = []
    (run_dir, _), fw, clock = run(tmp_path, d, yes=False, prompt=lambda text: asked.append(text) or True)
    assert len(asked) == 2 and "Flip" in asked[1]
    assert fw.received.count("G28 Z") == 2


def test_ctrl_c_during_an_exposure_stops_safely(tmp_path):
    d = make_job(tmp_path / "job", layers=3, exposure_s=5.0)

    class InterruptClock(CrashClock):
        pressed = False

        def sleep(self, seconds):
            super().sleep(seconds)
            if self.t >= 14.0 and fw_ref[0].light and not self.pressed:
                self.pressed = True  # one Ctrl-C
                raise KeyboardInterrupt
    clock = InterruptClock()
    fw_ref = [MiniMarlin(clock)]
    with pytest.raises(KeyboardInterrupt):
        run(tmp_path, d, fw=fw_ref[0], clock=clock)
    fw = fw_ref[0]
    assert not fw.light and fw.received[-1] == "M107"
    stopped = events(tmp_path)[-1]
    assert stopped["event"] == "stopped" and stopped["phase"] == "exposing"
    assert stopped["projector_black"] and stopped["light_off"] and not stopped["emergency_stop"]
    assert 0 < stopped["partial_exposure_s"] < 5.0
    rows = read_record(tmp_path / "run" / "frames")
    assert rows[-1]["kind"] == "black"


def test_a_board_reset_mid_move_stops_with_black_and_emergency_stop(tmp_path):
    d = make_job(tmp_path / "job", layers=3)
    with pytest.raises(BoardReset):
        run(tmp_path, d, script={"M400": None, 20: "reset"})
    stopped = events(tmp_path)[-1]
    assert stopped["event"] == "stopped" and stopped["error"] == "BoardReset"
    assert stopped["projector_black"] and stopped["emergency_stop"]
    with pytest.raises(ResumeRefused, match="reset"):
        run(tmp_path, d, resume=True)


def test_a_silent_printer_fails_with_exit_code_3(tmp_path):
    d = make_job(tmp_path / "job", layers=2)
    with pytest.raises(PrinterError) as e:
        run(tmp_path, d, script={"M106": "silence"})
    assert type(e.value).exit_code == 3
    stopped = events(tmp_path)[-1]
    assert stopped["phase"] == "exposing" and stopped["emergency_stop"] and stopped["projector_black"]


def test_pause_between_layers_and_resume(tmp_path):
    d = make_job(tmp_path / "job", layers=3)
    controls = Controls()

    class ResumingClock(FakeClock):
        def sleep(self, seconds):
            super().sleep(seconds)
            if controls.paused and self.t > paused_at[0] + 30:
                controls.resume()
    clock = ResumingClock(0.0)
    paused_at = [0.0]

    def progress(done, total, eta, detail):
        if done == 1:
            controls.pause()
            paused_at[0] = clock.t
    run(tmp_path, d, clock=clock, controls=controls, progress=progress)
    ev = [e["event"] for e in events(tmp_path)]
    assert ev.index("paused") < ev.index("resumed") and ev[-1] == "completed"
    assert ev.index("paused") > ev.index("layer_done")


def test_progress_reports_an_eta(tmp_path):
    d = make_job(tmp_path / "job", layers=4, exposure_s=10.0)
    seen = []
    run(tmp_path, d, progress=lambda done, total, eta, detail: seen.append((done, total, eta)))
    assert [s[0] for s in seen] == [0, 1, 2, 3, 4] and seen[-1][2] == 0
    assert seen[0][2] == pytest.approx(190, rel=0.05)  # planned: 40 s of exposure, homing from the top (150 s)
    assert seen[1][2] == pytest.approx(30, rel=0.2)


def test_abort_from_the_keyboard_during_an_exposure(tmp_path):
    d = make_job(tmp_path / "job", layers=3, exposure_s=5.0)
    controls = Controls()
    clock = FakeClock(0.0)
    fw = MiniMarlin(clock)
    orig = clock.sleep

    def sleep(s):
        orig(s)
        if fw.light:
            controls.abort("q pressed")
    clock.sleep = sleep
    with pytest.raises(RunAborted, match="q pressed"):
        run(tmp_path, d, fw=fw, clock=clock, controls=controls)
    assert not fw.light


def test_resume_after_a_crash_between_layers_exposes_no_layer_twice(tmp_path):
    d = make_job(tmp_path / "job", layers=5, exposure_s=3.0)
    clock = CrashClock(crash_at=None)
    fw = MiniMarlin(clock)
    # crash while moving to layer 2
    orig = fw.execute

    def execute(cmd):
        out = orig(cmd)
        if cmd.startswith("G1") and fw.received.count("M107") == 2:
            clock.crash_at = clock.t
        return out
    fw.execute = execute
    with pytest.raises(Crash):
        run(tmp_path, d, fw=fw, clock=clock)
    assert len(light_intervals(fw)) == 2
    fw.execute = orig
    fw.outbox.clear()
    (run_dir, summary), fw, clock = run(tmp_path, d, fw=fw, clock=clock, resume=True)
    assert summary["layers"] == 3
    assert doses(fw, read_record(run_dir / "frames")) == [3.0] * 5
    ev = [e["event"] for e in events(tmp_path)]
    assert ev.count("layer_done") == 5 and ev.count("exposure_start") == 5 and "resume" in ev


def test_resume_refuses_after_a_crash_during_an_exposure(tmp_path):
    d = make_job(tmp_path / "job", layers=3, exposure_s=5.0)
    clock = CrashClock(crash_at=8.0)  # layer 1 is exposed from about 6.2 s to 11.2 s
    fw = MiniMarlin(clock)
    with pytest.raises(Crash):
        run(tmp_path, d, fw=fw, clock=clock)
    with pytest.raises(ResumeRefused, match="interrupted during its exposure"):
        run(tmp_path, d, fw=fw, clock=clock, resume=True)


def test_resume_refuses_when_the_stage_moved(tmp_path):
    d = make_job(tmp_path / "job", layers=4, exposure_s=3.0)
    clock = CrashClock()
    fw = MiniMarlin(clock)
    orig = fw.execute

    def execute(cmd):
        out = orig(cmd)
        if cmd.startswith("G1") and fw.received.count("M107") == 2:  # moving to layer 2
            clock.crash_at = clock.t
        return out
    fw.execute = execute
    with pytest.raises(Crash):
        run(tmp_path, d, fw=fw, clock=clock)
    fw.execute = orig
    fw.outbox.clear()
    fw.z_mm = 42.0
    with pytest.raises(ResumeRefused, match="reports Z = 42.0 mm"):
        run(tmp_path, d, fw=fw, clock=clock, resume=True)


def test_resume_refuses_when_the_board_rebooted_on_connect(tmp_path):
    d = make_job(tmp_path / "job", layers=4, exposure_s=3.0)
    clock = CrashClock()
    fw = MiniMarlin(clock)
    orig = fw.execute

    def execute(cmd):
        out = orig(cmd)
        if cmd.startswith("G1") and fw.received.count("M107") == 1:  # moving to layer 1
            clock.crash_at = clock.t
        return out
    fw.execute = execute
    with pytest.raises(Crash):
        run(tmp_path, d, fw=fw, clock=clock)
    fresh = MiniMarlin(clock)  # a new board: prints start
    with pytest.raises(ResumeRefused, match="rebooted"):
        run(tmp_path, d, fw=fresh, clock=clock, resume=True)


def test_a_completed_run_cannot_be_resumed_and_a_run_dir_is_not_reused(tmp_path):
    d = make_job(tmp_path / "job", layers=2)
    run(tmp_path, d)
    with pytest.raises(ResumeRefused, match="already completed"):
        run(tmp_path, d, resume=True)
    from drivers.errors import JobError
    with pytest.raises(JobError, match="already holds a run"):
        run(tmp_path, d)


def test_a_bad_job_sends_nothing(tmp_path):
    from drivers.errors import JobError
    d = make_job(tmp_path / "job", layers=2)
    (d / "masks/0001.png").unlink()
    clock = FakeClock()
    fw = MiniMarlin(clock)
    with pytest.raises(JobError):
        run(tmp_path, d, fw=fw, clock=clock)
    assert fw.raw == []


def test_resume_after_a_hard_crash_with_no_safe_stop(tmp_path, monkeypatch):
    """kill -9 of the host between layers: no safe stop ran, the journal ends after a layer_done."""
    from drivers import runner
    d = make_job(tmp_path / "job", layers=4, exposure_s=3.0)
    clock = CrashClock()
    fw = MiniMarlin(clock)
    orig = fw.execute

    def execute(cmd):
        out = orig(cmd)
        if cmd.startswith("G1") and fw.received.count("M107") == 1:
            clock.crash_at = clock.t
        return out
    fw.execute = execute
    monkeypatch.setattr(runner.Safety, "__exit__", lambda self, *exc: False)  # the host just dies
    with pytest.raises(Crash):
        run(tmp_path, d, fw=fw, clock=clock)
    monkeypatch.undo()
    assert events(tmp_path)[-1]["event"] == "move"
    fw.execute = orig
    fw.outbox.clear()
    (run_dir, summary), fw, clock = run(tmp_path, d, fw=fw, clock=clock, resume=True)
    assert doses(fw, read_record(run_dir / "frames")) == [3.0] * 4
    assert summary["layers"] == 3
