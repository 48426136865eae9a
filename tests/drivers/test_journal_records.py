"""The journal's typed records: each one reads back as it was written, in the order and form the journal has had
on disk since before the records were typed; and no code but the journal's own modules spells an event's name."""

import ast
import dataclasses
import json
import pathlib

import pytest

from drivers import journal as jr, journal_file as jf
from drivers.errors import RunFolderError

ROOT = pathlib.Path(__file__).resolve().parents[2]
OLD_JOURNAL = pathlib.Path(__file__).parent / "data" / "run_written_by_cc313dd" / "run" / "journal.jsonl"

EXAMPLES = {"int": 3, "float": 2.5, "str": "text", "bool": True, "tuple[int, ...]": (100, 150)}


def example(cls):
    """A record of ``cls`` with every field set to a value of its type (None where None is allowed)."""
    values = {}
    for f in dataclasses.fields(cls)[2:]:
        kind = f.type.split(" | ")[0]
        values[f.name] = EXAMPLES.get(kind)
    return cls(t=1.25, utc="2026-12-21T10:00:00.000+00:00", **values)


RECORDS = sorted(jr._BY_EVENT.values(), key=lambda c: c.EVENT)


@pytest.mark.parametrize("cls", RECORDS, ids=lambda c: c.EVENT)
def test_every_record_reads_back_as_it_was_written(cls):
    record = example(cls)
    line = record.to_json()
    assert json.loads(line)["event"] == cls.EVENT
    assert list(json.loads(line))[:3] == ["event", "t", "utc"]
    assert jr.Record.from_json(line) == record


def test_the_lines_of_a_journal_written_before_the_records_were_typed_are_written_again_byte_for_byte():
    lines = OLD_JOURNAL.read_text().splitlines()
    kinds = set()
    for line in lines:
        record = jr.Record.from_json(line)
        assert not isinstance(record, jr.UnknownRecord), line
        assert record.to_json() == line
        kinds.add(type(record))
    assert {jr.RunStart, jr.Connected, jr.OperatorStep, jr.LayerBegin, jr.HomeStart, jr.Homed, jr.Move, jr.AtZ,
            jr.ExposureStart, jr.ExposureEnd, jr.LayerDone, jr.Stopped} <= kinds


def test_the_stop_leaves_out_the_rescue_and_the_dwell_unless_they_happened():
    quiet = jr.Stopped.after(KeyboardInterrupt(), layer=None, phase="connecting")
    assert quiet.reason == "KeyboardInterrupt" and quiet.error == "KeyboardInterrupt"
    assert "rescue" not in quiet.to_dict() and "board_dwell_left_s" not in quiet.to_dict()
    assert list(quiet.to_dict())[3:] == ["layer", "phase", "reason", "error", "partial_exposure_s", "projector_black",
                                         "light_off", "motion_stopped", "emergency_stop"]
    rescued = jr.Stopped.after(OSError("link gone"), layer=2, phase="exposing", rescue="emergency_stop",
                               board_dwell_left_s=1.5)
    assert rescued.reason == "link gone" and rescued.error == "OSError"
    assert list(rescued.to_dict())[-2:] == ["rescue", "board_dwell_left_s"]


def test_an_event_this_version_does_not_know_is_kept_as_it_was():
    line = '{"event": "firmware_note", "t": 3.0, "utc": "u", "text": "hello", "n": [1, 2]}'
    record = jr.Record.from_json(line)
    assert isinstance(record, jr.UnknownRecord) and record.event == "firmware_note"
    assert record.to_json() == line


def test_a_field_added_since_the_first_journals_takes_its_default():
    record = jr.Record.from_json('{"event": "exposure_end", "t": 1.0, "utc": "u", "layer": 0, "exposed_s": 2.0}')
    assert record == jr.ExposureEnd(t=1.0, utc="u", layer=0, exposed_s=2.0, light=None)


@pytest.mark.parametrize("line, message", [
    ('{"event": "layer_done", "t": 1.0, "exposed_s": 2.0}', "a layer_done record without its 'layer'"),
    ('{"event": "layer_done", "layer": "0", "exposed_s": 2.0}', "'layer' is '0', not int"),
    ('{"event": "at_z", "layer": 1, "z_um": true, "reported_um": 50}', "'z_um' is True, not int"),
    ('{"event": "resume", "from_layer": 1, "expected_z_um": [1.5]}', "'expected_z_um' is (1.5,)"),
    ('{"t": 1.0}', "not a JSON object with an event name"),
    ('[1, 2]', "not a JSON object with an event name"),
    ('{"event": ', "not JSON"),
])
def test_a_line_that_is_not_a_record_says_why(line, message):
    with pytest.raises(jr.RecordError, match=message.replace("(", r"\(").replace(")", r"\)")):
        jr.Record.from_json(line)


def test_read_records_names_the_line_of_a_record_that_lacks_a_field(tmp_path):
    path = tmp_path / "journal.jsonl"
    path.write_text(OLD_JOURNAL.read_text().splitlines()[0] + '\n\n{"event": "homed", "layer": 0}\n')
    with pytest.raises(RunFolderError, match=r"journal.jsonl: line 3: a homed record without its 'z_um'"):
        jf.read_records(path)


def test_the_scan_for_a_report_counts_what_it_cannot_read(tmp_path):
    path = tmp_path / "journal.jsonl"
    good = OLD_JOURNAL.read_text().splitlines()[:3]
    path.write_text("\n".join(good + ["not json", '{"event": "homed", "layer": 0}', '{"event": "lay']))
    scan = jf.scan_journal(path)
    assert [type(r) for r in scan.records] == [jr.RunStart, jr.Connected, jr.OperatorStep]
    assert scan.unreadable_lines == 3


def test_the_journal_stamps_what_it_appends(tmp_path):
    class Clock:
        def monotonic(self):
            return 12.3456789

    journal = jf.Journal(tmp_path / "journal.jsonl", Clock())
    stamped = journal.append(jr.Paused(before_layer=4))
    journal.close()
    assert stamped.t == 12.345679 and stamped.utc.endswith("+00:00")
    assert jf.read_records(tmp_path / "journal.jsonl") == [stamped]


def _event_literals(path: pathlib.Path, names: set[str]) -> list[str]:
    """Where ``path`` reads or writes a journal line by hand: the ``"event"`` key, or ``append("<an event>", ...)``."""
    tree = ast.parse(path.read_text(), str(path))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and node.value == "event":
            found.append(f"{path.relative_to(ROOT)}:{node.lineno}: 'event'")
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "append"
              and node.args and isinstance(node.args[0], ast.Constant) and node.args[0].value in names):
            found.append(f"{path.relative_to(ROOT)}:{node.lineno}: append({node.args[0].value!r})")
    return found


def test_no_code_but_the_journal_spells_an_event_name():
    names = set(jr._BY_EVENT)
    found = []
    for package in ("drivers", "fab"):
        for path in sorted((ROOT / package).rglob("*.py")):
            if path.relative_to(ROOT).as_posix() not in ("drivers/journal.py", "drivers/journal_file.py"):
                found += _event_literals(path, names)
    assert found == []
