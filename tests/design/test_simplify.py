"""design.simplify and `fab design --max-faces`: the budget is met, the surface stays designable, the cost is
measured against the user's mesh, and ids that no longer exist are refused."""

import json

import numpy as np
import pytest

from design.obj import read_obj
from design.errors import DesignError
from design.hausdorff import hausdorff
from design.intake import load_mesh
from design.simplify import simplify
from design.topology import boundary_loops, topology
from fab.cli import main
from tests.conftest import DATA

CAP = DATA / "cut_sphere_cap.obj"


def test_simplified_cap_meets_the_budget_and_stays_one_open_manifold():
    mesh, _ = load_mesh(CAP)
    out, rep = simplify(mesh, 400, samples=4000)
    assert len(out.F) <= 400 and rep.faces == len(out.F) and rep.from_faces == len(mesh.F) == 1280
    assert len(boundary_loops(out.F, len(out.V))) == 1
    assert topology(out.F, len(out.V)).max_faces_per_edge == 2
    # a cap of half-angle 60 degrees keeps its shape: every vertex of the result lies near the original surface
    h = hausdorff(out.V, out.F, mesh.V, mesh.F, samples=4000)
    assert h.mean_rel < 0.005 and h.max_rel < 0.05  # the max is at the boundary, which collapses pull in
    assert rep.hausdorff["hausdorff_mean_rel"] == pytest.approx(h.mean_rel, rel=0.3)
    # Euler characteristic of a disk
    assert len(out.V) - len(topology(out.F, len(out.V)).E) + len(out.F) == 1


def test_a_budget_too_small_for_a_surface_is_refused():
    mesh, _ = load_mesh(CAP)
    with pytest.raises(DesignError, match="--max-faces"):
        simplify(mesh, 3)


def test_design_with_max_faces_measures_against_the_input(tmp_path, capsys):
    out = tmp_path / "b"
    rc = main(["-q", "design", str(CAP), "-o", str(out), "--max-faces", "500", "--samples", "3000"])
    assert rc == 0
    printed = capsys.readouterr().out
    assert "final, against the 1280-face mesh given" in printed
    Vi, Fi = read_obj(out / "input.obj")
    Vp, Fp = read_obj(out / "pattern.obj")
    assert len(Fi) <= 500 and np.array_equal(Fi, Fp)
    rep = json.loads((out / "report.json").read_text())
    simp = rep["input"]["simplified"]
    assert simp["from_faces"] == 1280 and simp["faces"] == len(Fi)
    assert rep["input"]["faces"] == len(Fi) and max(rep["vertex_source"]) < len(Vi)
    assert rep["metrics"]["final"]["iso_rel_max"] <= 1e-3
    vs = simp["metrics_vs_input"]
    assert set(vs) == {"M1", "final"}
    # triangle inequality: folded -> input is at most folded -> simplified plus the simplification's own max
    fin = rep["metrics"]["final"]
    assert vs["final"]["mean_a_to_b"] <= fin["mean_a_to_b"] + simp["hausdorff"]["max_a_to_b"] + 1e-12
    # and the figures are against the original mesh, not the simplified one
    orig, _ = load_mesh(CAP)
    Vf, Ff = read_obj(out / "folded.obj")
    assert vs["final"]["diagonal"] == pytest.approx(orig.bbox_diagonal)
    assert vs["final"]["hausdorff_max"] == pytest.approx(
        hausdorff(Vf, Ff, orig.V, orig.F, samples=3000).max, rel=1e-9)


def test_a_mesh_within_the_budget_is_not_touched(tmp_path):
    out = tmp_path / "b"
    assert main(["-q", "design", str(DATA / "cube_no_bottom.obj"), "-o", str(out), "--samples", "1000",
                 "--max-faces", "40"]) == 0
    rep = json.loads((out / "report.json").read_text())
    assert rep["input"]["simplified"] is None and rep["input"]["faces"] == 40


def test_vertex_ids_in_constraints_are_refused_on_a_simplified_mesh(tmp_path, capsys):
    cons = tmp_path / "c.yaml"
    cons.write_text("forbidden:\n  - vertices: [1, 2, 3]\n")
    out = tmp_path / "b"
    rc = main(["-q", "design", str(CAP), "-o", str(out), "--max-faces", "500", "--constraints", str(cons)])
    assert rc == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "vertices" in err[0] and "--max-faces 500" in err[0] and str(cons) in err[0]
    assert not out.exists()


def test_a_negative_budget_is_a_one_line_error(tmp_path, capsys):
    rc = main(["design", str(CAP), "-o", str(tmp_path / "b"), "--max-faces", "-1"])
    assert rc == 1
    assert "--max-faces" in capsys.readouterr().err
