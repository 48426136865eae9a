"""Resume after a simulated host crash, against the simulator: no layer is ever exposed twice."""

import pytest

sim = pytest.importorskip("sim")

from hypothesis import example, given, settings, strategies as st  # noqa: E402

from drivers import runner  # noqa: E402
from drivers.errors import ResumeRefused  # noqa: E402
from drivers.journal_file import read_journal  # noqa: E402
from drivers.options import Connection, Operator, RunOptions  # noqa: E402
from drivers.session import print_job, resume_job  # noqa: E402
from fab.dry_run import ledger_problems  # noqa: E402
from driver_jobs import make_job  # noqa: E402


class HostCrash(Exception):
    pass


class CrashAt:
    """The host's view of the simulator's clock, which dies at a chosen time (mid-exposure, say)."""

    def __init__(self, clock, when):
        self.clock, self.when = clock, when

    def monotonic(self):
        self._maybe_die()  # a host waiting on the port (a board-bounded exposure) reads the clock, not sleeps
        return self.clock.monotonic()

    def sleep(self, seconds):
        self.clock.sleep(seconds)
        self._maybe_die()

    def _maybe_die(self):
        if self.when is not None and self.when():
            self.when = None
            raise HostCrash(f"host died at t={self.clock.monotonic():.2f}")


@pytest.fixture(scope="module")
def job_dir(tmp_path_factory):
    return make_job(tmp_path_factory.mktemp("job"), layers=6, exposures=[8.0, 3.0, 3.0, 2.0, 2.0, 2.5], flip_at=4)


def crash_then_resume(job_dir, run_dir, *, after_layer, hard, faults="", seed=0, monkeypatch=None):
    printer = sim.Simulator(faults=faults, seed=seed)
    url = sim.open_url(printer)

    def progress(done, total, eta, detail):
        if done == after_layer + 1:
            raise HostCrash(f"host died after layer {after_layer}")
    try:
        if hard:
            monkeypatch.setattr(runner.Safety, "__exit__", lambda self, *exc: False)  # kill -9: nothing runs
        with pytest.raises(HostCrash):
            print_job(job_dir, RunOptions(printer.clock, Connection(url), "record:@run",
                                          Operator(yes=True, progress=progress)),
                      run_dir=run_dir)
        if hard:
            monkeypatch.undo()
        _, summary = resume_job(run_dir, RunOptions(printer.clock, operator=Operator(yes=True)))
        return printer, summary
    finally:
        sim.forget(url)


@settings(max_examples=12, deadline=None)
@given(after_layer=st.integers(0, 4), hard=st.booleans(), faults=st.sampled_from(["", "checksum:0.05",
                                                                                    "lost_ok:0.05,busy:0.05"]),
       seed=st.integers(0, 1000))
# found by hypothesis: the M106's ok arrives after a probe, then the oks of both probes are lost
@example(after_layer=0, hard=True, faults="lost_ok:0.05,busy:0.05", seed=624)
def test_resume_after_a_host_crash_exposes_every_layer_exactly_once(job_dir, tmp_path_factory, after_layer, hard,
                                                                     faults, seed):
    run_dir = tmp_path_factory.mktemp("run") / "run"
    with pytest.MonkeyPatch.context() as mp:
        printer, summary = crash_then_resume(job_dir, run_dir, after_layer=after_layer, hard=hard, faults=faults,
                                             seed=seed, monkeypatch=mp)
    assert summary["layers"] == 6 - (after_layer + 1)
    assert ledger_problems(run_dir, printer.ledger) == []
    journal = read_journal(run_dir / "journal.jsonl")
    done = [r["layer"] for r in journal if r["event"] == "layer_done"]
    assert done == list(range(6)) and journal[-1]["event"] == "completed"
    assert printer.ledger.resets() == [] and len(printer.ledger.homings()) == 2


def test_a_crash_mid_exposure_is_not_resumed(job_dir, tmp_path):
    printer = sim.Simulator()
    url = sim.open_url(printer)
    try:
        ledger = printer.ledger
        host_clock = CrashAt(printer.clock, lambda: len(ledger.light_intervals()) == 2 and ledger.light_is_on())
        with pytest.raises(HostCrash):
            print_job(job_dir, RunOptions(host_clock, Connection(url), "record:@run", Operator(yes=True)),
                      run_dir=tmp_path / "run")
        assert not printer.ledger.light_is_on()  # the safe stop switched it off
        with pytest.raises(ResumeRefused, match="layer 1 was interrupted during its exposure"):
            resume_job(tmp_path / "run", RunOptions(printer.clock, operator=Operator(yes=True)))
        assert len(printer.ledger.light_intervals()) == 2  # nothing more was exposed
    finally:
        sim.forget(url)


def test_resume_refuses_after_the_board_reset(job_dir, tmp_path):
    printer = sim.Simulator(reset_on_open=True)
    url = sim.open_url(printer)
    try:
        def progress(done, total, eta, detail):
            if done == 2:
                raise HostCrash("host died")
        with pytest.raises(HostCrash):
            print_job(job_dir, RunOptions(printer.clock, Connection(url), "record:@run",
                                          Operator(yes=True, progress=progress)),
                      run_dir=tmp_path / "run")
        with pytest.raises(ResumeRefused, match="rebooted when the port was opened"):
            resume_job(tmp_path / "run", RunOptions(printer.clock, operator=Operator(yes=True)))
        with pytest.raises(ResumeRefused, match="reset"):  # and it stays refused
            resume_job(tmp_path / "run", RunOptions(printer.clock, operator=Operator(yes=True)))
    finally:
        sim.forget(url)


@pytest.mark.parametrize("line", range(5, 60, 2))
def test_a_disconnect_anywhere_resumes_exactly_or_is_refused_with_a_reason(job_dir, tmp_path, line):
    """The cable is pulled at the `line`-th received line; the same board is plugged in again for the resume."""
    from drivers.errors import PrinterError
    printer = sim.Simulator(faults=f"disconnect@{line}")
    url = sim.open_url(printer)
    try:
        try:
            print_job(job_dir, RunOptions(printer.clock, Connection(url), "record:@run", Operator(yes=True)),
                      run_dir=tmp_path / "run")
        except PrinterError:
            pass
        else:  # the job has fewer lines than `line`: it completed
            assert ledger_problems(tmp_path / "run", printer.ledger) == []
            return
        assert not printer.ledger.light_is_on()
        try:
            resume_job(tmp_path / "run", RunOptions(printer.clock, operator=Operator(yes=True)))
        except ResumeRefused as exc:
            # a cable pulled during an exposure's burst gets M112 (a light-off would wait behind the dwell)
            assert any(why in str(exc) for why in ("interrupted during its exposure", "every layer is done",
                                                   "(exposing): the firmware must restart")), exc
            return
        assert ledger_problems(tmp_path / "run", printer.ledger) == []
    finally:
        sim.forget(url)
