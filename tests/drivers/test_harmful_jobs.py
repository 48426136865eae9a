"""Jobs that would hurt the printer are refused before the first byte: a Z that goes down, repeats or leaves the
travel; a G-code string that breaks the line protocol or is an emergency command; an exposure without bound.
And dry runs that were right are not failed: a projector-light job, a layer with an all-black mask (while a dose
that really is missing is still caught)."""

import dataclasses
import json
import pathlib

import pytest
import yaml

sim = pytest.importorskip("sim")

import fab.cli  # noqa: E402
from driver_jobs import edit_job, make_job  # noqa: E402
from drivers.errors import JobError  # noqa: E402
from drivers.gcode import command_problem  # noqa: E402
from drivers.job import load_job  # noqa: E402
from drivers.job_checks import EXPOSURE_CEILING_S, preflight, z_problems  # noqa: E402
from drivers.projector import read_record  # noqa: E402
from fab.dry_run import ledger_problems  # noqa: E402
from fab.errors import FabError  # noqa: E402
from fab.printer_profile import profile_from_dict  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[2]
EXAMPLE_PRINTER = ROOT / "examples" / "printer.yaml"


@pytest.fixture
def fab_main(monkeypatch):
    monkeypatch.setattr(fab.cli, "COMMANDS", {"print": "fab.cmd_print", "plan": "fab.cmd_plan"})
    return fab.cli.main


def one_line_error(capsys):
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and "Traceback" not in err, err
    return err


# ---------------------------------------------------------------- Z

def test_z_problems_hand_computed():
    heights = [("a", 50), ("b", 100), ("c", 100), ("d", 80), ("e", 150), ("f", 151), ("g", 120), ("h", 0)]
    assert z_problems(heights, 0, 150) == [
        ("c", "100 um does not rise above b (100 um): Z must rise from layer to layer"),
        ("d", "80 um does not rise above b (100 um): Z must rise from layer to layer"),
        ("f", "151 um is outside the Z travel 0..150 um"),
        ("g", "120 um does not rise above e (150 um): Z must rise from layer to layer"),
        ("h", "0 um is outside the Z travel 0..150 um (a layer at min_um would press the plate onto the vat "
              "floor)"),
    ]
    assert z_problems([("a", 1), ("b", 2)], 0, 2) == []


@pytest.mark.parametrize("z, fragment", [
    ([50, 100, 100], "layers[2].z_um: 100 um does not rise above layers[1].z_um (100 um)"),
    ([50, 100, 60], "layers[2].z_um: 60 um does not rise above layers[1].z_um (100 um)"),
    ([50, 100, 150001], "layers[2].z_um: 150001 um is outside the Z travel 0..150000 um"),
])
def test_the_loader_refuses_a_z_that_goes_down_repeats_or_leaves_the_travel(tmp_path, z, fragment):
    job = make_job(tmp_path / "job", layers=3)
    edit_job(job, lambda doc: [lay.update(z_um=v) for lay, v in zip(doc["layers"], z)])
    with pytest.raises(JobError) as e:
        load_job(job)
    assert fragment in str(e.value) and str(e.value).count("\n") == 0


def test_fab_print_refuses_it_before_the_first_byte(tmp_path, fab_main, capsys):
    job = make_job(tmp_path / "job", layers=3)
    edit_job(job, lambda doc: doc["layers"][2].update(z_um=40))
    assert fab_main(["print", str(job), "--sim", "--yes", "--run-dir", str(tmp_path / "run")]) == 1
    assert "layers[2].z_um: 40 um does not rise above layers[1].z_um (100 um)" in one_line_error(capsys)
    assert not (tmp_path / "run").exists()  # no run folder, no port opened


def test_the_pre_print_check_catches_a_job_changed_after_loading(tmp_path):
    job = load_job(make_job(tmp_path / "job", layers=3))
    layers = list(job.layers)
    layers[1] = dataclasses.replace(layers[1], z_um=layers[0].z_um)
    with pytest.raises(JobError, match=r"layers\[1\].z_um: 50 um does not rise above layers\[0\].z_um"):
        preflight(dataclasses.replace(job, layers=tuple(layers)))
    preflight(job)  # the job as loaded passes


def test_fab_plan_refuses_a_stack_beyond_the_travel(tmp_path, fab_main, capsys):
    d = yaml.safe_load(EXAMPLE_PRINTER.read_text())
    d["z_stage"]["max_um"] = 1000  # the stack reaches 1100 um (film 300 + 400 front + 400 back)
    printer = tmp_path / "printer.yaml"
    printer.write_text(yaml.safe_dump(d))
    rc = fab_main(["plan", str(tmp_path / "no-design-needed"), "--printer", str(printer), "-o", str(tmp_path / "job")])
    assert rc == 1
    err = one_line_error(capsys)
    assert "layer constraining_back_000: Z 1050 um is outside the Z travel 0..1000 um" in err
    assert not (tmp_path / "job").exists()


def test_the_example_profile_plans_a_rising_z():
    from fab.job import layer_table
    table = layer_table(profile_from_dict(yaml.safe_load(EXAMPLE_PRINTER.read_text())))
    z = [lay["z_um"] for lay in table]
    assert all(b > a for a, b in zip(z, z[1:])) and z_problems([("x", v) for v in z], 0, 150000) == []


# ---------------------------------------------------------------- G-code strings

@pytest.mark.parametrize("command, fragment", [
    ("M107\nM112", "line break"),
    ("M106 S255\r", "line break"),
    ("M106*12", "'*'"),
    (";", "empty or only a ';' comment"),
    ("  ; light on", "empty or only a ';' comment"),
    ("", "empty"),
    ("M112", "emergency stop"),
    ("m112", "emergency stop"),
    ("M0112", "emergency stop"),
    ("M106 S255 M112", "emergency stop"),
    ("M110 N0", "line number"),
    ("N5 M106", "begins with a line number"),
    ("M999", "restarts the firmware"),
    ("M108", "emergency-parser"),
    ("M410", "emergency-parser"),
    ("M0", "waits for the user"),
    ("M106 S255\x00", "printable ASCII"),
    ("M106 S25\u00b5", "printable ASCII"),
    ("M106 " + "S255 " * 20, "characters long"),
    ("=M106", "does not begin with a command word"),
])
def test_command_problem_refuses_what_breaks_the_line_protocol(command, fragment):
    problem = command_problem(command)
    assert problem is not None and fragment in problem, problem


@pytest.mark.parametrize("command", ["M106 S255", "M107", "G28 Z", "G28", "M3 S1000 ; the UV LED", "M42 P4 S255",
                                     "SET_PIN PIN=uv VALUE=1", "M106 P1 S200", "M1120", "T0"])
def test_command_problem_accepts_ordinary_commands(command):
    assert command_problem(command) is None


@pytest.mark.parametrize("section, key, value", [
    ("light", "on_gcode", "M106 S255\nM112"),
    ("light", "off_gcode", ";"),
    ("light", "off_gcode", "M112"),
    ("z_stage", "home_gcode", "G28 Z*"),
    ("z_stage", "home_gcode", "M110 N0"),
])
def test_the_job_loader_refuses_such_gcode_naming_the_key(tmp_path, section, key, value):
    job = make_job(tmp_path / "job", layers=2)
    edit_job(job, lambda doc: doc[section].update({key: value}))
    with pytest.raises(JobError) as e:
        load_job(job)
    assert f"{section}.{key}: {value!r}" in str(e.value) and str(e.value).count("\n") == 0


@pytest.mark.parametrize("section, key, value", [
    ("light", "on_gcode", "M106 S255\nM112"),
    ("light", "off_gcode", ";"),
    ("z_stage", "home_gcode", "M112"),
])
def test_the_printer_profile_refuses_such_gcode_naming_the_key(section, key, value):
    d = yaml.safe_load(EXAMPLE_PRINTER.read_text())
    d[section][key] = value
    with pytest.raises(FabError) as e:
        profile_from_dict(d, "printer.yaml")
    assert str(e.value).startswith(f"printer.yaml: {section}.{key}: {value!r}")


def test_a_projector_light_profile_needs_no_light_gcode():
    d = yaml.safe_load(EXAMPLE_PRINTER.read_text())
    d["light"] = {"mode": "projector", "on_gcode": "", "off_gcode": ""}
    profile_from_dict(d, "printer.yaml")


def test_fab_print_of_a_job_with_bad_gcode_is_one_line_and_sends_nothing(tmp_path, fab_main, capsys):
    job = make_job(tmp_path / "job", layers=2)
    edit_job(job, lambda doc: doc["light"].update(off_gcode="M107\nM112"))
    assert fab_main(["print", str(job), "--sim", "--yes", "--run-dir", str(tmp_path / "run")]) == 1
    assert "light.off_gcode: 'M107\\nM112' holds a line break" in one_line_error(capsys)
    assert not (tmp_path / "run").exists()


# ---------------------------------------------------------------- exposures without bound

def test_an_exposure_of_1e9_s_is_refused_at_load(tmp_path, fab_main, capsys):
    job = make_job(tmp_path / "job", layers=2, max_exposure_s=1e9)
    edit_job(job, lambda doc: doc["layers"][1].update(exposure_s=1e9))
    assert fab_main(["print", str(job), "--sim", "--yes", "--run-dir", str(tmp_path / "run")]) == 1
    err = one_line_error(capsys)
    assert f"limits.max_exposure_s: must be > 0 and at most {EXPOSURE_CEILING_S:g} s, got 1000000000.0" in err


def test_an_exposure_above_the_jobs_limit_is_refused(tmp_path):
    job = make_job(tmp_path / "job", layers=2, max_exposure_s=10.0)
    edit_job(job, lambda doc: doc["layers"][1].update(exposure_s=10.5))
    with pytest.raises(JobError, match=r"layers\[1\].exposure_s: 10.5 s exceeds limits.max_exposure_s = 10.0 s"):
        load_job(job)


def test_the_profile_schema_bounds_exposures():
    d = yaml.safe_load(EXAMPLE_PRINTER.read_text())
    d["limits"]["max_exposure_s"] = 1e9
    with pytest.raises(FabError, match=r"limits.max_exposure_s = 1000000000.0 is out of range \[0.01, 3600.0\]"):
        profile_from_dict(d, "p.yaml")
    d = yaml.safe_load(EXAMPLE_PRINTER.read_text())
    d["stack"]["constraining_back"]["exposure_s"] = 130.0  # within the schema's 600, above the limit 120
    with pytest.raises(FabError, match="exceeds limits.max_exposure_s"):
        profile_from_dict(d, "p.yaml")


# ---------------------------------------------------------------- no false dry-run failures, no missed dose

def dry_run(fab_main, job, run_dir, capsys):
    rc = fab_main(["print", str(job), "--sim", "--yes", "--run-dir", str(run_dir)])
    return rc, capsys.readouterr().err


def test_a_projector_light_job_dry_runs_clean(tmp_path, fab_main, capsys):
    job = make_job(tmp_path / "job", layers=4, light_mode="projector", exposures=[3.0, 1.5, 2.0, 2.5])
    rc, err = dry_run(fab_main, job, tmp_path / "run", capsys)
    assert rc == 0 and "ledger matches the job" in err, err
    frames = [f for f in read_record(tmp_path / "run" / "frames") if f["kind"] == "frame"]
    assert [round(f["end_s"] - f["start_s"], 6) for f in frames] == [3.0, 1.5, 2.0, 2.5]


def test_a_missing_or_short_dose_is_still_caught_in_projector_mode(tmp_path, fab_main, capsys):
    job = make_job(tmp_path / "job", layers=3, light_mode="projector", exposure_s=2.0)
    rc, _ = dry_run(fab_main, job, tmp_path / "run", capsys)
    assert rc == 0
    ledger = sim.Ledger.from_json((tmp_path / "run" / "ledger.json").read_text())
    index = tmp_path / "run" / "frames" / "index.csv"
    rows = index.read_text().splitlines()
    frame_rows = [i for i, row in enumerate(rows) if ",frame," in row]
    short = rows[frame_rows[1]].split(",")
    short[-1] = str(float(short[-2]) + 1.5)  # layer 1's mask shown 1.5 s instead of 2
    rows[frame_rows[1]] = ",".join(short)
    index.write_text("\n".join(rows) + "\n")
    assert ledger_problems(tmp_path / "run", ledger) == ["layer 1: exposed 1.5000 s, planned 2.0 s"]
    del rows[frame_rows[2]]  # and layer 2's never shown
    index.write_text("\n".join(rows) + "\n")
    assert "2 doses for 3 layers" in ledger_problems(tmp_path / "run", ledger)


def black_mask_job(tmp_path, light_mode="gcode"):
    job = make_job(tmp_path / "job", layers=4, light_mode=light_mode)
    black = job / "masks" / "black.png"
    from PIL import Image
    Image.new("L", (32, 16), 0).save(black)
    import hashlib
    sha = hashlib.sha256(black.read_bytes()).hexdigest()
    edit_job(job, lambda doc: doc["layers"][2].update(mask="masks/black.png", mask_sha256=sha))
    return job


@pytest.mark.parametrize("light_mode", ["gcode", "projector"])
def test_a_layer_with_an_all_black_mask_dry_runs_clean(tmp_path, fab_main, capsys, light_mode):
    job = black_mask_job(tmp_path, light_mode)
    rc, err = dry_run(fab_main, job, tmp_path / "run", capsys)
    assert rc == 0 and "ledger matches the job" in err, err
    frames = [f for f in read_record(tmp_path / "run" / "frames") if f["kind"] == "frame"]
    assert [f["lit_px"] > 0 for f in frames] == [True, True, False, True]


def test_a_missing_dose_is_still_caught_with_gcode_light(tmp_path, fab_main, capsys):
    job = black_mask_job(tmp_path)
    rc, _ = dry_run(fab_main, job, tmp_path / "run", capsys)
    assert rc == 0
    data = json.loads((tmp_path / "run" / "ledger.json").read_text())
    # the board never switched the light on for the all-black layer (index 2: the third light interval)
    ons = [i for i, e in enumerate(data["events"]) if e["kind"] == "light_on"]
    offs = [i for i, e in enumerate(data["events"]) if e["kind"] == "light_off"]
    drop = {ons[2], offs[2]}
    ledger = sim.Ledger([sim.Event(**e) for i, e in enumerate(data["events"]) if i not in drop])
    problems = ledger_problems(tmp_path / "run", ledger)
    assert problems[0] == "3 doses for 4 layers" and "layer 2: dose 2 was given through another mask" in problems
