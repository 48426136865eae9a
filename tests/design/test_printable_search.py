"""design.printable_search and design.printable_stages on a small printable case: the saddle at a 60 mm diagonal,
whose 7 and 9 mm panels make coarse meshes of 64 and 40 faces (a few seconds each; at 7 mm routine A keeps
three slits, so the stages differ)."""

import numpy as np
import pytest

from design.closest_point import ClosestPoint
from design.hausdorff import hausdorff
from design.intake import load_mesh
from design.mesh import Mesh
from design.printable import PrintableParameters, design_printable
from design.printable_search import design_printable_search
from design.printable_stages import HYBRID, INTERIOR, M1, OPTIMIZED, STAGES, printable_stages
from tests.conftest import DATA
from tests.design.test_printable import paper_folds


@pytest.fixture(scope="module")
def saddle60():
    mesh, _ = load_mesh(DATA / "cut_torus_inner_saddle.obj")
    return Mesh(mesh.V * (60.0 / mesh.bbox_diagonal), mesh.F)


def _rows(design):
    return [{k: v for k, v in r.items() if k != "seconds"} for r in design.iterations["printable"]["panel_search"]]


def test_the_sizes_designed_side_by_side_are_the_sizes_designed_one_after_the_other(saddle60):
    folds = paper_folds()
    serial = design_printable_search(saddle60, 1.0, folds, (7.0, 9.0, 10.0), workers=1)
    forked = design_printable_search(saddle60, 1.0, folds, (7.0, 9.0, 10.0), workers=2)
    assert _rows(serial) == _rows(forked)
    rows = _rows(serial)
    # 10 mm panels make the 40-face mesh of 9 mm (the least the coarse mesh has): not designed twice
    assert rows[2] == {"panel_edge_mm": 10.0, "outcome": "the coarse mesh of 9 mm"}
    done = [r for r in rows if r["outcome"] == "printable"]
    assert len(done) == 2
    best = min(done, key=lambda r: (r["panels_vanished"], r["predicted_mean_rel"]))
    for d in (serial, forked):
        assert d.iterations["printable"]["parameters"]["panel_edge_mm"] == best["panel_edge_mm"]
        np.testing.assert_array_equal(d.P, serial.P)
    # the row's figure is the kept design's predicted print against the mesh given
    Xp, Fp = serial.shapes["predicted"]
    h = hausdorff(Xp, Fp, saddle60.V, saddle60.F, samples=20000, tree_b=ClosestPoint(saddle60.V, saddle60.F))
    assert h.mean_rel == pytest.approx(best["predicted_mean_rel"], rel=1e-12)


@pytest.fixture(scope="module")
def stages(saddle60):
    from design.kirigami import CutParameters

    folds = paper_folds()
    printable = PrintableParameters(panel_edge_mm=7.0)
    kept = design_printable(saddle60, 1.0, folds, printable=printable, cut=CutParameters())
    rows = printable_stages(saddle60, 1.0, folds, kept.parameters, printable, CutParameters(),
                            kept=(HYBRID, kept))
    return kept, {r["name"]: r for r in rows}, [r["name"] for r in rows]


def test_the_four_stages_come_in_the_papers_order_and_each_is_printable_or_says_why(stages):
    _, rows, names = stages
    assert names == list(STAGES)
    for r in rows.values():
        assert r["outcome"] == "printable" or "outside the printer's folds" in r["outcome"], r
        if r["outcome"] == "printable":
            # the predicted print of a printable design is the design itself, up to the quantized folds
            assert r["predicted"]["mean_rel"] <= 1.25 * r["printable"]["mean_rel"]
            assert r["panels_vanished"] == 0 or r["panels_vanished"] is None


def test_a_stage_is_its_own_pair_or_names_the_stage_it_repeats(stages, saddle60):
    kept, rows, _ = stages
    # the kept (hybrid) design stands for its stage, or the stage it repeats: its figures, not a second selection
    Xp, Fp = kept.shapes["predicted"]
    h = hausdorff(Xp, Fp, saddle60.V, saddle60.F, samples=20000, tree_b=ClosestPoint(saddle60.V, saddle60.F))
    # (design_printable keeps the cuts only where they bring the print nearer; else it is the uncut design)
    name = HYBRID if kept.cuts else OPTIMIZED
    own = rows[rows[name].get("same_as", name)]
    assert own["predicted"]["mean_rel"] == pytest.approx(h.mean_rel, rel=1e-12)
    assert own["folding_hinges"] == kept.iterations["printable"]["folding_hinges"]
    assert own["cuts"] == len(kept.cuts)
    opt = rows[OPTIMIZED]
    for name in (INTERIOR, HYBRID):
        r = rows[name]
        if "same_as" in r:
            assert STAGES.index(r["same_as"]) < STAGES.index(name)
            twin = rows[r["same_as"]]
            assert {k: v for k, v in r.items() if k not in ("name", "same_as", "cuts")} == \
                {k: v for k, v in twin.items() if k not in ("name", "same_as", "cuts")}
        else:
            assert r["cuts"] > rows[STAGES[STAGES.index(name) - 1]]["cuts"]
    # M(1)'s exact pair is not the optimum's unless design.optimize kept M(1)
    if "same_as" not in opt:
        assert rows[M1]["exact"] != opt["exact"]


def test_the_cuts_are_kept_only_where_the_print_with_them_is_nearer(stages, saddle60):
    kept, rows, _ = stages
    choice = kept.iterations["printable"]["cut_choice"]
    # routine A keeps three slits at 7 mm: both designs went through the hinge selection
    assert sorted(c["cuts"] > 0 for c in choice) == [False, True]
    best = min((c for c in choice if "outcome" not in c), key=lambda c: (c["panels_vanished"] or 0,
                                                                          c["predicted_mean_rel"]))
    assert len(kept.cuts) == best["cuts"]
    # the figures it chose by are those of the print, against the mesh given
    Xp, Fp = kept.shapes["predicted"]
    h = hausdorff(Xp, Fp, saddle60.V, saddle60.F, samples=20000, tree_b=ClosestPoint(saddle60.V, saddle60.F))
    assert h.mean_rel == pytest.approx(best["predicted_mean_rel"], rel=1e-12)
