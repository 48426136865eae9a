"""record: append-only, atomic, refuses bad input with one clear line; survives being killed mid-write."""

import math
import os
import signal
import subprocess
import sys
import textwrap

import pytest
import yaml

from calibration import CalibrationError
from calibration.run_file import Record, append_records, load_run

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


@pytest.fixture
def run(tmp_path, fab_main):
    path = tmp_path / "RUN.yaml"
    assert fab_main(["calibrate", "plan", "--widths-mm", "1,2,3", "--replicates", "2", "--film-mm", "0.3",
                     "--resin-mm", "0.3", "-o", str(path)]) == 0
    return path


def test_record_cli_appends_in_radians(run, fab_main, capsys):
    capsys.readouterr()
    assert fab_main(["calibrate", "record", str(run), "--hinge", "3", "--angle-deg", "60", "--width-mm", "1.05",
                     "--json"]) == 0
    import json

    out = json.loads(capsys.readouterr().out)
    assert out["recorded"][0]["hinge"] == 3 and out["records_in_run"] == 1
    assert fab_main(["calibrate", "record", str(run), "--hinge", "4", "--angle-rad", "-0.5"]) == 0
    r = load_run(run).records
    assert [x.hinge for x in r] == [3, 4]
    assert r[0].angle_rad == pytest.approx(math.pi / 3) and r[0].width_mm == 1.05
    assert r[1].angle_rad == -0.5 and r[1].width_mm is None


def test_record_csv(run, fab_main, tmp_path):
    csv = tmp_path / "m.csv"
    csv.write_text("hinge,angle_deg,width_mm,note\n0,45,1.1,\n1, -50 ,,bent\n")
    assert fab_main(["calibrate", "record", str(run), "--csv", str(csv)]) == 0
    r = load_run(run).records
    assert [(x.hinge, round(math.degrees(x.angle_rad), 9), x.width_mm, x.note) for x in r] == [
        (0, 45.0, 1.1, None), (1, -50.0, None, "bent")]


@pytest.mark.parametrize("argv, message", [
    (["--hinge", "1", "--angle", "30"], "an angle needs a unit"),
    (["--hinge", "1", "--angle-deg", "30", "--width-mm", "-0.4"], "width_mm: expected a measured width in mm > 0, found -0.4"),
    (["--hinge", "99", "--angle-deg", "30"], "no hinge 99 in this run (hinges 0-11)"),
    (["--hinge", "1", "--angle-deg", "200"], "angle_deg: expected an angle in degrees <= 180, found 200"),
    (["--hinge", "1"], "give --hinge K with --angle-deg"),
])
def test_record_errors_are_one_line_exit_1(run, fab_main, capsys, argv, message):
    before = run.read_bytes()
    assert fab_main(["calibrate", "record", str(run)] + argv) == 1
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert run.read_bytes() == before


@pytest.mark.parametrize("content, message", [
    ("hinge,angle\n1,30\n", "column 'angle' has no unit"),
    ("hinge,angle_deg,widht_mm\n1,30,1\n", "unknown column 'widht_mm'; did you mean 'width_mm'?"),
    ("hinge,angle_deg\n1,thirty\n", ":2: angle_deg: expected a number, found 'thirty'"),
    ("hinge,angle_deg,width_mm\n1,30,1\n2,30,-1\n", ":3: width_mm: expected a measured width in mm > 0"),
])
def test_record_csv_errors_record_nothing(run, fab_main, capsys, tmp_path, content, message):
    csv = tmp_path / "m.csv"
    csv.write_text(content)
    assert fab_main(["calibrate", "record", str(run), "--csv", str(csv)]) == 1
    assert message in capsys.readouterr().err
    assert load_run(run).records == ()


@pytest.mark.parametrize("edit, message", [
    (lambda d: d.update(operater="me"), "unknown key 'operater'; did you mean 'operator'?"),
    (lambda d: d["hinges"][2].update(width_mm=-1.0), "hinges[2].width_mm: expected a hinge width in mm > 0, found -1"),
    (lambda d: d.update(records=[{"hinge": 0, "angle": 30}]), "records[0]: 'angle' has no unit"),
    (lambda d: d["hinges"][0].update(direction="valey"), "did you mean 'valley'?"),
    (lambda d: d.update(oven_temp_c="163 C"), "oven_temp_c: expected a number in degrees C (or null), found '163 C'"),
    (lambda d: d.update(records=[{"hinge": 0, "angle_deg": 30, "angle_rad": 0.5}]), "exactly one of angle_deg"),
])
def test_bad_run_files(run, edit, message):
    d = yaml.safe_load(run.read_text())
    edit(d)
    run.write_text(yaml.safe_dump(d))
    with pytest.raises(CalibrationError) as e:
        load_run(run)
    assert message in str(e.value) and str(run) in str(e.value)


def test_hand_written_degrees_in_the_run_file_are_read(run):
    d = yaml.safe_load(run.read_text())
    d["records"] = [{"hinge": 0, "angle_deg": 90}]
    run.write_text(yaml.safe_dump(d))
    assert load_run(run).records[0].angle_rad == pytest.approx(math.pi / 2)


def _child_env():
    env = dict(os.environ)
    env["PYTHONPATH"] = ROOT + os.pathsep + env.get("PYTHONPATH", "")
    return env


@pytest.mark.parametrize("fraction", [0.0, 0.3, 0.97, 1.0])
def test_killed_inside_the_write_loses_nothing(run, fraction):
    """The child dies (os._exit, no clean-up) after writing part of the new file's bytes."""
    append_records(run, [Record(hinge=k, angle_rad=0.1 * k, source="t", time="t") for k in range(5)])
    before = run.read_bytes()
    n = int(fraction * (len(before) + 150))
    # The child's file writes die (no clean-up) once n bytes of the new file are on disk: os.fdopen, which
    # the atomic writer opens its temporary file with, hands out a file that does so.
    code = textwrap.dedent(f"""
        import os
        real_fdopen = os.fdopen

        class DiesAfter:
            def __init__(self, fh):
                self.fh = fh
            def __enter__(self):
                return self
            def __exit__(self, *exc):
                return False
            def write(self, data):
                self.fh.write(data[:{n}])
                self.fh.flush()
                os.fsync(self.fh.fileno())
                os._exit(137)

        os.fdopen = lambda fd, *a, **k: DiesAfter(real_fdopen(fd, *a, **k))
        import fab.cli as c
        c.COMMANDS = {{"calibrate": "fab.cmd_calibrate"}}
        c.main(["calibrate", "record", {str(run)!r}, "--hinge", "7", "--angle-deg", "77"])
    """)
    p = subprocess.run([sys.executable, "-c", code], env=_child_env(), capture_output=True)
    assert p.returncode == 137
    (torn,) = run.parent.glob(".RUN.yaml.*.tmp")  # it died inside the atomic writer, n bytes in
    assert len(torn.read_bytes()) <= n
    assert run.read_bytes() == before  # the old file, untouched
    assert [r.hinge for r in load_run(run).records] == [0, 1, 2, 3, 4]
    # the next record clears the torn temp file and appends normally
    append_records(run, [Record(hinge=7, angle_rad=1.0, source="t", time="t")])
    assert [r.hinge for r in load_run(run).records] == [0, 1, 2, 3, 4, 7]
    assert not list(run.parent.glob(".RUN.yaml.*.tmp"))


def test_sigkill_during_a_stream_of_records(run):
    """A child appends records as fast as it can and is SIGKILLed at an arbitrary point: every record it
    reported done is in the file, in order, and the file is valid."""
    code = textwrap.dedent(f"""
        import sys
        from calibration.run_file import Record, append_records
        for i in range(10_000):
            append_records({str(run)!r}, [Record(hinge=i % 12, angle_rad=i * 1e-4, source="s", time=str(i))])
            print(i, flush=True)
    """)
    p = subprocess.Popen([sys.executable, "-c", code], env=_child_env(), stdout=subprocess.PIPE, text=True)
    done = -1
    for _ in range(40):
        done = int(p.stdout.readline())
    p.send_signal(signal.SIGKILL)
    p.wait()
    for line in p.stdout:  # lines it printed before dying
        done = int(line)
    p.stdout.close()
    recs = load_run(run).records
    assert len(recs) in (done + 1, done + 2)  # the record in flight may or may not have landed
    assert [r.time for r in recs] == [str(i) for i in range(len(recs))]
    assert [r.angle_rad for r in recs] == [i * 1e-4 for i in range(len(recs))]
