"""``fab design --printer``: the bundle records the printer it was made for, and ``fab plan`` holds it to that."""

import json
import pathlib
import shutil

import pytest

from fab.cli import main

ROOT = pathlib.Path(__file__).resolve().parents[2]
SADDLE = ROOT / "tests" / "data" / "cut_torus_inner_saddle.obj"
PRINTER = ROOT / "examples" / "printer.yaml"
# the saddle at a 95 mm diagonal, with 9 mm panels: a case the hinge selection completes (benchmarks/results_printable.md)
ARGS = ["--printer", str(PRINTER), "--unit-mm", "49.79", "--panel-mm", "9"]


@pytest.fixture(scope="module")
def printable_bundle(tmp_path_factory):
    out = tmp_path_factory.mktemp("printable") / "design"
    assert main(["-q", "design", str(SADDLE), "-o", str(out), *ARGS]) == 0
    return out


def test_the_bundle_records_printer_calibration_and_size(printable_bundle):
    from fab.hinge_widths import load_calibration
    from fab.printer_design import file_sha256
    from fab.printer_profile import load_profile

    rep = json.loads((printable_bundle / "report.json").read_text())
    made = rep["printer"]
    assert made["profile_sha256"] == file_sha256(PRINTER)
    assert made["calibration_sha256"] == load_calibration(None, load_profile(PRINTER)).sha256
    assert made["model_unit_mm"] == pytest.approx(49.79)
    pr = rep["printable"]
    assert pr["fold_min_rad"] >= pr["folds"]["alpha_min_rad"] * (1 - 1e-6)
    assert pr["folding_hinges"] + pr["rigid_hinges"] == rep["hinges"]["count"]
    assert "predicted" in rep["metrics"]


def test_plan_with_the_default_policy_takes_it_without_an_unreachable_hinge(printable_bundle, tmp_path):
    job = tmp_path / "job"
    assert main(["-q", "plan", str(printable_bundle), "--printer", str(PRINTER), "-o", str(job)]) == 0
    rep = json.loads((job / "report.json").read_text())
    assert rep["hinges"]["unreachable"] == []
    assert rep["hinges"]["snapped"] == rep["hinges"]["clamped"] == 0
    assert rep["panels_vanished"] == 0
    assert json.loads((printable_bundle / "report.json").read_text())["printable"]["panels_vanished"] == 0


def test_plan_refuses_a_design_made_for_another_printer(printable_bundle, tmp_path, capsys):
    other = tmp_path / "other.yaml"
    text = PRINTER.read_text().replace("name: mip-sl-4k", "name: another-printer")
    other.write_text(text)
    job = tmp_path / "job"
    capsys.readouterr()
    assert main(["-q", "plan", str(printable_bundle), "--printer", str(other), "-o", str(job)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "designed for printer profile" in err[0] and "--force" in err[0]
    assert not job.exists()
    assert main(["-q", "plan", str(printable_bundle), "--printer", str(other), "-o", str(job), "--force"]) == 0


def test_a_geometric_design_says_it_was_not_checked_against_a_printer(tmp_path, capsys):
    out = tmp_path / "geo"
    assert main(["design", str(SADDLE), "-o", str(out), "--unit-mm", "40"]) == 0
    assert "not checked against a printer" in capsys.readouterr().out
    assert "printer" not in json.loads((out / "report.json").read_text())


def test_calibration_without_a_printer_is_a_usage_problem(tmp_path, capsys):
    cal = ROOT / "examples" / "calibration" / "example-calibration.yaml"
    assert main(["design", str(SADDLE), "-o", str(tmp_path / "d"), "--calibration", str(cal)]) == 1
    assert "give --printer too" in capsys.readouterr().err
    assert not (tmp_path / "d").exists()


def test_stages_without_a_printer_is_a_usage_problem(tmp_path, capsys):
    assert main(["design", str(SADDLE), "-o", str(tmp_path / "d"), "--stages"]) == 1
    assert "--stages designs the four stages for a printer: give --printer too" in capsys.readouterr().err
    assert not (tmp_path / "d").exists()


def test_stages_are_reported_and_printed(tmp_path, capsys):
    # the saddle at a 60 mm diagonal with 9 mm panels: 40 faces, a few seconds a stage
    out = tmp_path / "stages"
    args = [a if a != "49.79" else "31.45" for a in ARGS]
    assert main(["design", str(SADDLE), "-o", str(out), *args, "--stages"]) == 0
    printed = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("printable stage ")]
    stages = json.loads((out / "report.json").read_text())["printable"]["stages"]
    assert [s["name"] for s in stages] == ["before optimization (M1)", "shape optimization", "interior cuts",
                                           "interior and boundary cuts"]
    assert len(printed) == 4
    for line, s in zip(printed, stages):
        assert s["name"] in line
        if s["outcome"] == "printable":
            assert f"print {100 * s['predicted']['mean_rel']:.2f} / {100 * s['predicted']['max_rel']:.1f} %" in line
    # and the report page shows them, a row each
    page = tmp_path / "report.html"
    assert main(["-q", "report", str(out), "-o", str(page)]) == 0
    text = page.read_text()
    at = text.index("The four stages as printed")
    table = text[at:text.index("</table>", at)]
    assert table.count("<tr>") == 1 + len(stages)
    for s in stages:
        assert s["name"] in table


def test_several_panel_sizes_are_tried_and_the_nearest_print_kept(tmp_path):
    out = tmp_path / "search"
    args = [a if a != "9" else "12,9" for a in ARGS]
    assert main(["-q", "design", str(SADDLE), "-o", str(out), *args]) == 0
    pr = json.loads((out / "report.json").read_text())["printable"]
    tried = pr["panel_search"]
    assert [t["panel_edge_mm"] for t in tried] == [12.0, 9.0]
    done = [t for t in tried if t["outcome"] == "printable"]
    assert done, tried
    best = min(done, key=lambda t: (t["panels_vanished"], t["predicted_mean_rel"]))
    # the bundle is the design of the size kept
    assert pr["parameters"]["panel_edge_mm"] == best["panel_edge_mm"]


def test_a_calibration_that_reaches_small_folds_gets_small_folds(tmp_path):
    # the synthetic monotone fit folds 0 or 4.45-179 deg: the design uses folds the paper's fit (31.1 deg and up)
    # cannot make, and its own plan takes every one
    import math

    mono = ROOT / "examples" / "calibration" / "example-monotone-calibration.yaml"
    out = tmp_path / "mono"
    assert main(["-q", "design", str(SADDLE), "-o", str(out), *ARGS, "--calibration", str(mono)]) == 0
    pr = json.loads((out / "report.json").read_text())["printable"]
    assert pr["fold_min_rad"] < math.radians(31.0)
    assert pr["fold_min_rad"] >= pr["folds"]["alpha_min_rad"] * (1 - 1e-6)
    assert pr["folds"]["alpha_min_rad"] < math.radians(5.0)
    job = tmp_path / "job"
    assert main(["-q", "plan", str(out), "--printer", str(PRINTER), "--calibration", str(mono), "-o", str(job)]) == 0
    rep = json.loads((job / "report.json").read_text())
    assert rep["hinges"]["unreachable"] == []
    # the design's panel check and the plan's see the same panels (with this fit's wider gaps some vanish:
    # benchmarks/results_printable.md)
    assert rep["panels_vanished"] == pr["panels_vanished"]
