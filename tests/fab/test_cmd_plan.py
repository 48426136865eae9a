"""`fab plan` end to end: files, job.yaml per docs/job-format.md, atomic output, errors, .sl1 read back, cut files."""

import hashlib
import json
import re

import numpy as np
import pytest
import yaml
from PIL import Image

import fab.cli
from fab.sl1 import read_sl1
from synth import make_bundle, strip, strip_angles, vertical_angles

JOB_KEYS = ["schema_version", "name", "created_utc", "software_version", "projector", "z_stage", "light", "serial",
            "limits", "layers", "hinges"]
LAYER_KEYS = ["index", "name", "side", "kind", "z_um", "exposure_s", "mask", "mask_sha256", "home_before",
              "operator_step"]
HINGE_KEYS = ["id", "v0", "v1", "angle_rad", "width_mm", "realized_width_mm", "realized_angle_rad", "fold"]


@pytest.fixture
def cli(monkeypatch):
    # only this branch's commands: fab.cmd_design lives on main
    monkeypatch.setattr(fab.cli, "COMMANDS", {"plan": "fab.cmd_plan"})
    return fab.cli.main


@pytest.fixture
def bundle(tmp_path):
    P, F = strip(4, 10.0)
    make_bundle(tmp_path / "design", P, F, strip_angles(P), unit_mm=0.5)  # model units are half millimetres
    return tmp_path / "design"


@pytest.fixture
def job(cli, bundle, small_printer, tmp_path):
    out = tmp_path / "job"
    assert cli(["plan", str(bundle), "--printer", str(small_printer[0]), "-o", str(out)]) == 0
    return out


def test_plan_writes_every_file(job):
    for f in ["job.yaml", "cut.svg", "cut.dxf", "predicted.obj", "front.sl1", "back.sl1", "contact_sheet.png",
              "report.json", "masks/body_front.png", "masks/constraining_front.png", "masks/body_back.png",
              "masks/constraining_back.png"]:
        assert (job / f).is_file(), f
    assert not [p for p in job.parent.iterdir() if p.name.startswith(".job.")]  # no temp dirs left


def test_job_yaml_follows_the_format(job, small_printer):
    doc = yaml.safe_load((job / "job.yaml").read_text())
    assert list(doc) == JOB_KEYS and doc["schema_version"] == 1
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", doc["created_utc"])
    assert doc["projector"] == {"width_px": 1920, "height_px": 1080, "pitch_x_um": 50.0, "pitch_y_um": 50.0,
                                "mirror_x": False, "mirror_y": False}
    assert set(doc["z_stage"]) == {"min_um", "max_um", "feed_mm_min", "home_gcode"}
    assert set(doc["light"]) == {"mode", "on_gcode", "off_gcode"} and set(doc["serial"]) == {"baud"}
    assert set(doc["limits"]) == {"max_exposure_s"}
    layers = doc["layers"]
    assert [lay["index"] for lay in layers] == list(range(len(layers)))
    for lay in layers:
        assert list(lay) == LAYER_KEYS
        assert isinstance(lay["z_um"], int) and lay["z_um"] > 0
        data = (job / lay["mask"]).read_bytes()
        assert hashlib.sha256(data).hexdigest() == lay["mask_sha256"]
        im = Image.open(job / lay["mask"])
        assert im.mode == "L" and im.size == (1920, 1080)
        assert lay["exposure_s"] <= doc["limits"]["max_exposure_s"]
    # the stack: 6 + 2 front slices, then the flip, 6 + 2 back slices; Z rises within a side
    sides = [(lay["side"], lay["kind"]) for lay in layers]
    assert sides == [("front", "body")] * 6 + [("front", "constraining")] * 2 + [("back", "body")] * 6 + \
        [("back", "constraining")] * 2
    z = [lay["z_um"] for lay in layers]
    assert z[:8] == [350, 400, 450, 500, 550, 600, 650, 700]  # film 300 um, then 50 um slices
    # after the flip the film rests on the front's 400 um of resin: its back surface is at 400 + 300 um
    assert z[8:] == [750, 800, 850, 900, 950, 1000, 1050, 1100]
    steps = [(i, lay["home_before"], lay["operator_step"]) for i, lay in enumerate(layers) if lay["operator_step"]]
    assert [s[0] for s in steps] == [0, 8] and all(s[1] for s in steps)
    assert "turn the film over" in steps[1][2]
    for h in doc["hinges"]:
        assert list(h) == HINGE_KEYS and h["fold"] in ("valley", "mountain", "flat")


def test_hinge_table_widths_are_whole_pixels_and_give_their_angles(job):
    doc = yaml.safe_load((job / "job.yaml").read_text())
    from calibration import Calibration

    cal = Calibration.paper_default()
    gaps = [h for h in doc["hinges"] if h["realized_width_mm"] > 0]
    assert len(gaps) == 3
    for h in gaps:
        n = h["realized_width_mm"] / 0.05
        assert abs(n - round(n)) < 1e-6
        assert abs(h["realized_width_mm"] - h["width_mm"]) <= 0.025 + 1e-9
        assert h["realized_angle_rad"] == pytest.approx(np.sign(h["angle_rad"]) * cal.angle_rad(h["realized_width_mm"]),
                                                        abs=1e-6)
    rigid = [h for h in doc["hinges"] if h["realized_width_mm"] == 0]
    assert all(h["realized_angle_rad"] == 0 for h in rigid)


def test_report_has_predicted_shape_and_figures(job):
    r = json.loads((job / "report.json").read_text())
    p = r["predicted"]
    # quantization moves each fold by < 1 degree: the predicted strip stays within a fraction of a mm
    assert 0 < p["hausdorff_max_mm"] < 0.5 and p["closure_error_max_mm"] < 1e-9
    assert p["design_refold_hausdorff_max_mm"] < 1e-6
    assert r["gap_measurement"]["error_px_max_abs"] < 1.0
    assert r["hinges"]["valley"] == 2 and r["hinges"]["mountain"] == 1
    V = [ln for ln in (job / "predicted.obj").read_text().splitlines() if ln.startswith("v ")]
    assert len(V) == 10


def test_sl1_reads_back_bitmaps_orientation_and_pitch(job):
    doc = yaml.safe_load((job / "job.yaml").read_text())
    for side in ("front", "back"):
        s = read_sl1(job / f"{side}.sl1")
        cfg, ps = s["config"], s["prusaslicer"]
        layers = [lay for lay in doc["layers"] if lay["side"] == side]
        assert cfg["jobDir"] == f"design_{side}"
        assert s["names"] == [f"design_{side}{i:05d}.png" for i in range(len(layers))]
        assert len(s["layers"]) == len(layers)
        for img, lay in zip(s["layers"], layers):
            ref = np.asarray(Image.open(job / lay["mask"]))
            assert img.dtype == np.uint8 and img.shape == (1080, 1920)
            np.testing.assert_array_equal(img, ref)
        # orientation: landscape, images stored as shown, no mirroring; pitch = display size / pixels
        assert ps["display_orientation"] == "landscape"
        assert (int(ps["display_pixels_x"]), int(ps["display_pixels_y"])) == (1920, 1080)
        assert float(ps["display_width"]) / int(ps["display_pixels_x"]) == pytest.approx(0.05)
        assert float(ps["display_height"]) / int(ps["display_pixels_y"]) == pytest.approx(0.05)
        assert ps["display_mirror_x"] == "0" and ps["display_mirror_y"] == "0"
        assert float(cfg["layerHeight"]) == 0.05 and float(cfg["expTimeFirst"]) == layers[0]["exposure_s"]
        assert re.fullmatch(r"\d{4}-\d\d-\d\d at \d\d:\d\d:\d\d UTC", cfg["fileCreationTimestamp"])
        for key in ("expTime", "numFade", "printerModel", "printerProfile", "materialName", "printTime",
                    "usedMaterial"):
            assert key in cfg
        th = s["thumbnails"]
        assert th["thumbnail/thumbnail400x400.png"].size == (400, 400)
        assert th["thumbnail/thumbnail800x480.png"].size == (800, 480)
        assert all(t.mode == "RGBA" for t in th.values())
    # the orientation check proper: the back archive is the front mirrored about the flip axis
    f, b = read_sl1(job / "front.sl1")["layers"][0], read_sl1(job / "back.sl1")["layers"][0]
    assert np.abs(f.astype(int) - b[:, ::-1].astype(int)).max() <= 64
    assert np.abs(f.astype(int) - b.astype(int)).max() == 255  # and it is not symmetric by accident


def test_sl1_mirror_flags_and_portrait(cli, bundle, small_printer, tmp_path):
    d = small_printer[1]
    d["projector"].update(mirror_x=True, orientation="portrait", width_px=1080, height_px=1920)
    d["build_area"].update(width_mm=54.0, height_mm=96.0)
    prn = tmp_path / "p2.yaml"
    prn.write_text(yaml.safe_dump(d))
    out = tmp_path / "job2"
    assert cli(["plan", str(bundle), "--printer", str(prn), "-o", str(out)]) == 0
    s = read_sl1(out / "front.sl1")
    ps = s["prusaslicer"]
    assert ps["display_orientation"] == "portrait" and ps["display_mirror_x"] == "1"
    assert s["layers"][0].shape == (1920, 1080)
    assert (int(ps["display_pixels_x"]), int(ps["display_pixels_y"])) == (1920, 1080)
    r = json.loads((out / "report.json").read_text())
    assert abs(r["placement"]["rotation_deg"]) in (90.0,) or r["placement"]["pattern_box_mm"][0] < 50


def test_cut_files_at_scale(job):
    import ezdxf

    svg = (job / "cut.svg").read_text()
    assert 'width="96.0000mm"' in svg and 'viewBox="0 0 96.0000 54.0000"' in svg
    assert svg.count('class="cut"') == 1 and svg.count('class="outline"') == 1 and svg.count("<circle") == 3
    doc = ezdxf.readfile(job / "cut.dxf")
    assert doc.header["$INSUNITS"] == 4
    cuts = [e for e in doc.modelspace() if e.dxf.layer == "CUT"]
    assert len(cuts) == 1
    pts = np.array([p[:2] for p in cuts[0].get_points()])
    # the strip is 4 x 1 squares of 20 model units at model_unit_mm 0.5: 40 x 10 mm
    assert np.ptp(pts[:, 0]) == pytest.approx(40.0) and np.ptp(pts[:, 1]) == pytest.approx(10.0)
    svg_pts = np.array([[float(v) for v in xy.split(",")] for xy in
                        re.search(r'class="cut"[^>]* points="([^"]+)"', svg).group(1).split()])
    assert np.ptp(svg_pts[:, 0]) == pytest.approx(40.0, abs=1e-3)


def test_failure_leaves_no_job_dir(cli, bundle, small_printer, tmp_path, capsys):
    d = small_printer[1]
    d["build_area"].update(width_mm=15.0, height_mm=15.0)
    prn = tmp_path / "tiny.yaml"
    prn.write_text(yaml.safe_dump(d))
    out = tmp_path / "never"
    assert cli(["plan", str(bundle), "--printer", str(prn), "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert "does not fit" in err and "usable area is 11.0 x 11.0 mm" in err and "Traceback" not in err
    assert not out.exists() and not [p for p in tmp_path.iterdir() if p.name.startswith(".never")]


def test_existing_job_dir_needs_force(cli, job, bundle, small_printer, capsys):
    assert cli(["plan", str(bundle), "--printer", str(small_printer[0]), "-o", str(job)]) == 1
    assert "--force" in capsys.readouterr().err
    assert cli(["plan", str(bundle), "--printer", str(small_printer[0]), "-o", str(job), "--force"]) == 0
    assert (job / "job.yaml").is_file()


def test_unreachable_angles_policy(cli, tmp_path, small_printer, capsys):
    P, F = strip(4, 10.0)
    # 20 degrees is between rigid (3) and the paper's smallest calibrated angle (about 31)
    make_bundle(tmp_path / "d", P, F, vertical_angles(P, 20.0))
    out = tmp_path / "j"
    assert cli(["plan", str(tmp_path / "d"), "--printer", str(small_printer[0]), "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert "3 hinge angle(s) outside the calibrated range" in err and "hinge 1 (20.0 deg)" in err
    assert not out.exists()
    assert cli(["plan", str(tmp_path / "d"), "--printer", str(small_printer[0]), "-o", str(out),
                "--policy", "snap"]) == 0
    r = json.loads((out / "report.json").read_text())
    assert len(r["hinges"]["unreachable"]) == 3 and {u["status"] for u in r["hinges"]["unreachable"]} == {"snapped"}
    assert cli(["plan", str(tmp_path / "d"), "--printer", str(small_printer[0]), "-o", str(out), "--force",
                "--policy", "rigid"]) == 0
    r = json.loads((out / "report.json").read_text())
    assert r["hinges"]["rigid"] == r["hinges"]["count"] and len(r["hinges"]["unreachable"]) == 3


def test_bad_bundle_is_a_user_error(cli, tmp_path, small_printer, capsys):
    (tmp_path / "empty").mkdir()
    assert cli(["plan", str(tmp_path / "empty"), "--printer", str(small_printer[0]), "-o", str(tmp_path / "j")]) == 1
    assert "report.json" in capsys.readouterr().err


def test_help_lists_plan(cli, capsys):
    with pytest.raises(SystemExit) as e:
        cli(["plan", "--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    assert "--printer" in out and "--policy" in out and "--calibration" in out


def test_stdout_summary(cli, bundle, small_printer, tmp_path, capsys):
    assert cli(["-q", "plan", str(bundle), "--printer", str(small_printer[0]), "-o", str(tmp_path / "j")]) == 0
    out = capsys.readouterr().out
    assert "16 layers" in out and "Hausdorff" in out and "gap error" in out


def test_calibration_file_is_used(cli, bundle, small_printer, tmp_path):
    from calibration import Calibration

    cal = Calibration.paper_default().replace(b=0.2, range_width_mm=(0.1, 3.0))
    cal.save(tmp_path / "cal.yaml")
    out = tmp_path / "j"
    assert cli(["plan", str(bundle), "--printer", str(small_printer[0]), "--calibration", str(tmp_path / "cal.yaml"),
                "-o", str(out)]) == 0
    r = json.loads((out / "report.json").read_text())
    assert r["calibration"]["b"] == 0.2
    doc = yaml.safe_load((out / "job.yaml").read_text())
    w = [h["width_mm"] for h in doc["hinges"] if h["width_mm"] > 0]
    assert max(w) < 1.2  # twice the slope: about half the paper's widths


def test_job_yaml_numbers_read_back_as_numbers():
    from fab.job import _num, dump_job

    for x in (0.0, 1e-6, -2.5e-6, 1.2345678, 3.0, -0.5):
        v = yaml.safe_load(_num(x))
        assert isinstance(v, float) and abs(v - x) < 1e-6
    doc = {"schema_version": 1, "layers": [], "hinges": [
        {"id": 0, "v0": 1, "v1": 2, "angle_rad": 1e-6, "width_mm": 0.0, "realized_width_mm": 0.0,
         "realized_angle_rad": 0.0, "fold": "valley"}]}
    back = yaml.safe_load(dump_job(doc))
    assert back["hinges"][0] == {"id": 0, "v0": 1, "v1": 2, "angle_rad": 1e-6, "width_mm": 0.0,
                                 "realized_width_mm": 0.0, "realized_angle_rad": 0.0, "fold": "valley"}
    assert yaml.safe_load(dump_job({**doc, "hinges": []}))["hinges"] == []
