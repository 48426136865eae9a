import json

import numpy as np

from design.bundle import read_obj
from fab.cli import main
from tests.conftest import DATA


def test_design_writes_a_consistent_bundle(tmp_path, capsys):
    out = tmp_path / "bundle"
    rc = main(["-q", "design", str(DATA / "cube_no_bottom.obj"), "-o", str(out), "--samples", "2000"])
    assert rc == 0
    for name in ("input.obj", "folded.obj", "pattern.obj", "hinges.csv", "report.json", "pattern.svg",
                 "preview.png"):
        assert (out / name).stat().st_size > 0, name
    Vf, Ff = read_obj(out / "folded.obj")
    Vp, Fp = read_obj(out / "pattern.obj")
    assert np.array_equal(Ff, Fp) and np.all(Vp[:, 2] == 0)
    rep = json.loads((out / "report.json").read_text())
    assert len(rep["vertex_source"]) == len(Vp)
    assert rep["metrics"]["final"]["iso_rel_max"] <= 1e-3
    rows = (out / "hinges.csv").read_text().splitlines()
    assert rows[0] == "v0,v1,angle_rad,length" and len(rows) - 1 == rep["hinges"]["count"]
    angles = np.array([float(r.split(",")[2]) for r in rows[1:]])
    fold = rep["hinges"]["fold"]
    assert fold["count"] == len(angles) and np.isclose(fold["abs_max_rad"], np.abs(angles).max())
    # the open cube's own hinges (each face split 2 x 2, 40 triangles): 56 interior edges, of them the 8 cube edges
    # in 2 segments each at 90 degrees, the other 40 flat
    dih = rep["hinges"]["input_dihedral"]
    assert dih["count"] == 56 and np.isclose(dih["abs_max_rad"], np.pi / 2) and dih["abs_median_rad"] < 1e-9
    assert np.isclose(dih["share_above_60deg"], 16 / 56)
    out_text = capsys.readouterr().out
    assert "final" in out_text and "|fold angle|" in out_text


def test_closed_mesh_is_one_line_error_exit_1_and_no_output(tmp_path, capsys):
    out = tmp_path / "bundle"
    rc = main(["design", str(DATA / "hemisphere_tiny_closed.obj"), "-o", str(out)])
    assert rc == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "closed" in err[0] and "Traceback" not in err[0]
    assert not out.exists() and list(tmp_path.iterdir()) == []
