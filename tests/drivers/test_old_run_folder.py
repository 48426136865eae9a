"""A run folder written before the journal's records were typed (commit cc313dd) is still read and resumed."""

import json
import pathlib
import shutil

import pytest

sim = pytest.importorskip("sim")

from drivers.journal_file import read_journal  # noqa: E402
from drivers.runner import EXPOSURE_GUARD_S  # noqa: E402
from drivers.options import Connection, Operator, RunOptions  # noqa: E402
from drivers.session import resume_job  # noqa: E402

FIXTURE = pathlib.Path(__file__).parent / "data" / "run_written_by_cc313dd"


@pytest.fixture
def old_run(tmp_path):
    """The fixture's job and run folder, copied; run.json points at the copied job."""
    shutil.copytree(FIXTURE, tmp_path / "old")
    run_dir, job_dir = tmp_path / "old" / "run", tmp_path / "old" / "job"
    meta = run_dir / "run.json"
    meta.write_text(meta.read_text().replace("@JOB@", str(job_dir)))
    return run_dir


def test_the_old_journal_reads_as_it_was_written(old_run):
    records = read_journal(old_run / "journal.jsonl")
    assert [r["event"] for r in records][:2] == ["run_start", "connected"]
    assert [r["layer"] for r in records if r["event"] == "layer_done"] == [0, 1]
    assert records[-1]["event"] == "stopped" and records[-1]["error"] == "HostDied"
    assert json.loads((old_run / "run.json").read_text())["job_sha256"] == records[0]["job_sha256"]


def test_a_run_stopped_before_the_change_resumes_after_it(old_run):
    before = (old_run / "journal.jsonl").read_bytes()
    printer = sim.Simulator()
    printer.firmware.power_on()  # the board ran on while the host was away: no 'start' when the port opens
    url = sim.open_url(printer)
    try:
        _, summary = resume_job(old_run, RunOptions(printer.clock, Connection(url), "record:@run", Operator(yes=True)))
    finally:
        sim.forget(url)
    assert summary["layers"] == 2
    after = (old_run / "journal.jsonl").read_bytes()
    assert after.startswith(before)  # the old records stay as they were; the resume appends
    records = read_journal(old_run / "journal.jsonl")
    assert [r["layer"] for r in records if r["event"] == "layer_done"] == [0, 1, 2, 3]
    assert records[-1]["event"] == "completed"
    resumed = [r for r in records if r["event"] == "resume"]
    assert len(resumed) == 1 and resumed[0]["from_layer"] == 2
    # layers 2 and 3 only, once each, for their exposures (job.yaml: 2.0 s and 1.5 s)
    lit = [iv.t_off - iv.t_on for iv in printer.ledger.light_intervals()]
    assert lit == pytest.approx([2.0 + EXPOSURE_GUARD_S, 1.5 + EXPOSURE_GUARD_S], abs=0.005)
