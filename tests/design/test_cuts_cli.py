"""`fab design --cuts ...`: the bundle carries the cuts and the stages; bad constraint files are exit 1."""

import json
import xml.etree.ElementTree as ET

import numpy as np

from design.obj import read_obj, write_obj
from fab.cli import main
from tests.conftest import DATA
from tests.conftest import dome_grid as dome


def test_hybrid_bundle_lists_cuts_and_stages(tmp_path, capsys):
    out, mesh = tmp_path / "b", tmp_path / "dome.obj"
    write_obj(mesh, *dome(11))
    rc = main(["-q", "design", str(mesh), "-o", str(out), "--samples", "2000", "--cuts", "hybrid",
               "--tolerance", "0.1%"])
    assert rc == 0
    rep = json.loads((out / "report.json").read_text())
    Vp, _ = read_obj(out / "pattern.obj")
    assert len(rep["vertex_source"]) == len(Vp) > 121
    assert [s["name"] for s in rep["stages"]] == ["before optimization (M1)", "shape optimization", "interior cuts",
                                                 "interior and boundary cuts"]
    assert rep["cuts"] and all(c["type"] in ("interior", "boundary") and len(c["vertices"]) >= 2 for c in rep["cuts"])
    Vi, _ = read_obj(out / "input.obj")
    for c in rep["cuts"]:
        v = np.asarray(c["vertices"])
        assert abs(np.linalg.norm(np.diff(Vi[v], axis=0), axis=1).sum() - c["length"]) < 1e-9
    f = rep["metrics"]["final"]
    assert f["iso_rel_max"] <= 1e-3 and f["flipped_faces"] == 0 and f["overlap_area"] == 0
    assert rep["stages"][-1]["hausdorff_mean"] < rep["stages"][1]["hausdorff_mean"]
    assert "stage interior and boundary cuts" in capsys.readouterr().out
    # pattern.svg draws each cut's sides: two pattern edges per input edge along it
    svg = ET.fromstring((out / "pattern.svg").read_text())
    cut = svg.find("{http://www.w3.org/2000/svg}g[@class='cut']")
    assert len(cut) == 2 * sum(len(c["vertices"]) - 1 for c in rep["cuts"])


def test_constraint_naming_a_missing_vertex_is_exit_1(tmp_path, capsys):
    c = tmp_path / "c.yaml"
    c.write_text("forbidden:\n  - vertices: [100000]\n")
    rc = main(["design", str(DATA / "cube_no_bottom.obj"), "-o", str(tmp_path / "b"), "--constraints", str(c),
               "--cuts", "hybrid"])
    assert rc == 1
    err = capsys.readouterr().err
    assert "vertex 100000 does not exist" in err and "Traceback" not in err


def test_bad_tolerance_is_exit_1(tmp_path, capsys):
    rc = main(["design", str(DATA / "cube_no_bottom.obj"), "-o", str(tmp_path / "b"), "--cuts", "hybrid",
               "--tolerance", "lots"])
    assert rc == 1 and "--tolerance" in capsys.readouterr().err


def test_bad_cut_length_budget_is_exit_1_and_writes_nothing(tmp_path, capsys):
    for bad in ("lots", "-5", "0%"):
        rc = main(["design", str(DATA / "cube_no_bottom.obj"), "-o", str(tmp_path / "b"), "--cuts", "hybrid",
                   "--max-cut-length", bad])
        err = capsys.readouterr().err
        assert rc == 1 and "--max-cut-length" in err and f"'{bad}'" in err and "Traceback" not in err
        assert not (tmp_path / "b").exists()


def test_cut_length_budget_bounds_the_total_cut_and_is_reported(tmp_path, capsys):
    """The dome takes more cut than the budget allows without one: with it, the total stays within it, and the
    report says which settings the cuts were made with."""
    mesh = tmp_path / "dome.obj"
    write_obj(mesh, *dome(11))
    free, capped = tmp_path / "free", tmp_path / "capped"
    args = ["-q", "design", str(mesh), "--samples", "2000", "--cuts", "hybrid", "--tolerance", "0.1%"]
    assert main(args + ["-o", str(free)]) == 0
    total = sum(c["length"] for c in json.loads((free / "report.json").read_text())["cuts"])
    rep0 = json.loads((free / "report.json").read_text())
    assert rep0["cut_parameters"]["mode"] == "hybrid" and rep0["cut_parameters"]["max_cut_length"] is None
    budget = 0.6 * total
    assert main(args + ["-o", str(capped), "--max-cut-length", f"{budget:.6f}"]) == 0
    rep = json.loads((capped / "report.json").read_text())
    length = sum(c["length"] for c in rep["cuts"])
    assert rep["cuts"] and length <= budget + 1e-9 < total
    assert rep["cut_parameters"]["max_cut_length"] == float(f"{budget:.6f}")
    f = rep["metrics"]["final"]
    assert f["iso_rel_max"] <= 1e-3 and f["flipped_faces"] == 0 and f["overlap_area"] == 0
