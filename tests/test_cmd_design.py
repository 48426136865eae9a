import json

import numpy as np

from design.obj import read_obj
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


def _force_the_flat_sheet(monkeypatch):
    """Every finisher of the exactification gets nowhere, and the isometric flow cannot leave the flat pattern:
    the fallback chain ends in the flat sheet, as it did on a highly curved 110k-face bust (issue 23)."""
    import design.exactify as EX
    import design.isometric_fold as IF
    from design.developable import ProjectionResult
    from design.joint_isometry import JointResult
    from design.metrics import isometry_error

    class Still:  # the continuation's folds do not move
        def __init__(self, *args, **kwargs):
            pass

        def run(self, X, *args, **kwargs):
            return X, 0

    real_fold = IF.isometric_fold
    monkeypatch.setattr(EX, "Folder", Still)
    monkeypatch.setattr(EX, "project_developable", lambda X, F, **k: ProjectionResult(
        X=X.copy(), iterations=0, max_defect_rad=1.0, initial_max_defect_rad=1.0, converged=False))
    monkeypatch.setattr(EX, "joint_isometry", lambda X, P, F, **k: JointResult(
        X=X, P=P, iterations=0, max_rel_error=isometry_error(X, P, F)[1], converged=False))
    monkeypatch.setattr(EX, "isometric_fold", lambda X, P, F, **k: real_fold(X, P, F, **dict(k, max_iterations=0)))
    monkeypatch.setattr(IF, "isometric_fold", lambda X, P, F, **k: real_fold(
        X, P, F, **dict(k, max_iterations=0 if k.get("max_iterations") == 25 else k.get("max_iterations", 200))))
    monkeypatch.setenv("FAB_SERIAL", "1")


def test_a_design_that_collapsed_to_the_flat_sheet_is_an_error_unless_accepted(tmp_path, capsys, monkeypatch):
    from design.obj import write_obj
    from design.flatness import flatness
    from tests.conftest import dome_grid

    V, F = dome_grid(9)
    mesh = tmp_path / "dome.obj"
    write_obj(mesh, V, F)
    _force_the_flat_sheet(monkeypatch)
    out = tmp_path / "bundle"
    rc = main(["design", str(mesh), "-o", str(out), "--samples", "500"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 1 and not out.exists()
    assert "failed to fold" in err[-1] and "--cuts hybrid" in err[-1] and "--accept-flat" in err[-1]
    assert str(mesh) in err[-1] and "Traceback" not in "\n".join(err)
    # accepted: the bundle is written, with a warning, and it is the flat sheet indeed
    rc = main(["design", str(mesh), "-o", str(out), "--samples", "500", "--accept-flat"])
    assert rc == 0
    assert "failed to fold" in capsys.readouterr().err
    X, _ = read_obj(out / "folded.obj")
    assert flatness(X, V, np.zeros(1)).collapsed
    rep = json.loads((out / "report.json").read_text())
    assert rep["iterations"]["exact_final"]["method"] == "isometric flow from the flat pattern"


def test_a_design_that_folds_passes_the_flat_check(tmp_path):
    from design.obj import write_obj
    from tests.conftest import dome_grid

    V, F = dome_grid(9)
    mesh = tmp_path / "dome.obj"
    write_obj(mesh, V, F)
    assert main(["-q", "design", str(mesh), "-o", str(tmp_path / "b"), "--samples", "500"]) == 0
