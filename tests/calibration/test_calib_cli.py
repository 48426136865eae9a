"""fab calibrate: help, width, JSON on stdout, one-line errors with exit 1."""

import json
import math

import pytest

from calibration import Calibration


def test_help_lists_the_subcommands(fab_main, capsys):
    with pytest.raises(SystemExit) as e:
        fab_main(["calibrate", "--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    for name in ("plan", "record", "measure", "camera", "fit", "width"):
        assert name in out


def test_missing_subcommand_is_a_usage_error(fab_main, capsys):
    with pytest.raises(SystemExit) as e:
        fab_main(["calibrate"])
    assert e.value.code == 2


def test_width_human_and_json(fab_main, capsys):
    assert fab_main(["calibrate", "width", "--calibration", "paper", "--angle-deg", "90", "--pitch-um", "50"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("3.3324 mm") and "67 px = 3.3500 mm" in out
    assert fab_main(["calibrate", "width", "--calibration", "paper", "--angle-rad", str(math.pi / 2), "--json",
                     "--pitch-um", "50"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["width_mm"] == pytest.approx((math.pi / 2 - 0.46) * 3)
    assert res["pixels"] == 67 and res["status"] == "ok"
    assert res["quantization_error_deg"] == pytest.approx(math.degrees((3.35 - res["width_mm"]) / 3))


def test_width_policy_errors_and_snap(fab_main, capsys, tmp_path):
    assert fab_main(["calibrate", "width", "--calibration", "paper", "--angle-deg", "20"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("fab calibrate: error: angle 20.00 degrees is below") and err.count("\n") == 1
    assert fab_main(["calibrate", "width", "--calibration", "paper", "--angle-deg", "20", "--policy", "snap",
                     "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["status"] == "snapped"
    cal = tmp_path / "cal.yaml"
    Calibration.paper_default().replace(range_width_mm=(0.5, 3.0)).save(cal)
    assert fab_main(["calibrate", "width", "--calibration", str(cal), "--angle-deg", "120"]) == 1
    assert "above the largest calibrated angle" in capsys.readouterr().err
    assert fab_main(["calibrate", "width", "--calibration", str(tmp_path / "nope.yaml"), "--angle-deg", "90"]) == 1
    assert "cannot read calibration file" in capsys.readouterr().err


def test_width_needs_an_angle_with_a_unit(fab_main, capsys):
    with pytest.raises(SystemExit) as e:
        fab_main(["calibrate", "width", "--calibration", "paper"])
    assert e.value.code == 2


def test_camera_board_png(fab_main, capsys, tmp_path):
    png = tmp_path / "board.png"
    assert fab_main(["calibrate", "camera", "--board-png", str(png), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["board"]["squares"] == "7x5"
    from PIL import Image

    img = Image.open(png)
    assert round(img.info["dpi"][0]) == 300
    assert img.size[0] == pytest.approx((7 + 2) * 30 * 300 / 25.4, abs=2)
    import cv2
    import numpy as np

    from calibration.camera import CharucoSpec

    board = CharucoSpec.parse("7x5", 30.0, 22.0, "DICT_5X5_100").board()
    corners, ids, _, _ = cv2.aruco.CharucoDetector(board).detectBoard(np.array(img.convert("L")))
    assert len(ids) == 6 * 4  # every inner chessboard corner
    c = {int(i): p for i, p in zip(ids.ravel(), corners.reshape(-1, 2))}
    assert np.linalg.norm(c[1] - c[0]) == pytest.approx(30 * 300 / 25.4, rel=0.005)  # one square, at scale


def test_the_example_files_are_valid_and_fit_to_the_shipped_calibration(tmp_path):
    import pathlib

    from calibration.camera import load_camera
    from calibration.fit import fit_runs
    from calibration.records_csv import read_records_csv
    from calibration.run_file import load_run

    ex = pathlib.Path(__file__).resolve().parents[2] / "examples" / "calibration"
    cal = Calibration.load(ex / "example-calibration.yaml")
    runs = [ex / "example-run1.yaml", ex / "example-run2.yaml"]
    assert all(len(load_run(p).records) == 24 for p in runs)
    refit = fit_runs(runs).calibration
    assert refit.a_rad == pytest.approx(cal.a_rad) and refit.b == pytest.approx(cal.b)
    assert load_camera(ex / "example-camera.yaml").image_width == 1920
    assert len(read_records_csv(ex / "example-records.csv", source="csv", time="")) == 2
