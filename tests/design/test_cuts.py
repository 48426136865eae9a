"""Opening edges keeps a valid two-manifold with boundary; candidates follow the paper's rules (4.1, 4.2)."""

from dataclasses import replace

import numpy as np
import pytest

from design.cut_candidates import boundary_paths, integrated_defect, interior_cut, neighbours, path_to_source
from design.cuts import hole_loops, open_edges, path_edges
from design.developable import AngleSumConstraints
from design.errors import DesignError
from design.topology import boundary_loops, face_components, topology, vertex_fans
from tests.conftest import DATA, grid_mesh


def saddle(n=9):
    V, F = grid_mesh(n, n, size=2.0)
    V = V - [1.0, 1.0, 0.0]
    V[:, 2] = 0.4 * (V[:, 0] ** 2 - V[:, 1] ** 2)
    return V, F


def dome(n=9):
    V, F = grid_mesh(n, n, size=2.0)
    V = V - [1.0, 1.0, 0.0]
    V[:, 2] = np.sqrt(2.25 - (V[:, :2] ** 2).sum(1))
    return V, F


def test_interior_slit_duplicates_the_middle_vertex_and_makes_one_hole():
    V, F = grid_mesh(7, 7)
    c = 3 * 7 + 3  # the centre vertex
    cm = open_edges(F, len(V), path_edges([c - 1, c, c + 1]))
    assert cm.n_vertices == len(V) + 1
    assert cm.parent[-1] == c
    assert (vertex_fans(cm.F, cm.n_vertices) == 1).all()
    assert face_components(cm.F, cm.n_vertices)[0] == 1
    loops = boundary_loops(cm.F, cm.n_vertices)
    assert sorted(len(l) for l in loops) == [4, 24]
    outer = topology(F, len(V)).boundary_vertex[cm.parent]
    holes = hole_loops(cm.F, cm.n_vertices, outer)
    assert [sorted(cm.parent[h].tolist()) for h in holes] == [sorted([c - 1, c, c, c + 1])]


def test_a_flat_slit_closes_and_a_lifted_one_does_not():
    """The holonomy rows of a hole: zero for a slit in a flat sheet (it lies flat as it is), nonzero once the
    sheet around it is curved, and their Jacobian matches finite differences."""
    V, F = grid_mesh(9, 9)
    c = 4 * 9 + 4
    cm = open_edges(F, len(V), path_edges([c - 2, c - 1, c, c + 1, c + 2]))
    outer = topology(F, len(V)).boundary_vertex[cm.parent]
    holes = hole_loops(cm.F, cm.n_vertices, outer)
    X = V[cm.parent]
    cons = AngleSumConstraints(cm.F, cm.n_vertices, holes=holes, X0=X)
    assert np.abs(cons.values(X)).max() < 1e-12
    Y = X.copy()
    r2 = ((Y[:, :2] - Y[c, :2]) ** 2).sum(1)
    Y[:, 2] = 0.3 * (Y[:, 0] - Y[c, 0]) ** 2 - 0.3 * (Y[:, 1] - Y[c, 1]) ** 2 + 0.01 * r2  # a saddle
    v, J = cons.jacobian(Y)
    assert np.abs(v[-3:]).max() > 1e-3
    d = 1e-7 * np.random.default_rng(0).standard_normal(Y.shape)
    fd = (cons.values(Y + d) - cons.values(Y - d)) / 2
    assert np.abs(fd - J @ d.ravel()).max() < 1e-12


def test_boundary_cut_splits_every_vertex_but_the_tip():
    V, F = grid_mesh(7, 7)
    path = [3, 10, 17, 24]  # from the bottom edge up to the centre
    cm = open_edges(F, len(V), path_edges(path))
    assert cm.n_vertices == len(V) + 3
    assert sorted(cm.parent[len(V):].tolist()) == [3, 10, 17]
    assert (vertex_fans(cm.F, cm.n_vertices) == 1).all()
    assert len(boundary_loops(cm.F, cm.n_vertices)) == 1


def test_bad_cuts_are_refused():
    V, F = grid_mesh(5, 5)
    with pytest.raises(DesignError, match="not an edge"):
        open_edges(F, len(V), [[0, 12]])
    with pytest.raises(DesignError, match="already on the boundary"):
        open_edges(F, len(V), [[0, 1]])
    with pytest.raises(DesignError, match="separate pieces"):
        open_edges(F, len(V), path_edges([2, 7, 12, 17, 22]))  # bottom to top: two halves


def test_interior_cut_is_straight_and_avoids_the_boundary():
    V, F = saddle()
    topo = topology(F, len(V))
    adj = neighbours(topo.E, len(V))
    c = 4 * 9 + 4
    path = interior_cut(c, V, adj, ~topo.boundary_vertex, half_length=0.6)
    assert path is not None and c in path[1:-1]
    assert not topo.boundary_vertex[path].any()
    a, b = V[path[0]] - V[c], V[path[-1]] - V[c]
    assert np.dot(a, b) < 0  # the two halves leave in opposite directions


def test_boundary_path_is_the_shortest_to_the_boundary():
    V, F = dome()
    topo = topology(F, len(V))
    src = np.flatnonzero(topo.boundary_vertex)
    dist, pred = boundary_paths(V, topo.E, topo.boundary_edge, topo.boundary_vertex, src, ~topo.boundary_vertex)
    c = 4 * 9 + 4
    path = path_to_source(c, pred)
    assert topo.boundary_vertex[path[0]] and path[-1] == c
    assert not topo.boundary_vertex[path[1:]].any()
    assert len(path) == 5  # four edges from the centre of a 9 x 9 grid


def test_integrated_defect_sign_follows_curvature():
    for mesh, sign in ((dome(), -1), (saddle(), +1)):
        V, F = mesh
        inner = ~topology(F, len(V)).boundary_vertex
        d = integrated_defect(V, F, inner, 0.8) - 2 * np.pi
        assert np.sign(d[4 * 9 + 4]) == sign


def test_overlap_is_blamed_on_the_cut_nearest_to_it():
    """Of a round's cuts, only the one beside the overlapping faces is banned; the far one may be tried again."""
    from design.kirigami import CutParameters, KirigamiSolver, _State
    from design.mesh import Mesh
    from design.optimize import DesignParameters

    V, F = grid_mesh(21, 21, size=2.0)
    solver = KirigamiSolver(Mesh(V, F), DesignParameters(), CutParameters())
    near = np.array([22, 23, 24])          # a path by the corner at (0, 0)
    far = np.array([22 * 18, 22 * 18 + 1])  # one near the far corner
    centres = V[F].mean(axis=1)
    beside = np.flatnonzero(np.linalg.norm(centres - V[23], axis=1) < 0.15)
    pairs = np.column_stack([beside[:-1], beside[1:]])
    state = _State(F=F, source=np.arange(len(V)), P=V[:, :2], X=V, metrics={"overlapping_face_pairs": pairs.tolist()},
                   max_error=0.0)
    cands = [dict(input_path=near), dict(input_path=far)]
    assert solver.culprits(state, cands) == [0]
    # no overlap reported at all (a failure of another kind): every cut of the round is to blame
    state.metrics["overlapping_face_pairs"] = []
    assert solver.culprits(state, cands) == [0, 1]


def test_a_round_with_one_bad_cut_keeps_the_others():
    """A round undone for one cut's overlap is tried again at once without it; the bad cut is banned."""
    from design.kirigami import CutParameters, KirigamiSolver, _State
    from design.mesh import Mesh
    from design.optimize import DesignParameters

    V, F = grid_mesh(21, 21, size=2.0)
    centres = V[F].mean(axis=1)
    paths = {"good": np.array([22, 23]), "bad": np.array([22 * 18, 22 * 18 + 1])}
    near_bad = np.flatnonzero(np.linalg.norm(centres - V[22 * 18], axis=1) < 0.1)

    class Scripted(KirigamiSolver):
        tried = []

        def candidates(self, st, routine, slits=True):
            names = [k for k in ("good", "bad") if not self.banned_slit[paths[k]].any()]
            return [dict(name=k, path=paths[k], type="interior", length=0.1) for k in names]

        def apply(self, st, cands):
            names = [c["name"] for c in cands]
            self.tried.append(names)
            pairs = np.column_stack([near_bad[:-1], near_bad[1:]]) if "bad" in names else np.zeros((0, 2))
            new = _State(F=st.F, source=st.source, P=st.P, X=st.X, max_error=st.max_error / 2,
                         metrics=dict(st.metrics, overlapping_face_pairs=pairs.tolist()), cuts=st.cuts + names)
            return (None, "pattern overlaps", new) if len(pairs) else (new, "", new)

    # one failure allowed: without the immediate retry the routine would stop with no cut at all
    solver = Scripted(Mesh(V, F), DesignParameters(), CutParameters(max_rounds=1, max_failures=1))
    solver.t0 = 0.0
    st = _State(F=F, source=np.arange(len(V)), P=V[:, :2], X=V, max_error=1.0,
                metrics={"hausdorff_mean": 1.0, "iso_rel_max": 0.0, "flipped_faces": 0})
    out = solver.routine(st, "A")
    assert solver.tried == [["good", "bad"], ["good"]]
    assert out.cuts == ["good"]
    # a slit's vertices are banned for slits only: a boundary cut may still come there
    assert solver.banned_slit[paths["bad"]].all() and not solver.banned_slit[paths["good"]].any()
    assert not solver.banned.any()
    assert [r["accepted"] for r in solver.log] == [False, True]


def _scripted_solver(V, F, outcome, **cut_kw):
    """A KirigamiSolver whose rounds are decided by ``outcome(names) -> (kept, flowed)``, recording what it tried."""
    from design.kirigami import CutParameters, KirigamiSolver, _State
    from design.mesh import Mesh
    from design.optimize import DesignParameters

    class Scripted(KirigamiSolver):
        def candidates(self, st, routine, slits=True):
            self.rounds += 1
            return [dict(name=f"{t}{self.rounds}", path=np.array([22 + k, 23 + k]), type=t, length=0.1)
                    for k, t in enumerate(self.kinds)]

        def apply(self, st, cands):
            names = [c["name"] for c in cands]
            self.tried.append(names)
            kept, flowed = outcome(names)
            new = _State(F=st.F, source=st.source, P=st.P, X=st.X, max_error=st.max_error / 2, warm=not flowed,
                         metrics=dict(st.metrics, overlapping_face_pairs=[]), cuts=st.cuts + names)
            return (new, "", new) if kept else (None, "pattern overlaps", new)

    solver = Scripted(Mesh(V, F), DesignParameters(), CutParameters(**cut_kw))
    solver.t0, solver.rounds, solver.tried = 0.0, 0, []
    return solver


def test_a_failed_mixed_round_is_tried_again_with_its_boundary_cuts_alone():
    from design.kirigami import _State

    V, F = grid_mesh(21, 21, size=2.0)
    # anything with an interior cut ends in the flow and overlaps; boundary cuts alone are kept
    solver = _scripted_solver(V, F, lambda names: (all(n.startswith("boundary") for n in names),
                                                   any(n.startswith("interior") for n in names)),
                              max_rounds=1, max_failures=1)
    solver.kinds = ["boundary", "interior", "boundary"]
    st = _State(F=F, source=np.arange(len(V)), P=V[:, :2], X=V, max_error=1.0,
                metrics={"hausdorff_mean": 1.0, "iso_rel_max": 0.0, "flipped_faces": 0})
    out = solver.routine(st, "B")
    assert solver.tried == [["boundary1", "interior1", "boundary1"], ["boundary1", "boundary1"]]
    assert out.cuts == ["boundary1", "boundary1"]


def test_a_routine_stops_after_max_failures_rejected_rounds_in_a_row():
    """A kept round starts the count of rejected rounds again: kept only in rounds 2, 4 and 6, a routine allowed
    2 failures goes on through round 8 (rejected with 7), where counting every rejection would stop at round 3."""
    from design.kirigami import _State

    V, F = grid_mesh(21, 21, size=2.0)
    kept_rounds = {2, 4, 6}
    solver = _scripted_solver(V, F, lambda names: (int(names[0][len("boundary"):]) in kept_rounds, False),
                              max_rounds=8, max_failures=2)
    solver.kinds = ["boundary"]
    st = _State(F=F, source=np.arange(len(V)), P=V[:, :2], X=V, max_error=1.0,
                metrics={"hausdorff_mean": 1.0, "iso_rel_max": 0.0, "flipped_faces": 0})
    out = solver.routine(st, "boundary")
    assert solver.rounds == 8 and out.cuts == ["boundary2", "boundary4", "boundary6"]
    assert [r["accepted"] for r in solver.log][-2:] == [False, False]


def test_routine_a_stops_when_interior_cuts_cannot_avoid_the_flow():
    from design.kirigami import _State

    V, F = grid_mesh(21, 21, size=2.0)
    for start_warm, rounds in ((False, 1), (True, 3)):
        solver = _scripted_solver(V, F, lambda names: (False, True), max_rounds=4, max_failures=3)
        solver.kinds = ["interior", "interior"]
        st = _State(F=F, source=np.arange(len(V)), P=V[:, :2], X=V, max_error=1.0, warm=start_warm,
                    metrics={"hausdorff_mean": 1.0, "iso_rel_max": 0.0, "flipped_faces": 0})
        out = solver.routine(st, "A")
        # from a design that only the isometric flow made exact, one failed round (and its retry) ends routine
        # A; from an exact design, it uses its whole failure budget
        assert solver.rounds == rounds and out.cuts == []
        assert solver.banned_slit.any() == start_warm  # stopping bans nothing
        assert not solver.banned.any()  # and a failed slit never bans a boundary cut: B may cut there


def test_after_two_mixed_rounds_broken_by_slits_routine_b_cuts_hyperbolic_regions_from_the_boundary():
    from design.intake import load_mesh
    from design.kirigami import CutParameters, KirigamiSolver, _State
    from design.optimize import DesignParameters

    V, F = grid_mesh(21, 21, size=2.0)
    # every mixed round fails unexact and its boundary-only retry is kept: each counts as a strike
    solver = _scripted_solver(V, F, lambda names: (all(n.startswith("boundary") for n in names),
                                                   any(n.startswith("interior") for n in names)),
                              max_rounds=2, max_failures=2, slit_strikes=2)
    solver.kinds = ["boundary", "interior"]
    st = _State(F=F, source=np.arange(len(V)), P=V[:, :2], X=V, max_error=1.0,
                metrics={"hausdorff_mean": 1.0, "iso_rel_max": 0.0, "flipped_faces": 0})
    solver.routine(st, "B")
    assert solver.slit_failures == 2

    # the real candidate search on a face (mixed curvature): slits at hyperbolic picks until the strikes are
    # spent, then boundary cuts there too, as the boundary-only baseline would cut them
    mesh, _ = load_mesh(DATA / "face_mask_mediapipe.obj")
    real = KirigamiSolver(mesh, DesignParameters(), CutParameters(cuts_per_round=8, xi_rad=0.05, slit_strikes=2))
    st = _State(F=mesh.F, source=np.arange(len(mesh.V)), P=mesh.V[:, :2], X=mesh.V, max_error=1.0,
                metrics={"hausdorff_mean": 1.0, "iso_rel_max": 0.0, "flipped_faces": 0})
    before = real.candidates(st, "B")
    assert {c["type"] for c in before} == {"interior", "boundary"}
    assert all((c["defect_rad"] > 0) == (c["type"] == "interior") for c in before)
    real.slit_failures = 2
    after = real.candidates(st, "B")
    assert after and all(c["type"] == "boundary" for c in after)
    # by default there is no such limit: the same strikes leave the slits in
    unlimited = KirigamiSolver(mesh, DesignParameters(), CutParameters(cuts_per_round=8, xi_rad=0.05))
    unlimited.slit_failures = 10
    assert [c["type"] for c in unlimited.candidates(st, "B")] == [c["type"] for c in before]
    slit_picks = {c["vertex"] for c in before if c["type"] == "interior"}
    assert {c["vertex"] for c in after if c["defect_rad"] > 0} == slit_picks

    # a slit blamed for an overlap bans its vertices for slits only: the same pick comes back as a boundary cut
    real = KirigamiSolver(mesh, DesignParameters(), CutParameters(cuts_per_round=8, xi_rad=0.05))
    slit = next(c for c in before if c["type"] == "interior")
    real._ban([dict(slit, input_path=slit["path"])])
    again = {c["vertex"]: c["type"] for c in real.candidates(st, "B")}
    assert again.get(slit["vertex"]) == "boundary"


def test_a_round_whose_weak_pattern_overlaps_is_undone_before_its_exactification(monkeypatch):
    """The overlap screen: a warm round whose inner-loop pattern overlaps is undone without the exactification
    (the costliest step), blames its cuts by those faces, and does not count as a round that could not be made
    exact; with the screen off the same round is exactified."""
    import design.kirigami as K
    from design.mesh import Mesh
    from design.optimize import DesignParameters, design_surface
    from design.overlap import Overlap

    V, F = saddle(13)
    mesh = Mesh(V, F)
    base = design_surface(mesh, DesignParameters())
    c = 6 * 13 + 6
    cut = dict(type="interior", path=np.array([c - 2, c - 1, c, c + 1, c + 2]), length=1.0)
    fake = Overlap(pairs=np.array([[0, 1], [2, 3]]), areas=np.array([1e-3, 1e-3]), total_area=1.0)
    calls, loops = [], []
    real_exactify, real_inner = K.exactify, K.inner_loop
    monkeypatch.setattr(K, "exactify", lambda *a, **k: (calls.append(1), real_exactify(*a, **k))[1])
    monkeypatch.setattr(K, "pattern_overlaps", lambda P, F_: fake)

    def inner(*a, **k):
        out = real_inner(*a, **k)
        loops.append((k.get("stop") is not None, out[3]))
        return out

    monkeypatch.setattr(K, "inner_loop", inner)
    for screen in (True, False):
        calls.clear()
        loops.clear()
        solver = K.KirigamiSolver(mesh, DesignParameters(), K.CutParameters(screen_overlaps=screen), base=base)
        st = K._State(F=base.F, source=np.arange(len(V)), P=base.P, X=base.X, metrics=base.metrics["final"],
                      max_error=1.0)
        new, why, trial = solver.apply(st, [cut])
        if screen:
            assert new is None and "weak-form pattern overlaps (2 face pairs)" in why and not calls
            assert trial.screened and not K._unexact(trial) and solver.screened_rounds == 1
            assert trial.metrics["overlapping_face_pairs"] == [[0, 1], [2, 3]]
            assert len(trial.F) == len(F) and np.isfinite(trial.metrics["hausdorff_mean"])
            # the inner loop stopped at the first pattern whose overlap did not shrink: the second round's
            assert loops == [(True, 3)]
        else:
            assert calls == [1] and not trial.screened and solver.screened_rounds == 0
            assert loops == [(False, loops[0][1])]


def test_a_mixed_round_whose_slit_overlaps_before_exactification_is_a_slit_strike():
    """A screened mixed round (its weak pattern overlaps) that blames a slit is a strike against slits, like one
    that could not be made exact: two of them and routine B cuts hyperbolic regions from the boundary. Its retry
    cuts the round's picks from the boundary, the slit's own pick included (as the baseline would cut it)."""
    from design.kirigami import CutParameters, KirigamiSolver, _State
    from design.mesh import Mesh
    from design.optimize import DesignParameters

    V, F = grid_mesh(21, 21, size=2.0)
    centres = V[F].mean(axis=1)
    slit_faces = np.flatnonzero(np.linalg.norm(centres - V[22 * 15], axis=1) < 0.1)

    class Scripted(KirigamiSolver):
        def candidates(self, st, routine, slits=True):
            self.rounds += slits
            k = self.rounds
            return [dict(name=f"boundary{k}", path=np.array([23, 24]), type="boundary", length=0.1),
                    dict(name=f"interior{k}" if slits else f"boundary-at-slit{k}",
                         path=np.array([22 * 15, 22 * 15 + 1]), type="interior" if slits else "boundary",
                         length=0.1)]

        def apply(self, st, cands):
            names = [c["name"] for c in cands]
            self.tried.append(names)
            slit = any(c["type"] == "interior" for c in cands)
            pairs = np.column_stack([slit_faces[:-1], slit_faces[1:]]) if slit else np.zeros((0, 2))
            new = _State(F=st.F, source=st.source, P=st.P, X=st.X, max_error=st.max_error / 2, screened=slit,
                         metrics=dict(st.metrics, overlapping_face_pairs=pairs.tolist()), cuts=st.cuts + names)
            return (None, "weak-form pattern overlaps", new) if slit else (new, "", new)

    solver = Scripted(Mesh(V, F), DesignParameters(), CutParameters(max_rounds=2, max_failures=2))
    solver.t0, solver.rounds, solver.tried = 0.0, 0, []
    st = _State(F=F, source=np.arange(len(V)), P=V[:, :2], X=V, max_error=1.0,
                metrics={"hausdorff_mean": 1.0, "iso_rel_max": 0.0, "flipped_faces": 0})
    out = solver.routine(st, "B")
    assert solver.slit_failures == 2
    assert solver.tried == [["boundary1", "interior1"], ["boundary1", "boundary-at-slit1"],
                            ["boundary2", "interior2"], ["boundary2", "boundary-at-slit2"]]
    assert out.cuts == ["boundary1", "boundary-at-slit1", "boundary2", "boundary-at-slit2"]


def test_a_round_whose_slits_overlap_is_tried_again_with_them_closed_in_the_pattern():
    """A round undone for its weak pattern's overlap is tried again at once with its slits glued (closed in the
    pattern, open in the fold); the glued round is the one kept, and its record says so."""
    from design.kirigami import CutParameters, KirigamiSolver, _State
    from design.mesh import Mesh
    from design.optimize import DesignParameters

    V, F = grid_mesh(9, 9, size=2.0)

    class Scripted(KirigamiSolver):
        def candidates(self, st, routine, slits=True):
            return [dict(name="slit", path=np.array([40, 41]), type="interior", length=0.1)] if not st.cuts else []

        def apply(self, st, cands):
            self.tried.append([(c["name"], bool(c.get("glued"))) for c in cands])
            crossed = any(not c.get("glued") for c in cands)
            new = _State(F=st.F, source=st.source, P=st.P, X=st.X, max_error=st.max_error / 2, screened=crossed,
                         metrics=dict(st.metrics, overlapping_face_pairs=[[0, 1]] if crossed else []),
                         cuts=st.cuts + [dict(name=c["name"], glued=bool(c.get("glued"))) for c in cands])
            return (None, "weak-form pattern overlaps", new) if crossed else (new, "", new)

    for glue in (True, False):
        solver = Scripted(Mesh(V, F), DesignParameters(), CutParameters(max_rounds=2, max_failures=1,
                                                                        glue_slits=glue))
        solver.t0, solver.tried = 0.0, []
        st = _State(F=F, source=np.arange(len(V)), P=V[:, :2], X=V, max_error=1.0,
                    metrics={"hausdorff_mean": 1.0, "iso_rel_max": 0.0, "flipped_faces": 0})
        out = solver.routine(st, "A")
        if glue:
            assert solver.tried == [[("slit", False)], [("slit", True)]]
            assert out.cuts == [dict(name="slit", glued=True)]
        else:
            assert solver.tried == [[("slit", False)]] and out.cuts == []


def test_the_final_cut_design_is_polished_toward_exact_isometry():
    """Cut rounds stop their finisher at round_isometry_tol; the design kept is polished with the full tolerance,
    and its figures are those of the polished pair."""
    from design.kirigami import CutParameters, KirigamiSolver, _State
    from design.mesh import Mesh
    from design.metrics import isometry_error
    from design.optimize import DesignParameters, design_surface

    V, F = saddle(9)
    mesh = Mesh(V, F)
    base = design_surface(mesh, DesignParameters())
    rng = np.random.default_rng(0)
    h = np.median(np.linalg.norm(V[F[:, 0]] - V[F[:, 1]], axis=1))
    P = base.P + rng.normal(scale=2e-4 * h, size=base.P.shape)   # a round's pair: within 1e-3, not exact
    solver = KirigamiSolver(mesh, DesignParameters(), CutParameters(), base=base)
    m0, e0 = solver.measure(P, base.X, base.F, np.arange(len(V)), 2000)
    assert 1e-5 < m0["iso_rel_max"] <= 1e-3
    st = _State(F=base.F, source=np.arange(len(V)), P=P, X=base.X, metrics=m0, max_error=e0, cuts=["a cut"])
    m, _ = solver.polish_and_measure(st)
    assert m["iso_rel_max"] < 1e-8 and isometry_error(st.X, st.P, st.F)[1] < 1e-8
    assert m["flipped_faces"] == 0 and m["overlap_area"] == 0
    assert np.abs(st.P - P).max() < 0.05 * h          # polished where it was, not moved elsewhere
    assert solver.timings["polish_s"] > 0


def test_boundary_cuts_run_to_the_input_boundary_clear_of_earlier_cuts():
    """A new boundary cut neither ends on an earlier cut's side (nor at its mouth) nor runs beside it: where two
    cuts meet, the slivers between them overlap."""
    from design.kirigami import CutParameters, KirigamiSolver, _State
    from design.mesh import Mesh
    from design.optimize import DesignParameters

    n = 21
    V, F = dome(n)
    row = n // 2
    cut_path = [row * n + i for i in range(0, 12)]          # from the left edge past the centre
    cm = open_edges(F, len(V), path_edges(cut_path))
    src = cm.parent
    Vc = V[src]
    st = _State(F=cm.F, source=src, P=Vc[:, :2], X=Vc, max_error=1.0,
                metrics={"hausdorff_mean": 1.0, "iso_rel_max": 0.0, "flipped_faces": 0},
                cuts=[dict(type="boundary", vertices=cut_path, length=1.0)])
    cut = CutParameters(cuts_per_round=8, separation_rel=0.1, clearance_rel=0.06, xi_rad=0.0)
    solver = KirigamiSolver(Mesh(V, F), DesignParameters(), cut)
    cands = [c for c in solver.candidates(st, "B") if c["type"] == "boundary"]
    assert cands
    topo = topology(cm.F, len(src))
    side = topo.boundary_vertex & ~solver.input_boundary[src]          # the earlier cut's sides
    clearance = cut.clearance_rel * solver.diag
    for c in cands:
        assert solver.input_boundary[src[c["path"][0]]]                # ends on the input's own boundary
        d = np.linalg.norm(Vc[c["path"]][:, None] - Vc[side][None], axis=2).min()
        assert d >= clearance                                          # and never comes near the earlier cut
    # not vacuous: the plain shortest paths from some of these vertices would have ended on the cut's side
    _, pred = boundary_paths(Vc, topo.E, topo.boundary_edge, topo.boundary_vertex,
                             np.flatnonzero(topo.boundary_vertex), np.ones(len(src), dtype=bool))
    ends = [path_to_source(c["vertex"], pred)[0] for c in cands]
    assert any(side[e] for e in ends)


def test_the_candidate_search_measures_a_state_once(monkeypatch):
    """An undone round leaves the state as it was: the retries and the next round search it again without
    measuring its defects again; a new state is measured afresh. The cuts offered are those of a search that
    measures every time."""
    import design.kirigami as K
    from design.mesh import Mesh
    from design.optimize import DesignParameters

    V, F = saddle(13)
    calls = []
    real = K.integrated_defect
    monkeypatch.setattr(K, "integrated_defect", lambda *a, **k: (calls.append(1), real(*a, **k))[1])

    def searches(forget: bool):
        solver = K.KirigamiSolver(Mesh(V, F), DesignParameters(), K.CutParameters(xi_rad=0.0))
        st = K._State(F=F, source=np.arange(len(V)), P=V[:, :2], X=V, max_error=1.0,
                      metrics={"hausdorff_mean": 1.0, "iso_rel_max": 0.0, "flipped_faces": 0})
        other = K._State(F=F, source=np.arange(len(V)), P=V[:, :2], X=V, max_error=1.0, metrics=st.metrics)
        out = []
        for state, routine, slits in ((st, "A", True), (st, "A", True), (st, "B", False), (other, "A", True)):
            if forget:
                solver._geo = None
            out.append([(c["vertex"], c["type"], tuple(c["path"])) for c in solver.candidates(state, routine,
                                                                                            slits=slits)])
            if routine == "A" and out[-1]:
                solver._ban([dict(type="interior", input_path=np.array(out[-1][0][2]))])  # as a failed round
        return out

    calls.clear()
    fresh = searches(forget=True)
    assert len(calls) == 8 and all(fresh)              # two disks' defects per search
    calls.clear()
    assert searches(forget=False) == fresh
    assert len(calls) == 4                             # once for st, once for the other state
    assert fresh[0][0][0] not in [c[0] for c in fresh[1]]  # the ban applied to the cached state too


@pytest.mark.parametrize("counts, stops_at, screened", [
    ([40, 40], 3, True),          # the overlap did not shrink: screened at the second round
    ([40, 60], 3, True),
    ([40, 30, 30], 4, True),      # shrank once, then not
    ([40, 30, 20, 10], 5, True),  # shrank all the way, still overlapping at the end: screened at the end
    ([5, 0, 0, 0], 5, False),     # shrank to nothing: the round goes on to its exactification
])
def test_a_screened_round_ends_where_its_overlap_stops_shrinking(monkeypatch, counts, stops_at, screened):
    import design.kirigami as K
    from design.mesh import Mesh
    from design.optimize import DesignParameters, design_surface
    from design.overlap import Overlap

    V, F = saddle(9)
    mesh = Mesh(V, F)
    base = design_surface(mesh, DesignParameters())
    c = 4 * 9 + 4
    cut = dict(type="interior", path=np.array([c - 1, c, c + 1]), length=1.0)
    seq = list(counts)

    def fake(P, F_):
        k = seq.pop(0) if seq else 0
        return Overlap(pairs=np.tile([0, 1], (k, 1)), areas=np.full(k, 1e-3), total_area=1.0)

    loops = []
    real_inner = K.inner_loop

    def inner(*a, **k):
        out = real_inner(*a, **k)
        loops.append(out[3])
        return out

    def exactify(*a, **k):
        raise ValueError("exactified")

    monkeypatch.setattr(K, "pattern_overlaps", fake)
    monkeypatch.setattr(K, "inner_loop", inner)
    monkeypatch.setattr(K, "exactify", exactify)
    params = replace(DesignParameters(), stop_rel_drop=-1.0)  # no stop by the energies: 5 rounds
    solver = K.KirigamiSolver(mesh, params, K.CutParameters(round_inner_iterations=5), base=base)
    st = K._State(F=base.F, source=np.arange(len(V)), P=base.P, X=base.X, metrics=base.metrics["final"],
                  max_error=1.0)
    new, why, trial = solver.apply(st, [cut])
    assert new is None and loops == [stops_at]
    if screened:
        assert trial.screened and f"({counts[stops_at - 2]} face pairs)" in why
    else:
        assert trial is None and "exactified" in why


def test_the_candidates_of_a_round_fit_the_cut_length_budget():
    """Cuts that would take the total past the budget (relative to the diagonal here) are not offered, and not
    banned either; earlier cuts count against it."""
    import design.kirigami as K
    from design.mesh import Mesh
    from design.optimize import DesignParameters

    V, F = dome(15)
    mesh = Mesh(V, F)
    st = K._State(F=F, source=np.arange(len(V)), P=V[:, :2], X=V, max_error=1.0,
                  metrics={"hausdorff_mean": 1.0, "iso_rel_max": 0.0, "flipped_faces": 0})
    free = K.KirigamiSolver(mesh, DesignParameters(), K.CutParameters(xi_rad=0.0)).candidates(st, "B")
    lengths = sorted(c["length"] for c in free)
    assert len(lengths) >= 3
    diag = mesh.bbox_diagonal
    budget = lengths[0] + lengths[1] + 1e-9
    capped = K.KirigamiSolver(mesh, DesignParameters(), K.CutParameters(xi_rad=0.0, max_cut_length_rel=budget / diag))
    got = capped.candidates(st, "B")
    assert got and sum(c["length"] for c in got) <= budget < sum(c["length"] for c in free)
    assert not capped.banned.any()
    # an earlier cut longer than the budget leaves nothing to offer
    spent = dict(st.__dict__, cuts=[dict(type="boundary", vertices=[0, 1], length=budget)])
    assert capped.candidates(K._State(**spent), "B") == []
    with pytest.raises(DesignError, match="max_cut_length_rel must be positive"):
        K.CutParameters(max_cut_length_rel=0.0)


@pytest.mark.parametrize("b_cuts, after_b, order", [
    (True, True, ["A", "B", "A"]),     # B cut: A once more
    (False, True, ["A", "B"]),         # B cut nothing: nothing changed for A
    (True, False, ["A", "B"]),         # switched off
])
def test_hybrid_runs_routine_a_again_after_b_has_cut(monkeypatch, b_cuts, after_b, order):
    import design.kirigami as K
    from design.mesh import Mesh
    from design.optimize import DesignParameters, design_surface

    V, F = saddle(9)
    mesh = Mesh(V, F)
    base = design_surface(mesh, DesignParameters())
    calls = []

    def routine(self, st, name):
        calls.append(name)
        if name == "B" and b_cuts:
            return replace(st, cuts=st.cuts + [dict(type="boundary", vertices=[0, 1], length=0.1)])
        return st

    monkeypatch.setattr(K.KirigamiSolver, "routine", routine)
    monkeypatch.setattr(K.KirigamiSolver, "polish_and_measure", lambda self, st: (st.metrics, st.max_error))
    d = K.design_kirigami(mesh, DesignParameters(), K.CutParameters(slits_after_b=after_b), base=base)
    assert calls == order
    assert d.cut_parameters["slits_after_b"] is after_b
