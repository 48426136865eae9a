"""Nothing left lit: the light goes off at every connect before anything else, the board bounds each exposure,
a dead host (kill -9) cannot leave the light on, a run folder and a port serve one print at a time, and the key
reader of `fab print` ends with the print.

The kill tests run `python -m sim --pty` and real host processes, in wall time (short exposures); everything
else runs on the simulator's virtual clock or the scripted firmware."""

import json
import os
import signal
import subprocess
import sys
import threading

import pytest

sim = pytest.importorskip("sim")

import fab.cli  # noqa: E402
from driver_fakes import FakeClock, FakePort, MiniMarlin  # noqa: E402
from driver_jobs import make_job  # noqa: E402
from drivers import runner, safe_stop  # noqa: E402
from drivers.port import open_port  # noqa: E402
from drivers.errors import PortError, PrinterError, RunAborted, RunFolderError  # noqa: E402
from drivers.journal_file import read_journal  # noqa: E402
from drivers.projector import read_record  # noqa: E402
from drivers.controls import Controls  # noqa: E402
from drivers.runner import EXPOSURE_GUARD_S  # noqa: E402
from drivers.options import Connection, Operator, RunOptions  # noqa: E402
from drivers.session import RunLock, print_job  # noqa: E402
from fab.cmd_print import _Keyboard  # noqa: E402
from fab.dry_run import ledger_problems  # noqa: E402

from pty_sim import ENV, FAB, stop_printer  # noqa: E402
# A host that says "lit" on stdout once the mask of its n-th exposure is on the projector (the light is on), and
# goes on printing until it is killed.
LIT_HOST = """
import sys
from drivers import projector
from drivers.clock import RealClock
from drivers.options import Connection, Operator, RunOptions
from drivers.session import print_job
shown = []
show = projector.RecordProjector.show
def announce(self, frame):
    show(self, frame)
    shown.append(1)
    if len(shown) == int(sys.argv[5]):
        print("lit", flush=True)
projector.RecordProjector.show = announce
print_job(sys.argv[1], RunOptions(RealClock(), Connection(sys.argv[2]), sys.argv[3], Operator(yes=True)),
          run_dir=sys.argv[4])
"""
MOTION = ("z", "homed", "motion_aborted")


@pytest.fixture
def fab_main(monkeypatch):
    monkeypatch.setattr(fab.cli, "COMMANDS", {"print": "fab.cmd_print"})
    return fab.cli.main


def first_motion_after(ledger, t_s):
    return min(e.t_s for e in ledger.events if e.kind in MOTION and e.t_s > t_s)


# ---------------------------------------------------------------- every connect: light off, projector black first

def strand_the_light(printer):
    """What a host that died leaves behind: the board's light on, nothing queued to switch it off."""
    printer.connect()
    printer.write(b"M106 S255\n")
    printer.clock.sleep(5.0)
    printer.hangup()
    assert printer.ledger.light_is_on()


def print_on(printer, job, run_dir):
    """Print ``job`` on the simulated ``printer`` over its virtual serial port, into ``run_dir``."""
    url = sim.open_url(printer)
    try:
        print_job(job, RunOptions(printer.clock, Connection(url), "record:@run", Operator(yes=True)),
                  run_dir=run_dir)
    finally:
        sim.forget(url)


def test_every_connect_switches_the_light_off_before_anything_else(tmp_path):
    printer = sim.Simulator()
    strand_the_light(printer)
    print_on(printer, make_job(tmp_path / "job", layers=2), tmp_path / "run")
    stray = printer.ledger.light_intervals()[0]
    second_open = [e.t_s for e in printer.ledger.of_kind("connect")][1]
    first_line_after = next((t, line) for t, d, line in printer.transcript if d == ">" and t >= second_open)
    assert first_line_after[1] == "M107"  # the light-off goes first, unnumbered, before the M110 handshake
    m110_at = next(t for t, d, line in printer.transcript if d == ">" and "M110" in line and t >= second_open)
    assert stray.t_off < m110_at  # off before the handshake ran, let alone homing or a move
    assert stray.t_off < first_motion_after(printer.ledger, second_open)
    assert stray.t_off - second_open < 0.01
    # the projector was black before the port was opened
    frames = read_record(tmp_path / "run" / "frames")
    assert frames[0]["kind"] == "black" and frames[0]["start_s"] <= second_open
    assert ledger_problems(tmp_path / "run", printer.ledger) == []  # the stray light gave no dose


def test_the_connect_waits_out_a_dead_hosts_burst_before_its_handshake(tmp_path):
    """A host that died mid-exposure left light-on, dwell and light-off in the board: the new host's light-off
    and handshake queue behind them, and the oks of those lines are skipped as stale (M115 is the fence)."""
    printer = sim.Simulator()
    printer.connect()
    for line in ("N0 M110 N0", "N1 M106 S255", "N2 G4 P8000", "N3 M107"):
        printer.write((sim.numbered(int(line.split()[0][1:]), line.split(" ", 1)[1]) + "\n").encode())
    printer.clock.sleep(1.0)
    printer.hangup()
    print_on(printer, make_job(tmp_path / "job", layers=2), tmp_path / "run")
    stray = printer.ledger.light_intervals()[0]
    assert stray.t_off - stray.t_on == pytest.approx(8.0, abs=0.01)  # the dead host's dwell ran its course
    assert stray.t_off < first_motion_after(printer.ledger, stray.t_on)
    assert ledger_problems(tmp_path / "run", printer.ledger) == []


# ---------------------------------------------------------------- the board bounds the exposure

def die_when_lit(printer, job, run_dir):
    """Print until the second layer's mask is on the projector (the light on), then die there with no safe stop
    and no cleanup of the board, as kill -9 would."""
    from drivers import projector

    class Dead(BaseException):
        pass

    show = projector.RecordProjector.show
    shown = []

    def show_then_die(self, frame):
        show(self, frame)
        shown.append(1)
        if len(shown) == 2:
            raise Dead("the host died")
    url = sim.open_url(printer)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(projector.RecordProjector, "show", show_then_die)
        mp.setattr(runner.Safety, "__exit__", lambda self, *exc: False)
        try:
            with pytest.raises(Dead):
                print_job(job, RunOptions(printer.clock, Connection(url), "record:@run", Operator(yes=True)),
                          run_dir=run_dir)
        finally:
            sim.forget(url)
    assert printer.ledger.light_is_on()
    return printer.ledger


def test_a_dead_host_leaves_the_light_on_no_longer_than_the_boards_dwell(tmp_path):
    job = make_job(tmp_path / "job", layers=3, exposure_s=4.0)
    printer = sim.Simulator()
    ledger = die_when_lit(printer, job, tmp_path / "run")
    died_at = printer.clock.monotonic()
    printer.clock.sleep(600.0)  # nobody is left to switch it off
    lit = ledger.light_intervals()[1]
    assert lit.t_on <= died_at < lit.t_off  # it was on when the host died
    # the board switched it off itself, at the end of its dwell: the exposure and the guard
    assert lit.t_off - lit.t_on == pytest.approx(4.0 + EXPOSURE_GUARD_S, abs=0.005)
    assert not ledger.light_is_on() and len(ledger.light_intervals()) == 2


def test_where_the_firmware_drops_lines_silently_only_the_next_connect_switches_it_off(tmp_path):
    """RepRapFirmware drops a corrupted line without a word: a burst could lose its dwell unseen, so the host times
    the light itself there (docs/printing.md), and a host that dies leaves it on until a host connects again."""
    job = make_job(tmp_path / "job", layers=3, exposure_s=4.0)
    printer = sim.Simulator(dialect="reprap")
    ledger = die_when_lit(printer, job, tmp_path / "run")
    assert "G4" not in " ".join(printer.host_lines())
    printer.clock.sleep(600.0)
    assert ledger.light_is_on()  # the limit of a host-timed light
    print_on(printer, job, tmp_path / "run2")
    lit = ledger.light_intervals()[1]
    reconnect = ledger.of_kind("connect")[1].t_s
    assert reconnect < lit.t_off < reconnect + 0.01 and lit.t_off < first_motion_after(ledger, reconnect)


def test_each_exposure_is_one_burst_and_the_dose_is_exact(tmp_path):
    printer = sim.Simulator()
    job = make_job(tmp_path / "job", layers=3, exposures=[2.0, 3.5, 1.25])
    print_on(printer, job, tmp_path / "run")
    sent = [(t, line) for t, d, line in printer.transcript if d == ">"]
    for dwell_ms in (round((e + EXPOSURE_GUARD_S) * 1000) for e in (2.0, 3.5, 1.25)):
        k = next(i for i, (_, line) in enumerate(sent) if line.startswith("N") and f"G4 P{dwell_ms}*" in line)
        on, dwell, off = sent[k - 1], sent[k], sent[k + 1]
        assert "M106 S255" in on[1] and "M107" in off[1]
        assert on[0] == dwell[0] == off[0]  # written together, before any reply was read
    for iv, exposure in zip(printer.ledger.light_intervals(), (2.0, 3.5, 1.25)):
        assert iv.t_off - iv.t_on == pytest.approx(exposure + EXPOSURE_GUARD_S, abs=0.005)
    assert ledger_problems(tmp_path / "run", printer.ledger) == []  # the dose: mask shown x light on, to 10 ms
    ends = [r for r in read_journal(tmp_path / "run" / "journal.jsonl") if r["event"] == "exposure_end"]
    assert [r["light"] for r in ends] == ["board-bounded"] * 3


def run_fake(tmp_path, job_dir, fw, clock, **operator):
    connection = Connection("fake://", opener=lambda url, baud: FakePort(fw))
    return print_job(job_dir, RunOptions(clock, connection, "record:@run", Operator(yes=True, **operator)),
                     run_dir=tmp_path / "run")


def test_a_lost_ok_for_the_light_on_is_exposed_again_with_no_dose_given(tmp_path):
    job = make_job(tmp_path / "job", layers=2, exposure_s=3.0)
    clock = FakeClock(0.0)
    fw = MiniMarlin(clock, script={"M106": "lose_ok"})  # the first light-on's ok never comes
    run_fake(tmp_path, job, fw, clock)
    journal = read_journal(tmp_path / "run" / "journal.jsonl")
    retries = [r for r in journal if r["event"] == "exposure_retry"]
    assert [r["layer"] for r in retries] == [0]
    assert fw.received.count("M106 S255") == 3  # layer 0 twice, layer 1 once
    frames = [r for r in read_record(tmp_path / "run" / "frames") if r["kind"] == "frame"]
    assert [round(f["end_s"] - f["start_s"], 6) for f in frames] == [3.0, 3.0]  # no mask shown in the retry
    first_on = fw.light_log[0][0]
    assert frames[0]["start_s"] > first_on + 3.0 + EXPOSURE_GUARD_S  # after the first burst's light went off


def test_a_lost_ok_in_a_burst_is_recovered_even_when_probe_answers_are_lost_too(tmp_path):
    """Plain oks name no line: the light-on's lost ok shows as the light-off's missing. The oks that did come
    prove the board alive, so the client probes as long as after a command's own ok (4 probes, not 2)."""
    lost = []

    def lose_two_probe_answers(fw, n, cmd):
        fw.expected += 1
        fw.received.append(cmd)
        lost.append(n)  # run, but its answer never comes
        if len(lost) < 2:
            fw.script["M105"] = lose_two_probe_answers
        return True
    job = make_job(tmp_path / "job", layers=1, exposure_s=2.0)
    clock = FakeClock(0.0)
    fw = MiniMarlin(clock, script={"M106": "lose_ok", "M105": lose_two_probe_answers})
    _, summary = run_fake(tmp_path, job, fw, clock)
    assert len(lost) == 2 and fw.received.count("M105") == 3
    assert summary["stats"]["lost_oks_recovered"] >= 1
    frames = [r for r in read_record(tmp_path / "run" / "frames") if r["kind"] == "frame"]
    assert [round(f["end_s"] - f["start_s"], 6) for f in frames] == [2.0]


def test_a_board_that_ends_its_dwell_early_stops_the_run(tmp_path):
    """A firmware that does not know G4 answers ok at once and runs the light-off: the dose would be short."""
    def no_dwell(fw, n, cmd):
        fw.expected += 1
        fw.received.append(cmd)
        fw.say('echo:Unknown command: "G4"', "ok")
        return True
    job = make_job(tmp_path / "job", layers=2, exposure_s=3.0)
    clock = FakeClock(0.0)
    fw = MiniMarlin(clock, script={"G4": no_dwell})
    with pytest.raises(PrinterError, match="ended its dwell"):
        run_fake(tmp_path, job, fw, clock)
    stopped = read_journal(tmp_path / "run" / "journal.jsonl")[-1]
    assert stopped["event"] == "stopped" and stopped["projector_black"] and stopped["light_off"]
    assert read_record(tmp_path / "run" / "frames")[-1]["kind"] == "black" and not fw.light


def test_an_abort_with_a_long_dwell_left_stops_the_board_at_once(tmp_path, monkeypatch):
    """q pressed 2 s into a 60 s exposure: black first, then M112 (the board would dwell 58 s more)."""
    from drivers import projector
    job = make_job(tmp_path / "job", layers=2, exposure_s=60.0)
    clock = FakeClock(0.0)
    fw = MiniMarlin(clock)
    controls = Controls()
    show = projector.RecordProjector.show
    abort_at = []

    def show_and_plan_an_abort(self, frame):
        show(self, frame)
        abort_at.append(clock.t + 2.0)
    sleep = clock.sleep

    def sleep_then_abort(seconds):
        sleep(seconds)
        if abort_at and clock.t >= abort_at[0]:
            controls.abort("q pressed")
    clock.sleep = sleep_then_abort
    monkeypatch.setattr(projector.RecordProjector, "show", show_and_plan_an_abort)
    with pytest.raises(RunAborted):
        run_fake(tmp_path, job, fw, clock, controls=controls)
    stopped = read_journal(tmp_path / "run" / "journal.jsonl")[-1]
    assert stopped["phase"] == "exposing" and stopped["projector_black"] and stopped["emergency_stop"]
    assert stopped["partial_exposure_s"] == pytest.approx(2.0, abs=0.2)
    assert stopped["board_dwell_left_s"] > safe_stop.STOP_WAIT_MAX_S
    assert fw.raw[-1] == "M112" and not fw.light
    assert fw.light_log[-1] == (pytest.approx(abort_at[0], abs=0.2), False)  # off at once, not 58 s later


# ---------------------------------------------------------------- one print per run folder, one host per port

def test_a_run_folder_is_locked_for_the_length_of_a_run(tmp_path, fab_main, capsys):
    job = make_job(tmp_path / "job", layers=2)
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    with RunLock(run_dir):  # another fab print has it
        rc = fab_main(["print", str(job), "--sim", "--yes", "--run-dir", str(run_dir)])
        err = capsys.readouterr().err
        assert rc == 1, err
        assert err.strip().count("\n") == 0 and "in use by another fab print" in err
        assert list(run_dir.iterdir()) == []  # nothing of the refused print was written (no ledger.json either)
        with pytest.raises(RunFolderError):
            RunLock(run_dir).acquire()
    assert fab_main(["print", str(job), "--sim", "--yes", "--run-dir", str(run_dir)]) == 0  # released


def test_a_lock_dies_with_its_process(tmp_path):
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time; from drivers.session import RunLock; "
                               "RunLock(sys.argv[1]).acquire(); print('held', flush=True); time.sleep(60)",
                               str(run_dir)], env=ENV, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(RunFolderError, match="in use"):
            RunLock(run_dir).acquire()
        holder.kill()  # SIGKILL: no cleanup ran
        holder.wait(timeout=10)
        RunLock(run_dir).acquire().release()  # not stale: the kernel dropped it with the process
    finally:
        if holder.poll() is None:
            holder.kill()


def test_the_port_is_opened_exclusively():
    master, slave = os.openpty()
    try:
        first = open_port(os.ttyname(slave), 115200, timeout_s=0.01)
        with pytest.raises(PortError, match="another program has the port open"):
            open_port(os.ttyname(slave), 115200, timeout_s=0.01)
        first.close()
        open_port(os.ttyname(slave), 115200, timeout_s=0.01).close()
    finally:
        os.close(master)
        os.close(slave)


# ---------------------------------------------------------------- the key reader ends with the print

def test_the_key_reader_reads_a_terminal_and_stops_when_closed(monkeypatch):
    master, slave = os.openpty()
    tty = os.fdopen(slave, "r")
    try:
        monkeypatch.setattr("sys.stdin", tty)
        controls = Controls()
        keyboard = _Keyboard(controls, prompting=False)
        reader = keyboard._thread
        assert reader is not None and reader.is_alive()
        os.write(master, b"p\n")
        os.write(master, b"q\n")
        assert controls._abort.wait(timeout=10) and controls.paused
        keyboard.close()
        assert not reader.is_alive()
    finally:
        tty.close()
        os.close(master)


def test_no_key_reader_is_left_after_fab_print_returns(tmp_path, fab_main, monkeypatch, capsys):
    master, slave = os.openpty()
    tty = os.fdopen(slave, "r")
    started = []
    real_start = threading.Thread.start

    def start(self):
        started.append(self.name)
        real_start(self)
    try:
        monkeypatch.setattr("sys.stdin", tty)
        monkeypatch.setattr(threading.Thread, "start", start)
        job = make_job(tmp_path / "job", layers=2)
        assert fab_main(["print", str(job), "--sim", "--yes", "--run-dir", str(tmp_path / "run")]) == 0
    finally:
        tty.close()
        os.close(master)
    assert "fab-print-keys" in started  # the reader ran, on a terminal
    assert [t.name for t in threading.enumerate() if t.name == "fab-print-keys"] == []


# ---------------------------------------------------------------- kill tests over a real pty

def fab_print(args, **kw):
    return subprocess.run([sys.executable, "-c", FAB, "print", *map(str, args)], env=ENV, capture_output=True,
                          text=True, timeout=120, **kw)


def test_kill_9_mid_exposure_then_connect_again_the_light_is_off_before_any_motion(pty_printer, tmp_path):
    job = make_job(tmp_path / "job", layers=3, exposure_s=1.0, feed_mm_min=600.0)
    proc, path, ledger_path = pty_printer()
    host = subprocess.Popen([sys.executable, "-c", LIT_HOST, str(job), path, f"record:{tmp_path / 'frames1'}",
                             str(tmp_path / "run1"), "2"], env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    assert host.stdout.readline().strip() == "lit", host.stderr.read()
    host.kill()  # kill -9 with layer 1's mask shown and the light on
    host.wait(timeout=10)
    assert host.returncode == -signal.SIGKILL
    journal = read_journal(tmp_path / "run1" / "journal.jsonl")
    assert journal[-1]["event"] == "exposure_start" and journal[-1]["layer"] == 1  # no safe stop ran
    # a new connect: the interrupted run is refused, a new run prints
    refused = fab_print(["--resume", tmp_path / "run1", "--yes"])
    assert refused.returncode == 3 and "layer 1 was interrupted during its exposure" in refused.stderr
    again = fab_print([job, "--port", path, "--projector", f"record:{tmp_path / 'frames2'}", "--yes", "--run-dir",
                       tmp_path / "run2"])
    assert again.returncode == 0, again.stderr
    serial_log = (tmp_path / "run2" / "serial.log").read_text().splitlines()
    sent = [line.split(" > ", 1)[1] for line in serial_log if " > " in line]
    assert sent[0] == "M107" and "M110" in sent[1]  # the light-off first of all, before the handshake
    ledger = stop_printer(proc, ledger_path)
    intervals = ledger.light_intervals()
    killed = intervals[1]  # layer 0's, then the one the host died in
    # bounded by the exposure (and the guard) on the board's side, not by the host's death
    assert killed.t_off - killed.t_on == pytest.approx(1.0 + EXPOSURE_GUARD_S, abs=0.1)
    assert killed.t_off < first_motion_after(ledger, killed.t_on)  # dark before anything moved again
    retried = [r for r in read_journal(tmp_path / "run2" / "journal.jsonl") if r["event"] == "exposure_retry"]
    assert len(intervals) == 2 + 3 + len(retried) and not ledger.light_is_on()  # the new run's layers only


def test_two_prints_on_one_run_folder_the_second_is_refused(pty_printer, tmp_path):
    job = make_job(tmp_path / "job", layers=2, exposure_s=0.3, feed_mm_min=600.0)
    proc, path, ledger_path = pty_printer()
    run_dir = tmp_path / "run"
    # the first print connects, homes nothing yet, and waits at its operator step, holding folder and port
    first = subprocess.Popen([sys.executable, "-c", FAB, "print", str(job), "--port", path, "--projector",
                              f"record:{tmp_path / 'frames'}", "--run-dir", str(run_dir)], env=ENV,
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    for line in first.stderr:
        if line.startswith(">>> Place the film"):
            break
    second = fab_print([job, "--port", path, "--projector", f"record:{tmp_path / 'frames2'}", "--yes",
                        "--run-dir", run_dir])
    resumed = fab_print(["--resume", run_dir, "--yes"])
    other_folder = fab_print([job, "--port", path, "--projector", f"record:{tmp_path / 'frames3'}", "--yes",
                              "--run-dir", tmp_path / "run3"])
    out, rest = first.communicate("\n", timeout=120)  # Enter: the first print goes on
    assert first.returncode == 0, rest
    for refused in (second, resumed):
        assert refused.returncode == 1, refused.stderr
        assert refused.stderr.strip().count("\n") == 0 and "in use by another fab print" in refused.stderr
    # the same port from another run folder: pyserial's exclusive lock refuses it (its M110 would have reset the
    # line numbers of the print under way)
    assert other_folder.returncode == 3 and "another program has the port open" in other_folder.stderr
    journal = read_journal(run_dir / "journal.jsonl")
    events = [r["event"] for r in journal]
    assert events.count("run_start") == 1 and events[-1] == "completed" and "resume" not in events
    assert json.loads((run_dir / "run.json").read_text())["port"] == path
    ledger = stop_printer(proc, ledger_path)
    retried = events.count("exposure_retry")
    assert len(ledger.light_intervals()) == 2 + retried and not ledger.resets()
