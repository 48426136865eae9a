"""The cut loop on real small meshes: its rounds as the engine runs them (design.cut_round, design.rounds), the
overlap screen (design.resolve), blame, the final polish and the routines' order (design.kirigami)."""

from dataclasses import replace

import numpy as np
import pytest

import design.resolve as R
from design.cut_policy import CutProposal
from design.cut_round import CutRounds, CutState, culprits
from design.cut_search import CutCandidate, CutKind, CutRecord, Routine
from design.kirigami import CutLoop, CutParameters, design_kirigami
from design.mesh import Mesh
from design.metrics import flipped_faces, isometry_error
from design.optimize import DesignParameters, design_surface
from design.overlap import Overlap
from design.rounds import Reject, StopRules, run_rounds
from tests.conftest import figures, grid_mesh, saddle_grid


@pytest.fixture(scope="module")
def saddle13():
    V, F = saddle_grid(13)
    mesh = Mesh(V, F)
    return mesh, design_surface(mesh, DesignParameters())


def start_of(loop: CutLoop, base) -> CutState:
    m, e = loop.measure(base.P, base.X, base.F, np.arange(len(base.X)), loop.cut.round_samples)
    return CutState(F=base.F, source=np.arange(len(base.X)), P=base.P, X=base.X, metrics=m, max_error=e)


def rounds_of(loop: CutLoop, routine: Routine) -> CutRounds:
    return CutRounds(routine, loop.search, loop.resolver, loop.round_params, loop.cut, loop.eps, loop.record)


def slit(V, path):
    return CutCandidate(kind=CutKind.INTERIOR, path=np.array(path), input_path=np.array(path),
                        length=float(np.linalg.norm(np.diff(V[path], axis=0), axis=1).sum()))


def test_a_round_of_slits_on_a_saddle_is_kept_exact(saddle13):
    """The engine with the cut loop's client, nothing scripted: the saddle's first round of slits is kept, and
    the state it keeps is an exact, flip-free pair on the cut mesh, with its cuts recorded."""
    mesh, base = saddle13
    loop = CutLoop(mesh, DesignParameters(), CutParameters(), base=base)
    st = start_of(loop, base)
    out = run_rounds(st, rounds_of(loop, Routine.A), StopRules(max_rounds=1, max_failures=1))
    new = out.state
    assert out.tally.kept == 1 and new.cuts and all(c.kind is CutKind.INTERIOR for c in new.cuts)
    assert len(new.X) > len(st.X) and np.array_equal(new.source[:len(st.X)], st.source)
    assert isometry_error(new.X, new.P, new.F)[1] <= DesignParameters().isometry_accept_tol
    assert not len(flipped_faces(new.P, new.F)) and new.metrics.foldable(1e-3) and not new.metrics.overlaps
    assert new.metrics.hausdorff_mean <= st.metrics.hausdorff_mean
    kept = [r for r in loop.record.tries if r["accepted"]]
    assert len(kept) == 1 and kept[0]["routine"] == "A" and kept[0]["solve"]["method"] != "screened"


def test_a_round_whose_weak_pattern_overlaps_is_undone_before_its_exactification(monkeypatch, saddle13):
    """The overlap screen: a warm round whose inner-loop pattern overlaps is undone without the exactification
    (the costliest step), blames its cuts by those faces, and does not count as a round that could not be made
    exact; with the screen off the same round is exactified."""
    mesh, base = saddle13
    V = mesh.V
    c = 6 * 13 + 6
    cut = slit(V, [c - 2, c - 1, c, c + 1, c + 2])
    fake = Overlap(pairs=np.array([[0, 1], [2, 3]]), areas=np.array([1e-3, 1e-3]), total_area=1.0)
    calls, loops = [], []
    real_exactify, real_inner = R.exactify, R.inner_loop
    monkeypatch.setattr(R, "exactify", lambda *a, **k: (calls.append(1), real_exactify(*a, **k))[1])
    monkeypatch.setattr(R, "pattern_overlaps", lambda P, F_: fake)

    def inner(*a, **k):
        out = real_inner(*a, **k)
        loops.append((k.get("stop") is not None, out[3]))
        return out

    monkeypatch.setattr(R, "inner_loop", inner)
    for screen in (True, False):
        calls.clear()
        loops.clear()
        loop = CutLoop(mesh, DesignParameters(), CutParameters(screen_overlaps=screen), base=base)
        st = CutState(F=base.F, source=np.arange(len(V)), P=base.P, X=base.X, metrics=base.figures["final"],
                      max_error=1.0)
        out = rounds_of(loop, Routine.A).attempt(st, CutProposal(Routine.A, (cut,)))
        trial = out.trial
        if screen:
            assert not out.kept and out.screened and not out.unexact and not calls
            assert "weak-form pattern overlaps (2 face pairs)" in out.why and loop.record.screened_rounds == 1
            assert trial.screened and np.array_equal(trial.metrics.overlap_pairs, [[0, 1], [2, 3]])
            assert len(trial.F) == len(base.F) and np.isfinite(trial.metrics.hausdorff_mean)
            assert out.blamed == (0,)
            # the inner loop stopped at the first pattern whose overlap did not shrink: the second round's
            assert loops == [(True, 3)]
        else:
            assert calls == [1] and not trial.screened and loop.record.screened_rounds == 0
            assert out.exact and trial.solve["method"] != "screened"
            assert loops == [(False, loops[0][1])]


@pytest.mark.parametrize("counts, stops_at, screened", [
    ([40, 40], 3, True),          # the overlap did not shrink: screened at the second round
    ([40, 60], 3, True),
    ([40, 30, 30], 4, True),      # shrank once, then not
    ([40, 30, 20, 10], 5, True),  # shrank all the way, still overlapping at the end: screened at the end
    ([5, 0, 0, 0], 5, False),     # shrank to nothing: the round goes on to its exactification
])
def test_a_screened_round_ends_where_its_overlap_stops_shrinking(monkeypatch, counts, stops_at, screened):
    V, F = saddle_grid(9)
    mesh = Mesh(V, F)
    base = design_surface(mesh, DesignParameters())
    c = 4 * 9 + 4
    seq = list(counts)

    def fake(P, F_):
        k = seq.pop(0) if seq else 0
        return Overlap(pairs=np.tile([0, 1], (k, 1)), areas=np.full(k, 1e-3), total_area=1.0)

    loops = []
    real_inner = R.inner_loop

    def inner(*a, **k):
        out = real_inner(*a, **k)
        loops.append(out[3])
        return out

    def exactify(*a, **k):
        raise ValueError("exactified")

    monkeypatch.setattr(R, "pattern_overlaps", fake)
    monkeypatch.setattr(R, "inner_loop", inner)
    monkeypatch.setattr(R, "exactify", exactify)
    params = replace(DesignParameters(), stop_rel_drop=-1.0)  # no stop by the energies: 5 rounds
    loop = CutLoop(mesh, params, CutParameters(round_inner_iterations=5), base=base)
    st = CutState(F=base.F, source=np.arange(len(V)), P=base.P, X=base.X, metrics=base.figures["final"],
                  max_error=1.0)
    out = rounds_of(loop, Routine.A).attempt(st, CutProposal(Routine.A, (slit(V, [c - 1, c, c + 1]),)))
    assert not out.kept and loops == [stops_at]
    if screened:
        assert out.screened and f"({counts[stops_at - 2]} face pairs)" in out.why
    else:
        assert out.trial is None and out.reasons == (Reject.SOLVER_FAILED,) and "exactified" in out.why


def test_overlap_is_blamed_on_the_cut_nearest_to_it():
    """Of a round's cuts, only the one beside the overlapping faces is blamed; the far one may be tried again."""
    V, F = grid_mesh(21, 21, size=2.0)
    near = slit(V, [22, 23, 24])                 # a path by the corner at (0, 0)
    far = slit(V, [22 * 18, 22 * 18 + 1])        # one near the far corner
    centres = V[F].mean(axis=1)
    beside = np.flatnonzero(np.linalg.norm(centres - V[23], axis=1) < 0.15)
    pairs = np.column_stack([beside[:-1], beside[1:]])
    st = CutState(F=F, source=np.arange(len(V)), P=V[:, :2], X=V, metrics=figures(overlapping_face_pairs=pairs),
                  max_error=0.0)
    assert culprits(V, st, [near, far]) == (0,)
    # no overlap reported at all (a failure of another kind): every cut of the round is to blame
    assert culprits(V, replace(st, metrics=figures()), [near, far]) == (0, 1)


def test_the_final_cut_design_is_polished_toward_exact_isometry():
    """Cut rounds stop their finisher at round_isometry_tol; the design kept is polished with the full tolerance,
    and its figures are those of the polished pair."""
    V, F = saddle_grid(9)
    mesh = Mesh(V, F)
    base = design_surface(mesh, DesignParameters())
    rng = np.random.default_rng(0)
    h = np.median(np.linalg.norm(V[F[:, 0]] - V[F[:, 1]], axis=1))
    P = base.P + rng.normal(scale=2e-4 * h, size=base.P.shape)   # a round's pair: within 1e-3, not exact
    loop = CutLoop(mesh, DesignParameters(), CutParameters(), base=base)
    m0, e0 = loop.measure(P, base.X, base.F, np.arange(len(V)), 2000)
    assert 1e-5 < m0.iso_rel_max <= 1e-3
    st = CutState(F=base.F, source=np.arange(len(V)), P=P, X=base.X, metrics=m0, max_error=e0,
                  cuts=(CutRecord(CutKind.MANUAL, (0, 1), 0.1),))
    polished, m, _ = loop.polish_and_measure(st)
    assert m.iso_rel_max < 1e-8 and isometry_error(polished.X, polished.P, polished.F)[1] < 1e-8
    assert m.flipped_faces == 0 and m.overlap_area == 0 and polished.metrics is m
    assert np.abs(polished.P - P).max() < 0.05 * h          # polished where it was, not moved elsewhere
    assert loop.timings["polish_s"] > 0


@pytest.mark.parametrize("b_cuts, after_b, order", [
    (True, True, ["A", "B", "A"]),     # B cut: A once more
    (False, True, ["A", "B"]),         # B cut nothing: nothing changed for A
    (True, False, ["A", "B"]),         # switched off
])
def test_hybrid_runs_routine_a_again_after_b_has_cut(monkeypatch, saddle13, b_cuts, after_b, order):
    mesh, base = saddle13
    calls = []

    def routine(self, st, which):
        calls.append(which.value)
        if which is Routine.B and b_cuts:
            return replace(st, cuts=st.cuts + (CutRecord(CutKind.BOUNDARY, (0, 1), 0.1),))
        return st

    monkeypatch.setattr(CutLoop, "routine", routine)
    monkeypatch.setattr(CutLoop, "polish_and_measure", lambda self, st: (st, st.metrics, st.max_error))
    d = design_kirigami(mesh, DesignParameters(), CutParameters(slits_after_b=after_b), base=base)
    assert calls == order
    assert d.cut_parameters["slits_after_b"] is after_b
    assert [s["name"] for s in d.stages][-1] == "interior and boundary cuts"
    assert d.figures["final"].max_vertex_error is not None and "max_vertex_error" in d.metrics["final"]


def test_the_budget_is_the_designers_length_relative_to_the_diagonal(saddle13):
    mesh, base = saddle13
    loop = CutLoop(mesh, DesignParameters(), CutParameters(max_cut_length_rel=0.5), base=base)
    assert loop.search.max_length == pytest.approx(0.5 * mesh.bbox_diagonal)
    assert CutLoop(mesh, DesignParameters(), CutParameters(max_cut_length=2.0)).search.max_length == 2.0
    assert CutLoop(mesh, DesignParameters(), CutParameters()).search.max_length == np.inf
    # the rounds' parameters: a short inner loop, the round's Hausdorff sample and finisher tolerance
    rp = loop.round_params
    assert (rp.max_inner_iterations, rp.hausdorff_samples, rp.isometry_tol) == (5, 5000, 5e-4)
    assert rp.isometry_accept_tol == DesignParameters().isometry_accept_tol
