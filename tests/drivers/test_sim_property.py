"""Against the simulator (sim://, virtual clock): for any seeded fault sequence, a run either completes with the
board's ledger exactly equal to the job, or stops with the projector black, the light off and a journal that says
where it stopped."""

import pytest

sim = pytest.importorskip("sim")
import sim.dialects  # noqa: E402

import hashlib  # noqa: E402
import json  # noqa: E402
import os  # noqa: E402
import re  # noqa: E402

from hypothesis import HealthCheck, event, given, settings, strategies as st  # noqa: E402

from drivers.errors import PrinterError  # noqa: E402
from drivers.journal_file import read_journal  # noqa: E402
from drivers.projector import read_record  # noqa: E402
from drivers.options import Connection, Operator, RunOptions  # noqa: E402
from drivers.session import print_job  # noqa: E402
from drivers.job import load_job  # noqa: E402
from fab.dry_run import doses, ledger_problems  # noqa: E402
from driver_jobs import make_job  # noqa: E402

RATIO_KINDS = ["checksum", "lost_ok", "resend_no_ok", "busy"]
AT_KINDS = ["checksum", "lost_ok", "resend_no_ok", "busy", "stall", "reset", "disconnect", "fatal"]
# every dialect the simulator has: answers before, on and after the ok; plain, ADVANCED_OK and Repetier oks;
# Marlin's, Smoothieware's, RepRapFirmware's and Klipper's line checks
DIALECTS = sorted(sim.dialects.DIALECTS)
TIMED_KINDS = ["stall", "reset", "disconnect", "fatal"]  # the kinds that may also be timed in seconds


@st.composite
def fault_specs(draw):
    items = []
    for kind in draw(st.lists(st.sampled_from(RATIO_KINDS), max_size=3, unique=True)):
        items.append(f"{kind}:{draw(st.sampled_from(['0.02', '0.05', '0.1', '0.2']))}")
    for _ in range(draw(st.integers(0, 3))):
        kind = draw(st.sampled_from(AT_KINDS))
        if kind not in TIMED_KINDS or draw(st.booleans()):
            items.append(f"{kind}@{draw(st.integers(1, 45))}")
        else:
            items.append(f"{kind}@{draw(st.floats(0.5, 40.0)):.2f}s")
    return ",".join(items)


def dry_run(job_dir, run_dir, faults, seed, dialect="marlin", summary=None):
    printer = sim.Simulator(faults=faults, seed=seed, dialect=dialect)
    url = sim.open_url(printer)
    try:
        _, result = print_job(job_dir, RunOptions(printer.clock, Connection(url), "record:@run", Operator(yes=True)),
                              run_dir=run_dir)
        if summary is not None:
            summary.update(result)
        error = None
    except PrinterError as exc:
        error = exc
    finally:
        sim.forget(url)
    return printer, error


@pytest.fixture(scope="module")
def job_dir(tmp_path_factory):
    return make_job(tmp_path_factory.mktemp("job"), layers=6, exposures=[8.0, 3.0, 3.0, 2.0, 2.0, 2.5], flip_at=4)


def check_outcome(printer, error, run_dir):
    journal = read_journal(run_dir / "journal.jsonl")
    frames = read_record(run_dir / "frames")
    job = load_job(job_dir_of(run_dir), check_masks=False)
    received = doses(printer.ledger.light_intervals(), frames)
    # nothing ran twice: every light pulse lit a mask (none behind black) but the attempts the driver made again
    # (a light-on acknowledged too late: it went on and off behind black, journal exposure_retry), and the board
    # homed only when asked
    lights = printer.ledger.light_intervals()
    retried = sum(r["event"] == "exposure_retry" for r in journal)
    assert len(lights) - len(received) - retried <= (0 if error is None else 1), (error, lights, received)
    assert homing_phases(printer.ledger) <= sum(layer.home_before for layer in job.layers), error
    if error is None:
        assert journal[-1]["event"] == "completed"
        assert ledger_problems(run_dir, printer.ledger) == []
        return "completed"
    stopped = journal[-1]
    assert stopped["event"] == "stopped", journal[-3:]
    assert stopped["projector_black"] and frames[-1]["kind"] == "black"
    assert not printer.ledger.light_is_on(), (error, stopped)
    assert "layer" in stopped and stopped["phase"]
    # the layers done before the stop got their dose once, at their Z, through their mask, for their time;
    # the layer being exposed when it stopped got at most a part of one; nothing else got any
    done = [r["layer"] for r in journal if r["event"] == "layer_done"]
    assert done == list(range(len(done)))
    assert len(received) in (len(done), len(done) + 1), (received, done)
    for layer, dose in zip(job.layers, received):
        assert dose["sha256"] == hashlib.sha256(job.load_mask(layer).tobytes()).hexdigest()
        assert dose["z_um"] == layer.z_um and not dose["moved"]
        if layer.index in done:
            assert abs(dose["seconds"] - layer.exposure_s) < 0.01
        else:
            assert dose["seconds"] <= layer.exposure_s + 0.01
    return type(error).__name__


def homing_phases(ledger) -> int:
    """Homings with a move between them: a G28 sent again after a timeout (RepRapFirmware's silent drops) homes
    twice in place, which is one homing of the job."""
    phases, moved = 0, True
    for e in ledger.events:
        if e.kind == "homed":
            phases += moved
            moved = False
        elif e.kind == "z":
            moved = True
    return phases


def job_dir_of(run_dir):
    return json.loads((run_dir / "run.json").read_text())["job_dir"]


EXAMPLES = int(os.environ.get("FAB_PROPERTY_EXAMPLES", "100"))  # in all, shared evenly by the dialects


@pytest.mark.parametrize("dialect", DIALECTS)
@settings(max_examples=max(10, EXAMPLES // len(DIALECTS)), deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(faults=fault_specs(), seed=st.integers(0, 2**16))
def test_any_fault_sequence_completes_exactly_or_stops_safely(job_dir, tmp_path_factory, dialect, faults, seed):
    run_dir = tmp_path_factory.mktemp("run") / "run"
    printer, error = dry_run(job_dir, run_dir, faults, seed, dialect)
    event(f"{dialect}: {check_outcome(printer, error, run_dir)}")


@pytest.mark.parametrize("faults", ["", "checksum:0.1", "lost_ok:0.1", "resend_no_ok:0.1", "busy:0.2",
                                    "checksum:0.05,lost_ok:0.05,resend_no_ok:0.05,busy:0.1"])
def test_recoverable_faults_complete_with_the_exact_ledger(job_dir, tmp_path, faults):
    printer, error = dry_run(job_dir, tmp_path / "run", faults, seed=7)
    assert error is None, error
    assert check_outcome(printer, error, tmp_path / "run") == "completed"


@pytest.mark.parametrize("faults, error", [("reset@30", "BoardReset"), ("fatal@30", "PrinterHalted"),
                                           ("stall@30:600s", "PrinterTimeout"), ("disconnect@30", "PortError")])
def test_fatal_faults_stop_safely(job_dir, tmp_path, faults, error):
    printer, exc = dry_run(job_dir, tmp_path / "run", faults, seed=1)
    assert type(exc).__name__ == error, exc
    check_outcome(printer, exc, tmp_path / "run")


@pytest.mark.parametrize("dialect", [d for d in DIALECTS if d != "marlin"])
def test_dialects_complete_with_checksum_noise(job_dir, tmp_path, dialect):
    printer, error = dry_run(job_dir, tmp_path / "run", "checksum:0.1", seed=4, dialect=dialect)
    assert error is None, error
    assert check_outcome(printer, error, tmp_path / "run") == "completed"


def test_a_cable_pulled_mid_exposure_and_again_during_the_rescue_leaves_the_light_off(job_dir, tmp_path):
    """Found by the property test: the link drops while the board dwells in an exposure's burst, and again while
    the host is reaching it once more. A light-off would have waited behind the dwell: the rescue sends M112,
    which acts on arrival, before the second drop."""
    printer, exc = dry_run(job_dir, tmp_path / "run", "disconnect@9.00s,disconnect@10.00s", seed=0)
    assert type(exc).__name__ == "PortError", exc
    check_outcome(printer, exc, tmp_path / "run")
    assert printer.ledger.emergency_stops()


@pytest.mark.parametrize("dialect", DIALECTS)
def test_a_lost_ok_is_recovered_on_every_dialect(job_dir, tmp_path, dialect):
    """Lost oks spread over the handshake, homing, moves, barriers, position checks and light commands: each is
    recovered by the M105 probe, whatever the firmware's ok and answer look like, and the print completes.

    Except one lost inside an exposure's burst on a firmware that numbers its oks (ADVANCED_OK, Repetier): the
    ok of the burst's next line names it, and acknowledges it too, without a probe."""
    lost_at = (2, 5, 9, 14, 20, 27, 35, 44)
    summary = {}
    printer, error = dry_run(job_dir, tmp_path / "run", "lost_ok@" + ",".join(map(str, lost_at)), seed=1,
                             dialect=dialect, summary=summary)
    assert error is None, error
    assert check_outcome(printer, error, tmp_path / "run") == "completed"
    stats = summary["stats"]
    if dialect == "reprap":  # a firmware that drops lines unseen: a timed-out line is sent again, no probe
        assert stats["probes"] == 0
    else:
        received = [line for _, d, line in printer.transcript if d == ">" and line.strip()]
        in_burst = [received[k - 1] for k in lost_at if re.search(r" (M106 S255|G4 P\d+)\*", received[k - 1])]
        covered = len(in_burst) if dialect in ("marlin-advanced-ok", "repetier") else 0
        assert stats["lost_oks_recovered"] == 8 - covered and stats["probes"] == 8 - covered
    assert printer.ledger.emergency_stops() == []


@pytest.mark.parametrize("dialect", DIALECTS)
def test_every_dialect_prints_without_probes_or_stale_oks(job_dir, tmp_path, dialect):
    """No faults: every answer is found where the dialect puts it, at once (no probe, no retried M115/M114)."""
    summary = {}
    printer, error = dry_run(job_dir, tmp_path / "run", "", seed=0, dialect=dialect, summary=summary)
    assert error is None, error
    assert check_outcome(printer, error, tmp_path / "run") == "completed"
    stats = summary["stats"]
    assert stats["probes"] == 0 and stats["stale_oks"] == 0 and stats["resends"] == 0
    host = printer.host_lines()
    assert sum("M115" in line for line in host) == 1
    assert sum("M114" in line for line in host) == 2 * 6 + 2  # before and after each exposure, after each homing


def test_a_late_ok_for_the_light_on_does_not_pass_for_the_rescue_light_off(job_dir, tmp_path):
    """Found by the property test: the link drops while the board is busy with the light-on of an exposure; after
    the reopen its ok for that line arrives first. Taking it for the ok of the rescue's M107 left the light on."""
    printer, exc = dry_run(job_dir, tmp_path / "run", "busy:0.02,disconnect@26.00s,checksum@1,checksum@2",
                           seed=24196, dialect="marlin")
    assert type(exc).__name__ == "PortError", exc
    check_outcome(printer, exc, tmp_path / "run")
    assert not printer.ledger.light_is_on()


def test_a_reset_without_start_stops_instead_of_replaying_the_job(job_dir, tmp_path):
    """Found by the property test on the smoothie dialect, whose board says no 'start' when it resets: it then
    asked for line 1 again, and the client replayed 36 lines from its history (homing, moves, light pulses)."""
    printer, exc = dry_run(job_dir, tmp_path / "run", "reset@38", seed=0, dialect="smoothie")
    assert type(exc).__name__ == "BoardReset" and "line count" in str(exc), exc
    check_outcome(printer, exc, tmp_path / "run")
    assert sum("G28" in line for line in printer.host_lines()) == 2  # the job's two homings, none replayed
