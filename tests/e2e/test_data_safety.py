"""Nothing a user has is lost: no command, with or without --force, replaces a file it did not write, an input,
or a run file that holds records; outputs appear whole or not at all, and a failure leaves nothing behind.

Each test makes the user's files, runs the command in-process, and checks them byte for byte afterwards.
"""

from __future__ import annotations

import hashlib
import json
import os
import pathlib
import shutil
import subprocess
import sys
import textwrap

import pytest
import yaml

from fab.cli import main
from tests.e2e.conftest import CUBE, PRINTER

ROOT = pathlib.Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples" / "calibration"
RUN1, RUN2 = EXAMPLES / "example-run1.yaml", EXAMPLES / "example-run2.yaml"
CLOSED = ROOT / "tests" / "data" / "hemisphere_tiny_closed.obj"
DESIGN = ["--samples", "2000", "--unit-mm", "20"]


def fab(*argv) -> int:
    try:
        return main(["-q", *map(str, argv)])
    except SystemExit as exc:
        return exc.code


def tree(root: pathlib.Path) -> dict:
    """relative path -> sha256 (None for a folder) of everything under ``root``, hidden entries included."""
    out = {}
    for p in sorted(root.rglob("*")):
        out[str(p.relative_to(root))] = None if p.is_dir() else hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def user_folder(path: pathlib.Path) -> dict:
    """A folder of someone's files (a note, a picture, a sub-folder); returns its tree."""
    path.mkdir(parents=True)
    (path / "notes.txt").write_text("three weeks of notes\n")
    (path / "photo.jpg").write_bytes(bytes(range(256)))
    (path / "old").mkdir()
    (path / "old" / "mesh.obj").write_bytes(CUBE.read_bytes())
    return tree(path)


@pytest.fixture(scope="module")
def bundle(tmp_path_factory) -> pathlib.Path:
    d = tmp_path_factory.mktemp("safety") / "design"
    assert fab("design", CUBE, "-o", d, *DESIGN) == 0
    return d


# ------------------------------------------------------------------------------------------------ fab design
@pytest.mark.parametrize("force", [False, True])
def test_design_never_replaces_a_folder_of_other_files(tmp_path, force, capsys):
    before = user_folder(tmp_path / "mine")
    assert fab("design", CUBE, "-o", tmp_path / "mine", *DESIGN, *(["--force"] if force else [])) == 1
    assert "is not a design bundle" in capsys.readouterr().err
    assert tree(tmp_path / "mine") == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine"]  # no temp folder left beside it


@pytest.mark.parametrize("force", [False, True])
def test_design_into_the_folder_of_its_mesh_keeps_the_mesh(tmp_path, force, capsys):
    folder = tmp_path / "scans"
    folder.mkdir()
    mesh = folder / "cube.obj"
    mesh.write_bytes(CUBE.read_bytes())
    assert fab("design", mesh, "-o", folder, *DESIGN, *(["--force"] if force else [])) == 1
    assert "an input of this command" in capsys.readouterr().err
    assert mesh.read_bytes() == CUBE.read_bytes() and [p.name for p in folder.iterdir()] == ["cube.obj"]


def test_design_never_turns_a_file_into_a_folder(tmp_path, capsys):
    f = tmp_path / "design"
    f.write_bytes(b"a file the user named design\n")
    assert fab("design", CUBE, "-o", f, *DESIGN, "--force") == 1
    assert "is not a directory" in capsys.readouterr().err
    assert f.read_bytes() == b"a file the user named design\n"


def test_design_replaces_a_bundle_only_with_force(bundle, tmp_path, capsys):
    d = tmp_path / "design"
    shutil.copytree(bundle, d)
    before = tree(d)
    assert fab("design", CUBE, "-o", d, *DESIGN) == 1
    assert "pass --force" in capsys.readouterr().err and tree(d) == before
    assert fab("design", CUBE, "-o", d, *DESIGN, "--unit-mm", "10", "--force") == 0
    report = json.loads((d / "report.json").read_text())
    assert report["units"]["model_unit_mm"] == 10.0  # the new bundle, whole
    assert sorted(p.name for p in tmp_path.iterdir()) == ["design"]


def test_a_bundle_holding_a_file_of_the_user_is_not_replaced(bundle, tmp_path, capsys):
    d = tmp_path / "design"
    shutil.copytree(bundle, d)
    (d / "my-notes.txt").write_text("where I left off\n")
    before = tree(d)
    assert fab("design", CUBE, "-o", d, *DESIGN, "--force") == 1
    assert "is not a design bundle" in capsys.readouterr().err and tree(d) == before


def test_a_failed_design_leaves_the_old_bundle(bundle, tmp_path, capsys):
    d = tmp_path / "design"
    shutil.copytree(bundle, d)
    before = tree(d)
    assert fab("design", CLOSED, "-o", d, *DESIGN, "--force") == 1
    assert "closed" in capsys.readouterr().err and tree(d) == before


# ------------------------------------------------------------------------------------------------ fab plan
@pytest.mark.parametrize("force", [False, True])
def test_plan_never_replaces_a_folder_of_other_files(bundle, tmp_path, force, capsys):
    before = user_folder(tmp_path / "mine")
    rc = fab("plan", bundle, "--printer", PRINTER, "--policy", "rigid", "-o", tmp_path / "mine",
             *(["--force"] if force else []))
    assert rc == 1 and tree(tmp_path / "mine") == before
    assert "is not a print job" in capsys.readouterr().err  # --force or not: it is not ours


def test_plan_into_its_own_bundle_keeps_the_bundle(bundle, tmp_path, capsys):
    d = tmp_path / "design"
    shutil.copytree(bundle, d)
    before = tree(d)
    assert fab("plan", d, "--printer", PRINTER, "--policy", "rigid", "-o", d, "--force") == 1
    assert "is an input of this command" in capsys.readouterr().err and tree(d) == before


def test_plan_replaces_its_job_with_force(bundle, tmp_path):
    j = tmp_path / "job"
    assert fab("plan", bundle, "--printer", PRINTER, "--policy", "rigid", "-o", j) == 0
    assert fab("plan", bundle, "--printer", PRINTER, "--policy", "rigid", "-o", j, "--force", "--name", "again") == 0
    assert yaml.safe_load((j / "job.yaml").read_text())["name"] == "again"


# ------------------------------------------------------------------------------------------------ fab inspect
def test_inspect_never_writes_into_a_folder_of_other_files(bundle, tmp_path, capsys):
    before = user_folder(tmp_path / "mine")
    assert fab("inspect", bundle / "folded.obj", bundle, "-o", tmp_path / "mine", "--force") == 1
    assert "is not the output of fab inspect" in capsys.readouterr().err and tree(tmp_path / "mine") == before


def test_inspect_replaces_its_output_only_with_force_and_atomically(bundle, tmp_path, monkeypatch, capsys):
    out = tmp_path / "inspect"
    assert fab("inspect", bundle / "folded.obj", bundle, "-o", out, "--samples", "2000") == 0
    assert sorted(p.name for p in out.iterdir()) == ["aligned_scan.ply", "heatmap.png", "inspect.json"]
    report = json.loads((out / "inspect.json").read_text())
    assert report["files"]["report"] == str(out / "inspect.json")  # the final place, not the temp folder's
    before = tree(out)
    assert fab("inspect", bundle / "folded.obj", bundle, "-o", out, "--samples", "2000") == 1
    assert "pass --force" in capsys.readouterr().err and tree(out) == before

    import trimesh

    def fail(self, *a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(trimesh.Trimesh, "export", fail)  # the second of the three files fails
    with pytest.raises(OSError):
        fab("inspect", bundle / "folded.obj", bundle, "-o", out, "--samples", "2000", "--force")
    assert tree(out) == before and sorted(p.name for p in tmp_path.iterdir()) == ["inspect"]


# ------------------------------------------------------------------------------------------------ fab report
def test_report_never_overwrites_a_file_that_is_not_a_page(bundle, tmp_path, capsys):
    d = tmp_path / "design"
    shutil.copytree(bundle, d)
    before = tree(d)
    assert fab("report", d, "-o", d / "report.json") == 1
    assert "is not an HTML page" in capsys.readouterr().err and tree(d) == before


def test_a_failed_report_leaves_no_temp_file_and_the_old_page(bundle, tmp_path, monkeypatch):
    from fab import pipeline

    page = tmp_path / "report.html"
    assert fab("report", bundle, "-o", page) == 0
    old = page.read_bytes()

    def fail(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(OSError):
        pipeline.write_report(bundle, page)
    assert page.read_bytes() == old and [p.name for p in tmp_path.iterdir()] == ["report.html"]


# ------------------------------------------------------------------------------------------------ fab make
def test_a_failed_make_leaves_nothing_it_created(tmp_path, capsys):
    out = tmp_path / "out"
    assert fab("make", CLOSED, "--printer", PRINTER, "-o", out, *DESIGN) == 1
    assert "closed" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_a_failed_make_into_an_existing_folder_leaves_it_as_it_was(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    assert fab("make", CLOSED, "--printer", PRINTER, "-o", out, *DESIGN) == 1
    assert out.is_dir() and list(out.iterdir()) == []


def test_a_make_whose_plan_fails_keeps_only_the_finished_design(tmp_path, capsys):
    out = tmp_path / "out"
    assert fab("make", CUBE, "--printer", PRINTER, "-o", out, *DESIGN, "--max-predicted-error", "0.001") == 1
    assert "--max-predicted-error" in capsys.readouterr().err
    assert [p.name for p in tmp_path.iterdir()] == ["out"] and [p.name for p in out.iterdir()] == ["design"]
    assert fab("plan", out / "design", "--printer", PRINTER, "--policy", "rigid", "-o", tmp_path / "j") == 0


@pytest.mark.parametrize("foreign", ["notes.txt", "run/notes.txt", "design/notes.txt"])
def test_make_force_never_replaces_what_it_did_not_write(tmp_path, foreign, capsys):
    out = tmp_path / "out"
    assert fab("make", CUBE, "--printer", PRINTER, "-o", out, *DESIGN) == 0
    (out / foreign).parent.mkdir(parents=True, exist_ok=True)
    (out / foreign).write_text("mine\n")
    before = tree(out)
    assert fab("make", CUBE, "--printer", PRINTER, "-o", out, *DESIGN, "--force") == 1
    assert "is not the outputs of fab make" in capsys.readouterr().err and tree(out) == before


def test_make_force_replaces_its_own_outputs(tmp_path):
    out = tmp_path / "out"
    assert fab("make", CUBE, "--printer", PRINTER, "-o", out, *DESIGN, "--sim", "--yes") == 0
    assert fab("make", CUBE, "--printer", PRINTER, "-o", out, *DESIGN, "--unit-mm", "15", "--force") == 0
    report = json.loads((out / "design" / "report.json").read_text())
    assert report["units"]["model_unit_mm"] == 15.0


# ------------------------------------------------------------------------------------------------ calibration
def _copy(src: pathlib.Path, dst: pathlib.Path) -> pathlib.Path:
    dst.write_bytes(src.read_bytes())
    return dst


def test_calibrate_plan_force_never_wipes_recorded_angles(tmp_path, capsys):
    run = _copy(RUN1, tmp_path / "run1.yaml")
    assert len(yaml.safe_load(run.read_text())["records"]) > 0
    assert fab("calibrate", "plan", "--widths-mm", "1,2", "--film-mm", "0.3", "--resin-mm", "0.3", "--force",
               "-o", run) == 1
    assert "never overwritten, not even with --force" in capsys.readouterr().err
    assert run.read_bytes() == RUN1.read_bytes() and not (tmp_path / "run1.coupon").exists()


def test_calibrate_plan_force_replaces_a_run_without_records(tmp_path):
    run = tmp_path / "run.yaml"
    plan = ["calibrate", "plan", "--widths-mm", "1,2", "--film-mm", "0.3", "--resin-mm", "0.3", "-o", run]
    assert fab(*plan) == 0
    assert fab(*plan, "--replicates", "1", "--force") == 0
    assert len(yaml.safe_load(run.read_text())["hinges"]) == 4


@pytest.mark.parametrize("out", ["run1.yaml", "./run1.yaml", "run2.yaml", "other-run.yaml"])
def test_calibrate_fit_never_writes_over_an_input_or_a_run(tmp_path, out, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    _copy(RUN1, tmp_path / "run1.yaml")
    _copy(RUN2, tmp_path / "run2.yaml")
    _copy(RUN2, tmp_path / "other-run.yaml")
    before = tree(tmp_path)
    assert fab("calibrate", "fit", "run1.yaml", "run2.yaml", "-o", out) == 1
    assert tree(tmp_path) == before
    err = capsys.readouterr().err
    assert ("a run file is never overwritten" if out == "other-run.yaml" else "is also an input") in err


def test_calibrate_fit_plot_never_writes_over_an_input(tmp_path, capsys):
    run = _copy(RUN1, tmp_path / "run1.yaml")
    assert fab("calibrate", "fit", run, "-o", tmp_path / "cal.yaml", "--plot", run) == 1
    assert run.read_bytes() == RUN1.read_bytes() and not (tmp_path / "cal.yaml").exists()


@pytest.mark.parametrize("option", ["-o", "--board-png"])
def test_calibrate_camera_never_writes_over_a_photo(tmp_path, option, capsys):
    photos = [tmp_path / "board1.png", tmp_path / "board2.png"]
    for p in photos:
        p.write_bytes(b"\x89PNG a photo of the board " + p.name.encode())
    before = tree(tmp_path)
    argv = ["-o", tmp_path / "cam.yaml", "--board-png", photos[1]] if option == "--board-png" else ["-o", photos[0]]
    assert fab("calibrate", "camera", *photos, *argv) == 1
    assert "is also an input" in capsys.readouterr().err and tree(tmp_path) == before


def test_calibrate_plan_never_writes_into_a_folder_of_other_files(tmp_path, capsys):
    before = user_folder(tmp_path / "run.coupon")
    assert fab("calibrate", "plan", "--widths-mm", "1,2", "--film-mm", "0.3", "--resin-mm", "0.3",
               "-o", tmp_path / "run.yaml") == 1
    assert "never replaced" in capsys.readouterr().err
    assert tree(tmp_path / "run.coupon") == before and not (tmp_path / "run.yaml").exists()


def test_record_leaves_no_lock_file(tmp_path):
    run = _copy(RUN1, tmp_path / "run.yaml")
    n = len(yaml.safe_load(run.read_text())["records"])
    assert fab("calibrate", "record", run, "--hinge", "0", "--angle-deg", "40") == 0
    assert fab("calibrate", "record", run, "--hinge", "99", "--angle-deg", "40") == 1  # refused
    assert fab("calibrate", "record", tmp_path / "missing.yaml", "--hinge", "0", "--angle-deg", "40") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.yaml"]
    assert len(yaml.safe_load(run.read_text())["records"]) == n + 1


def test_concurrent_records_are_all_kept(tmp_path):
    """Four processes append ten records each at once: all forty arrive (the lock is the run file's own)."""
    run = _copy(RUN1, tmp_path / "run.yaml")
    n = len(yaml.safe_load(run.read_text())["records"])
    code = textwrap.dedent(f"""
        import sys
        from calibration.run_file import Record, append_records
        w = int(sys.argv[1])
        for k in range(10):
            append_records({str(run)!r}, [Record(hinge=w, angle_rad=0.01 * k, source=f"writer{{w}}")])
    """)
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    procs = [subprocess.Popen([sys.executable, "-c", code, str(w)], env=env) for w in range(4)]
    assert [p.wait(timeout=300) for p in procs] == [0, 0, 0, 0]
    records = yaml.safe_load(run.read_text())["records"]
    assert len(records) == n + 40
    for w in range(4):  # each writer's records, all of them, in its own order
        mine = [r["angle_rad"] for r in records if r.get("source") == f"writer{w}"]
        assert mine == pytest.approx([0.01 * k for k in range(10)])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.yaml"]
