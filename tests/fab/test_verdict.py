"""The printability verdict (fab.verdict): the rule on hand-made reports, --max-predicted-error, and
`fab plan --json` against the job's report.json."""

import argparse
import json
import re
import shutil

import pytest

from fab.cli import main
from fab.verdict import check_limit, parse_error_limit, verdict
from synth import make_bundle, strip, strip_angles, vertical_angles

PLAN_KEYS = ["job_dir", "name", "layers", "policy", "hinges", "panels_vanished", "predicted", "gap_error_px_max",
             "gap_hinges_measured", "verdict", "max_predicted_error", "warnings"]
HINGE_KEYS = ["count", "ok", "rigid", "snapped", "clamped", "made_rigid", "unreachable", "valley", "mountain"]
DIST_KEYS = ["hausdorff_max_mm", "hausdorff_mean_mm", "hausdorff_max_rel", "diagonal_mm"]


def report(count=100, made_rigid=0, snapped=0, clamped=0, err_mm=0.5, diag_mm=250.0, vanished=0):
    unreach = ([{"id": i, "status": "rigid"} for i in range(made_rigid)]
               + [{"id": i, "status": "snapped"} for i in range(snapped)]
               + [{"id": i, "status": "clamped"} for i in range(clamped)])
    return {"hinges": {"count": count, "rigid": made_rigid, "ok": count - made_rigid - snapped - clamped,
                       "snapped": snapped, "clamped": clamped, "valley": 0, "mountain": 0, "unreachable": unreach},
            "predicted": {"hausdorff_max_mm": err_mm, "hausdorff_mean_mm": err_mm / 3,
                          "hausdorff_max_rel": err_mm / diag_mm, "diagonal_mm": diag_mm},
            "panels_vanished": vanished}


def test_as_designed_needs_every_hinge_calibrated_and_the_part_within_one_percent():
    v = verdict(report(err_mm=0.5))  # 0.2 % of 250 mm
    assert v.as_designed and v.text == ("prints as designed: every hinge within the calibration, the part within "
                                        "0.20 % of its diagonal (0.5 mm) of the design")
    assert not verdict(report(err_mm=2.6)).as_designed  # 1.04 %: quantization alone moved it too far
    assert verdict(report(err_mm=2.5)).as_designed      # exactly 1 %


def test_made_rigid_hinges_are_counted_and_the_error_given():
    v = verdict(report(count=100, made_rigid=86, err_mm=12.5))
    assert not v.as_designed
    assert v.text == ("prints 86 % of hinges rigid (86 of 100): the part will be 5.0 % of its diagonal (12.5 mm) "
                      "off the design")
    assert v.error_mm == 12.5 and v.error_rel == pytest.approx(0.05) and v.diagonal_mm == 250.0


def test_every_change_is_named_even_when_the_part_stays_close():
    v = verdict(report(count=200, snapped=6, clamped=1, vanished=2, err_mm=1.0))
    assert not v.as_designed
    assert "3.0 % of hinges snapped up to the smallest calibrated width (6 of 200)" in v.text
    assert "0.50 % of hinges clamped to the largest calibrated width (1 of 200)" in v.text
    assert "2 panel(s) vanish" in v.text and "0.40 % of its diagonal" in v.text
    v = verdict(report(err_mm=5.0))
    assert v.text.startswith("prints every hinge within the calibration: the part will be 2.0 %")


def test_error_limit_parses_mm_and_percent():
    assert parse_error_limit("0.5").mm == 0.5 and parse_error_limit("1.5%").rel == pytest.approx(0.015)
    assert parse_error_limit(" 2 % ".replace(" ", "")).limit_mm(300.0) == pytest.approx(6.0)
    for bad in ("0", "-1", "abc", "%", "nan", "inf", "1.5%%"):
        with pytest.raises(argparse.ArgumentTypeError, match="length in mm"):
            parse_error_limit(bad)


def test_check_limit_names_the_figure_and_the_limit():
    v = verdict(report(count=100, made_rigid=86, err_mm=12.5))
    assert check_limit(v, None) is None and check_limit(v, parse_error_limit("13")) is None
    line = check_limit(v, parse_error_limit("1.5%"))
    assert line == ("the predicted part is 12.5 mm (5.0 % of its diagonal) off the design (86 % of hinges rigid "
                    "(86 of 100)), past --max-predicted-error 1.5% (3.75 mm)")
    assert "past --max-predicted-error 10 mm" in check_limit(v, parse_error_limit("10"))


@pytest.fixture
def bundle(tmp_path):
    P, F = strip(4, 10.0)
    make_bundle(tmp_path / "design", P, F, strip_angles(P), unit_mm=0.5)
    return tmp_path / "design"


def test_plan_json_holds_the_decisive_figures(bundle, small_printer, tmp_path, capsys):
    shutil.copy(bundle / "folded.obj", bundle / "input.obj")  # the design folds exactly to its input
    out = tmp_path / "job"
    assert main(["plan", str(bundle), "--printer", str(small_printer[0]), "-o", str(out), "--json"]) == 0
    cap = capsys.readouterr()
    s = json.loads(cap.out)
    assert list(s) == PLAN_KEYS and list(s["hinges"]) == HINGE_KEYS
    r = json.loads((out / "report.json").read_text())
    assert s["job_dir"] == str(out) and s["layers"] == 16 and s["policy"] == "error"
    assert {k: s["hinges"][k] for k in ("count", "ok", "rigid", "snapped", "clamped", "valley", "mountain")} == \
        {k: r["hinges"][k] for k in ("count", "ok", "rigid", "snapped", "clamped", "valley", "mountain")}
    assert s["hinges"]["ok"] == 3 and s["hinges"]["made_rigid"] == 0
    d, i = s["predicted"]["to_design"], s["predicted"]["to_input"]
    assert list(d) == DIST_KEYS and d["hausdorff_max_mm"] == r["predicted"]["hausdorff_max_mm"]
    # input.obj is folded.obj: the distance to it is the distance to the design, computed a second time
    assert i["hausdorff_max_mm"] == pytest.approx(d["hausdorff_max_mm"], rel=1e-12)
    assert i["diagonal_mm"] == pytest.approx(d["diagonal_mm"]) and i["mesh"] == "input.obj"
    assert s["gap_hinges_measured"] == r["gap_measurement"]["hinges_measured"] > 0
    assert s["warnings"] == r["warnings"] + r["sl1"]["warnings"] and s["max_predicted_error"] is None
    # quantization moves the folds by under a degree: as designed, and the line on stderr says so
    assert s["verdict"]["as_designed"] and s["verdict"] == r["verdict"]
    assert f"fab plan: {s['verdict']['text']}\n" in cap.err and "prints as designed" in cap.err


def test_distance_to_a_moved_input_obeys_the_triangle_inequality(bundle, small_printer, tmp_path, capsys):
    V = [ln for ln in (bundle / "folded.obj").read_text().splitlines()]
    moved = []
    for ln in V:
        if ln.startswith("v "):
            x, y, z = map(float, ln.split()[1:4])
            ln = f"v {x!r} {y!r} {z + 2.0!r}"  # 2 model units = 1 mm off the design
        moved.append(ln)
    (bundle / "input.obj").write_text("\n".join(moved) + "\n")
    assert main(["-q", "plan", str(bundle), "--printer", str(small_printer[0]), "-o", str(tmp_path / "j"),
                 "--json"]) == 0
    p = json.loads(capsys.readouterr().out)["predicted"]
    d, i = p["to_design"]["hausdorff_max_mm"], p["to_input"]["hausdorff_max_mm"]
    assert abs(i - 1.0) <= d + 1e-9


def test_max_predicted_error_refuses_and_writes_nothing(bundle, small_printer, tmp_path, capsys):
    out = tmp_path / "job"
    assert main(["-q", "plan", str(bundle), "--printer", str(small_printer[0]), "-o", str(out),
                 "--max-predicted-error", "0.0001%"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("fab plan: error: the predicted part is ")
    assert "past --max-predicted-error 0.0001% (" in err and f"{out} not written" in err
    assert not out.exists() and not [p for p in tmp_path.iterdir() if p.name.startswith(".job")]
    assert main(["-q", "plan", str(bundle), "--printer", str(small_printer[0]), "-o", str(out),
                 "--max-predicted-error", "5"]) == 0
    r = json.loads((out / "report.json").read_text())
    assert r["max_predicted_error"] == {"limit": "5", "limit_mm": 5.0, "passed": True}


def test_a_bad_limit_is_a_usage_error(bundle, small_printer, tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["plan", str(bundle), "--printer", str(small_printer[0]), "-o", str(tmp_path / "j"),
              "--max-predicted-error", "1.5 mm"])
    assert e.value.code == 2
    assert "fab plan: error: argument --max-predicted-error: must be a length in mm" in capsys.readouterr().err


def test_no_nan_when_no_gap_could_be_measured(tmp_path, small_printer, capsys):
    P, F = strip(4, 10.0)
    # 20 degrees is below the paper's calibrated range: --policy rigid prints every hinge rigid, no gap to measure
    make_bundle(tmp_path / "d", P, F, vertical_angles(P, 20.0))
    assert main(["plan", str(tmp_path / "d"), "--printer", str(small_printer[0]), "-o", str(tmp_path / "j"),
                 "--policy", "rigid"]) == 0
    cap = capsys.readouterr()
    assert not re.search(r"\bnan\b", cap.out + cap.err, re.I) and "no hinge gap measured" in cap.out
    # the three folds are made rigid; the four flat diagonals are rigid by design, not counted as changed
    assert "fab plan: prints 43 % of hinges rigid (3 of 7)" in cap.err
    main(["-q", "plan", str(tmp_path / "d"), "--printer", str(small_printer[0]), "-o", str(tmp_path / "j2"),
          "--policy", "rigid", "--json"])
    assert json.loads(capsys.readouterr().out)["gap_error_px_max"] is None
