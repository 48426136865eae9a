"""The designer's control (paper 4.4): forbidden regions are honoured, hand-picked cuts applied, bad files refused."""

import numpy as np
import pytest

from design.constraints import CutConstraints, load_constraints, parse_constraints
from design.errors import DesignError
from design.kirigami import CutParameters, design_kirigami, parse_length
from design.mesh import Mesh
from design.metrics import flipped_faces, isometry_error
from design.topology import topology
from tests.conftest import dome_grid as dome

FAST = CutParameters(mode="hybrid", tolerance=1e-6, max_rounds=1, cuts_per_round=3)


def cut_edges(design):
    """Input edges opened in the design: pattern boundary edges whose input edge is interior."""
    src = design.vertex_source
    topo = topology(design.F, len(src))
    tin = topology(design.input.F, len(design.input.V))
    interior = set(map(tuple, tin.E[~tin.boundary_edge].tolist()))
    e = np.sort(src[topo.E[topo.boundary_edge]], axis=1)
    return np.array([x for x in e.tolist() if tuple(x) in interior]).reshape(-1, 2)


def test_forbidden_region_is_never_touched_by_a_cut():
    V, F = dome(11)
    mesh = Mesh(V, F)
    free = design_kirigami(mesh, cut=FAST)
    touched = np.unique(cut_edges(free))
    assert len(touched)  # without the constraint the solver cuts ...
    # ... so forbid the half of the dome where it cut first
    half = {"box": {"min": [-2, -2, -1], "max": [2, 0.05, 3]}} if (V[touched, 1] < 0).mean() >= 0.5 else \
           {"box": {"min": [-2, -0.05, -1], "max": [2, 2, 3]}}
    cons = parse_constraints({"forbidden": [half]}, V, F)
    d = design_kirigami(mesh, cut=FAST, constraints=cons)
    e = cut_edges(d)
    assert len(e)  # it still cuts, elsewhere
    assert not cons.forbidden[e.ravel()].any()
    for c in d.cuts:
        assert not cons.forbidden[c["vertices"]].any()
    assert isometry_error(d.X, d.P, d.F)[1] < 1e-3 and len(flipped_faces(d.P, d.F)) == 0


def test_hand_picked_cut_is_applied():
    V, F = dome(11)
    path = [5, 16, 27, 38]  # from the boundary row toward the centre, one grid column
    cons = parse_constraints({"cuts": [{"path": path}]}, V, F)
    d = design_kirigami(Mesh(V, F), cut=CutParameters(mode="none"), constraints=cons)
    assert d.cuts[0]["type"] == "manual" and d.cuts[0]["vertices"] == path
    opened = set(map(tuple, cut_edges(d).tolist()))
    assert {tuple(sorted(p)) for p in zip(path[:-1], path[1:])} <= opened
    assert len(d.vertex_source) == len(V) + 3
    assert isometry_error(d.X, d.P, d.F)[1] < 1e-3 and len(flipped_faces(d.P, d.F)) == 0


def test_selectors():
    V, F = dome(5)
    c = parse_constraints({"forbidden": [{"vertices": [0, 1]}, {"faces": [3]}],
                           "preferred": [{"sphere": {"center": [0, 0, 1.5], "radius": 0.2}, "weight": 4}],
                           "edge_weights": [{"box": {"min": [-2, -2, -1], "max": [0, 2, 3]}, "weight": 10}]}, V, F)
    assert c.forbidden[[0, 1, *F[3]]].all() and c.forbidden.sum() == len({0, 1, *F[3].tolist()})
    assert c.preference.max() == 4 and c.edge_weight.max() == 10
    assert isinstance(CutConstraints.none(3).forbidden, np.ndarray)


@pytest.mark.parametrize("data, message", [
    ({"forbidden": [{"vertices": [0, 999]}]}, "vertex 999 does not exist"),
    ({"forbidden": [{"sphere": {"center": [9, 9, 9], "radius": 0.1}}]}, "selects no vertex"),
    ({"forbiden": []}, "did you mean 'forbidden'"),
    ({"preferred": [{"box": {"min": [0, 0, 0], "max": [1, 1, 1]}, "wieght": 2}]}, "did you mean 'weight'"),
    ({"cuts": [{"path": [0, 10000]}]}, "vertex 10000 does not exist"),
    ({"forbidden": [{"vertices": [5]}], "cuts": [{"edges": [[5, 6]]}]}, "forbidden region"),
])
def test_bad_constraints_are_clear_errors(data, message):
    V, F = dome(5)
    with pytest.raises(DesignError, match=message):
        parse_constraints(data, V, F)


def test_constraints_file(tmp_path):
    V, F = dome(5)
    p = tmp_path / "c.yaml"
    p.write_text("forbidden:\n  - vertices: [1, 2]\ncuts:\n  - edges: [[5, 6], [6, 7]]\n")
    c = load_constraints(p, V, F)
    assert c.forbidden.sum() == 2 and c.manual_cuts[0].shape == (2, 2)
    with pytest.raises(DesignError, match="cannot read"):
        load_constraints(tmp_path / "missing.yaml", V, F)


def test_tolerance_parsing():
    assert parse_length("2%") == (None, 0.02)
    assert parse_length("0.5") == (0.5, None)
    for bad in ("x", "-1", "0%"):
        with pytest.raises(DesignError):
            parse_length(bad)
