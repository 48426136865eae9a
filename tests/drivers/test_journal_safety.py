"""The run folder survives a crash: a torn last line of journal.jsonl (a crash mid-append) is repaired, and the
resume goes on and completes with exactly the planned exposures; a line torn in the middle is corruption, and
refused. run.json is written atomically, and a corrupt one is refused in one line."""

import json
import logging
import os

import pytest

sim = pytest.importorskip("sim")

import fab.cli  # noqa: E402
from driver_fakes import FakeClock  # noqa: E402
from driver_jobs import make_job  # noqa: E402
from drivers.atomic import write_atomic  # noqa: E402
from drivers.errors import RunFolderError  # noqa: E402
from drivers.journal import ResumeStart  # noqa: E402
from drivers.journal_file import Journal, read_journal  # noqa: E402
from drivers.options import Connection, Operator, RunOptions  # noqa: E402
from drivers.session import print_job, resume_job  # noqa: E402
from fab.dry_run import ledger_problems  # noqa: E402

TORN = '{"event": "layer_begin", "t": 41.2, "utc": "2026-12-21T10:00:0'


@pytest.fixture
def fab_main(monkeypatch):
    monkeypatch.setattr(fab.cli, "COMMANDS", {"print": "fab.cmd_print"})
    return fab.cli.main


def write_records(path, *events):
    path.write_text("".join(json.dumps({"event": e, "t": float(i)}) + "\n" for i, e in enumerate(events)))


# ---------------------------------------------------------------- reading and repairing

def test_a_torn_last_line_is_ignored_with_a_warning(tmp_path, caplog):
    path = tmp_path / "journal.jsonl"
    write_records(path, "run_start", "layer_done")
    path.write_text(path.read_text() + TORN)
    with caplog.at_level(logging.WARNING, logger="drivers.journal"):
        assert [r["event"] for r in read_journal(path)] == ["run_start", "layer_done"]
    assert "torn last line" in caplog.text


def test_a_whole_last_record_without_its_line_end_is_kept(tmp_path):
    path = tmp_path / "journal.jsonl"
    write_records(path, "run_start")
    path.write_text(path.read_text() + json.dumps({"event": "layer_done", "layer": 0}))
    assert [r["event"] for r in read_journal(path)] == ["run_start", "layer_done"]
    Journal(path, FakeClock()).close()  # the repair only adds the line end
    assert path.read_text().endswith('"layer": 0}\n') and len(read_journal(path)) == 2


@pytest.mark.parametrize("bad", [TORN, "not json", '["a list"]', '{"no": "event"}'])
def test_a_bad_line_in_the_middle_is_corruption(tmp_path, bad):
    path = tmp_path / "journal.jsonl"
    write_records(path, "run_start")
    path.write_text(path.read_text() + bad + "\n" + json.dumps({"event": "layer_done"}) + "\n")
    with pytest.raises(RunFolderError, match="line 2 is not a journal record.*corrupt in the middle"):
        read_journal(path)


def test_bytes_that_are_not_utf8_before_the_tail_are_corruption(tmp_path):
    path = tmp_path / "journal.jsonl"
    path.write_bytes(b'{"event": "run_start"}\n\xff\xfe\n{"event": "layer_done"}\n')
    with pytest.raises(RunFolderError, match="not UTF-8"):
        read_journal(path)
    path.write_bytes(b'{"event": "run_start"}\n{"event": "lay\xc3')  # a multibyte character cut in two
    assert [r["event"] for r in read_journal(path)] == ["run_start"]


def test_opening_a_torn_journal_cuts_the_tail_and_keeps_it_in_a_record(tmp_path):
    path = tmp_path / "journal.jsonl"
    write_records(path, "run_start", "layer_done")
    before = path.read_text()
    path.write_text(before + TORN)
    journal = Journal(path, FakeClock(7.0))
    journal.append(ResumeStart(from_layer=1))
    journal.close()
    text = path.read_text()
    assert text.startswith(before)  # everything before the torn line is kept, byte for byte
    records = read_journal(path)
    assert [r["event"] for r in records] == ["run_start", "layer_done", "journal_repaired", "resume"]
    assert records[2]["torn_line"] == TORN and records[2]["torn_bytes"] == len(TORN)
    assert all(json.loads(line) for line in text.splitlines())  # no line glued to the torn one


# ---------------------------------------------------------------- resume after a torn journal

class HostCrash(Exception):
    pass


def test_a_torn_journal_then_resume_continues_and_completes_with_exactly_the_planned_exposures(tmp_path, monkeypatch,
                                                                                                 fab_main, capsys):
    from drivers import runner
    job = make_job(tmp_path / "job", layers=5, exposures=[4.0, 2.0, 2.5, 3.0, 1.5])
    run_dir = tmp_path / "run"
    printer = sim.Simulator(faults="checksum:0.05", seed=11)
    url = sim.open_url(printer)

    def die_after_two(done, total, eta, detail):
        if done == 2:
            raise HostCrash("the host died writing the journal")
    try:
        with monkeypatch.context() as mp:
            mp.setattr(runner.Safety, "__exit__", lambda self, *exc: False)  # no safe stop: a hard crash
            with pytest.raises(HostCrash):
                print_job(job, RunOptions(printer.clock, Connection(url), "record:@run",
                                          Operator(yes=True, progress=die_after_two)),
                          run_dir=run_dir)
        journal = run_dir / "journal.jsonl"
        journal.write_text(journal.read_text() + TORN)  # the crash tore the record it was writing
        _, summary = resume_job(run_dir, RunOptions(printer.clock, operator=Operator(yes=True)))
        assert summary["layers"] == 3
        records = read_journal(journal)
        events = [r["event"] for r in records]
        assert events.count("journal_repaired") == 1 and events[-1] == "completed"
        assert [r["layer"] for r in records if r["event"] == "layer_done"] == [0, 1, 2, 3, 4]
        # what the board physically did: each layer exposed once, at its Z, through its mask, for its time
        assert ledger_problems(run_dir, printer.ledger) == []
        assert len(printer.ledger.homings()) == 1  # resumed without homing again
        # and the folder reads cleanly afterwards (a second resume says why not, in one line)
        assert fab_main(["print", "--resume", str(run_dir), "--yes"]) == 3
        assert "already completed" in capsys.readouterr().err
    finally:
        sim.forget(url)


def test_a_journal_torn_in_the_middle_refuses_the_resume_in_one_line(tmp_path, fab_main, capsys):
    job = make_job(tmp_path / "job", layers=2)
    run_dir = tmp_path / "run"
    assert fab_main(["print", str(job), "--sim", "--yes", "--run-dir", str(run_dir)]) == 0
    capsys.readouterr()
    journal = run_dir / "journal.jsonl"
    lines = journal.read_text().splitlines(keepends=True)
    journal.write_text("".join(lines[:3]) + TORN + "\n" + "".join(lines[3:]))
    assert fab_main(["print", "--resume", str(run_dir), "--yes"]) == 1
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and "line 4 is not a journal record" in err


# ---------------------------------------------------------------- run.json

def test_run_json_is_written_atomically(tmp_path, monkeypatch):
    path = tmp_path / "run.json"
    write_atomic(path, json.dumps({"job_dir": "a"}))
    assert json.loads(path.read_text()) == {"job_dir": "a"}

    def disk_full(*args):
        raise OSError(28, "No space left on device")
    for step in ("fsync", "replace"):  # the temporary file is written but not synced, or not renamed
        with monkeypatch.context() as mp:
            mp.setattr(os, step, disk_full)
            with pytest.raises(OSError, match="No space left"):
                write_atomic(path, json.dumps({"job_dir": "b"}))
        assert json.loads(path.read_text()) == {"job_dir": "a"}  # the old file is whole
        assert [p.name for p in tmp_path.iterdir()] == ["run.json"]  # and no temporary file is left
    write_atomic(path, b'{"job_dir": "c"}')
    assert json.loads(path.read_text()) == {"job_dir": "c"}


@pytest.mark.parametrize("text, fragment", [
    ('{"job_dir": "x", "port": ', "run.json is corrupt"),
    ("", "run.json is corrupt"),
    ('["not", "a", "mapping"]', "run.json is corrupt"),
    ('{"job_dir": "x"}', "run.json is corrupt (no port, projector, baud, versions, config)"),
])
def test_a_corrupt_run_json_is_one_line_and_exit_1(tmp_path, fab_main, capsys, text, fragment):
    job = make_job(tmp_path / "job", layers=2)
    run_dir = tmp_path / "run"
    assert fab_main(["print", str(job), "--sim", "--yes", "--run-dir", str(run_dir)]) == 0
    capsys.readouterr()
    (run_dir / "run.json").write_text(text)
    before = sorted(p.name for p in run_dir.iterdir())
    assert fab_main(["print", "--resume", str(run_dir), "--yes"]) == 1
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and fragment in err, err
    assert sorted(p.name for p in run_dir.iterdir()) == before  # nothing written
