"""The cut loop's candidate search (design.cut_search) on real meshes: which cuts a round is offered."""

import numpy as np
import pytest

import design.cut_search as CS
from design.cut_candidates import boundary_paths, path_to_source
from design.cut_round import CutState
from design.cut_search import CutKind, CutRecord, CutSearch, Routine
from design.cuts import open_edges, path_edges
from design.errors import DesignError
from design.constraints import CutConstraints
from design.intake import load_mesh
from design.kirigami import CutParameters
from design.mesh import Mesh
from design.topology import topology
from tests.conftest import DATA, dome_grid, figures, saddle_grid


def search_of(mesh, cut=CutParameters(), max_length=np.inf):
    return CutSearch(mesh, cut, CutConstraints.none(len(mesh.V)), max_length)


def uncut(V, F, **kw):
    return CutState(F=F, source=np.arange(len(V)), P=V[:, :2], X=V, metrics=figures(), max_error=1.0, **kw)


def test_slits_go_to_hyperbolic_picks_until_the_strikes_are_spent_then_the_boundary_cuts_there():
    """The real search on a face (mixed curvature): slits at hyperbolic picks, boundary cuts at elliptic ones;
    once ``slit_strikes`` mixed rounds were broken by slits, boundary cuts at the hyperbolic picks too, as the
    boundary-only baseline would cut them."""
    mesh, _ = load_mesh(DATA / "face_mask_mediapipe.obj")
    st = uncut(mesh.V, mesh.F)
    search = search_of(mesh, CutParameters(cuts_per_round=8, xi_rad=0.05, slit_strikes=2))
    before = search.candidates(st, Routine.B)
    assert {c.kind for c in before} == {CutKind.INTERIOR, CutKind.BOUNDARY}
    assert all((c.defect_rad > 0) == c.is_slit for c in before)
    search.slit_failures = 2
    after = search.candidates(st, Routine.B)
    assert after and all(c.kind is CutKind.BOUNDARY for c in after)
    assert {c.vertex for c in after if c.defect_rad > 0} == {c.vertex for c in before if c.is_slit}
    # by default there is no such limit: the same strikes leave the slits in
    unlimited = search_of(mesh, CutParameters(cuts_per_round=8, xi_rad=0.05))
    unlimited.slit_failures = 10
    assert [c.kind for c in unlimited.candidates(st, Routine.B)] == [c.kind for c in before]
    # a slit blamed for an overlap bans its vertices for slits only: the same pick comes back as a boundary cut
    banned = search_of(mesh, CutParameters(cuts_per_round=8, xi_rad=0.05))
    slit = next(c for c in before if c.is_slit)
    banned.ban([slit])
    again = {c.vertex: c.kind for c in banned.candidates(st, Routine.B)}
    assert again.get(slit.vertex) is CutKind.BOUNDARY
    assert banned.banned_slit[slit.input_path].all() and not banned.banned.any()
    # a design exact only through the flow is cut from the boundary wherever it is cut
    flowed = search_of(mesh, CutParameters(cuts_per_round=8, xi_rad=0.05)).candidates(uncut(mesh.V, mesh.F,
                                                                                          warm=False), Routine.B)
    assert flowed and all(c.kind is CutKind.BOUNDARY for c in flowed)


def test_boundary_cuts_run_to_the_input_boundary_clear_of_earlier_cuts():
    """A new boundary cut neither ends on an earlier cut's side (nor at its mouth) nor runs beside it: where two
    cuts meet, the slivers between them overlap."""
    n = 21
    V, F = dome_grid(n)
    row = n // 2
    cut_path = [row * n + i for i in range(0, 12)]          # from the left edge past the centre
    cm = open_edges(F, len(V), path_edges(cut_path))
    src = cm.parent
    Vc = V[src]
    st = CutState(F=cm.F, source=src, P=Vc[:, :2], X=Vc, metrics=figures(), max_error=1.0,
                  cuts=(CutRecord(CutKind.BOUNDARY, tuple(cut_path), 1.0),))
    cut = CutParameters(cuts_per_round=8, separation_rel=0.1, clearance_rel=0.06, xi_rad=0.0)
    search = search_of(Mesh(V, F), cut)
    cands = [c for c in search.candidates(st, Routine.B) if c.kind is CutKind.BOUNDARY]
    assert cands
    topo = topology(cm.F, len(src))
    side = topo.boundary_vertex & ~search.input_boundary[src]          # the earlier cut's sides
    clearance = cut.clearance_rel * search.diag
    for c in cands:
        assert search.input_boundary[c.input_path[0]]                   # ends on the input's own boundary
        d = np.linalg.norm(Vc[c.path][:, None] - Vc[side][None], axis=2).min()
        assert d >= clearance                                          # and never comes near the earlier cut
        assert np.array_equal(c.input_path, src[c.path])
    # not vacuous: the plain shortest paths from some of these vertices would have ended on the cut's side
    _, pred = boundary_paths(Vc, topo.E, topo.boundary_edge, topo.boundary_vertex,
                             np.flatnonzero(topo.boundary_vertex), np.ones(len(src), dtype=bool))
    ends = [path_to_source(c.vertex, pred)[0] for c in cands]
    assert any(side[e] for e in ends)


def test_the_candidate_search_measures_a_state_once(monkeypatch):
    """An undone round leaves the state as it was: the retries and the next round search it again without
    measuring its defects again; a new state is measured afresh. The cuts offered are those of a search that
    measures every time."""
    V, F = saddle_grid(13)
    mesh = Mesh(V, F)
    calls = []
    real = CS.integrated_defect
    monkeypatch.setattr(CS, "integrated_defect", lambda *a, **k: (calls.append(1), real(*a, **k))[1])

    def searches(forget: bool):
        search = search_of(mesh, CutParameters(xi_rad=0.0))
        st, other = uncut(V, F), uncut(V, F)
        out = []
        for state, routine, slits in ((st, Routine.A, True), (st, Routine.A, True), (st, Routine.B, False),
                                      (other, Routine.A, True)):
            if forget:  # a search that knows what this one has learnt, but has measured nothing
                fresh = search_of(mesh, CutParameters(xi_rad=0.0))
                fresh.banned[:], fresh.banned_slit[:] = search.banned, search.banned_slit
                search = fresh
            cands = search.candidates(state, routine, slits=slits)
            out.append([(c.vertex, c.kind, tuple(c.path)) for c in cands])
            if routine is Routine.A and cands:
                search.ban(cands[:1])  # as a failed round
        return out

    calls.clear()
    fresh = searches(forget=True)
    assert len(calls) == 8 and all(fresh)              # two disks' defects per search
    calls.clear()
    assert searches(forget=False) == fresh
    assert len(calls) == 4                             # once for st, once for the other state
    assert fresh[0][0][0] not in [c[0] for c in fresh[1]]  # the ban applied to the cached state too


def test_the_candidates_of_a_round_fit_the_cut_length_budget():
    """Cuts that would take the total past the budget are not offered, and not banned either; earlier cuts
    count against it."""
    V, F = dome_grid(15)
    mesh = Mesh(V, F)
    st = uncut(V, F)
    free = search_of(mesh, CutParameters(xi_rad=0.0)).candidates(st, Routine.B)
    lengths = sorted(c.length for c in free)
    assert len(lengths) >= 3
    budget = lengths[0] + lengths[1] + 1e-9
    capped = search_of(mesh, CutParameters(xi_rad=0.0), max_length=budget)
    got = capped.candidates(st, Routine.B)
    assert got and sum(c.length for c in got) <= budget < sum(c.length for c in free)
    assert not capped.banned.any()
    # an earlier cut longer than the budget leaves nothing to offer
    spent = uncut(V, F, cuts=(CutRecord(CutKind.BOUNDARY, (0, 1), budget),))
    assert capped.candidates(spent, Routine.B) == []
    with pytest.raises(DesignError, match="max_cut_length_rel must be positive"):
        CutParameters(max_cut_length_rel=0.0)


def test_a_candidate_is_a_read_only_value():
    V, F = saddle_grid(9)
    c = search_of(Mesh(V, F), CutParameters(xi_rad=0.0)).candidates(uncut(V, F), Routine.A)[0]
    with pytest.raises(ValueError):
        c.path[0] = 0
    assert c.record().as_dict() == dict(type="interior", vertices=c.input_path.tolist(), length=c.length)
