"""The solver's building blocks checked against cases with known answers, and the pipeline's guarantees."""

import numpy as np

from design.developable import project_developable
from design.flatten import Flattener
from design.fold import Folder
from design.intake import load_mesh
from design.layout import layout
from design.lscm import lscm
from design.metrics import flipped_faces, isometry_error
from design.optimize import DesignParameters, design_surface
from design.overlap import pattern_overlaps
from tests.conftest import DATA, grid_mesh


def bent_sheet():
    """A developable sheet: a grid rolled onto a cylinder of radius 1, its columns on rulings, so each grid quad
    stays a planar rectangle whose width is the chord 2 sin(h / 2): exactly isometric to the flat grid below."""
    V, F = grid_mesh(9, 7, size=2.0)
    h = 2.0 / 8
    u = V[:, 0] / h  # column index
    X = np.column_stack([np.sin(u * h), V[:, 1], 1 - np.cos(u * h)])
    V = np.column_stack([u * 2 * np.sin(h / 2), V[:, 1], np.zeros(len(V))])
    return V, X, F


def test_lscm_and_flattening_of_developable_sheet_are_isometric():
    V, X, F = bent_sheet()
    P = lscm(X, F)
    P, _ = Flattener(X, F).run(P, 200, rel_tol=0)
    assert isometry_error(X, P, F)[1] < 1e-6
    assert len(flipped_faces(P, F)) == 0


def test_layout_of_developable_sheet_is_exact():
    V, X, F = bent_sheet()
    P = layout(X, F)
    assert isometry_error(X, P, F)[1] < 1e-12


def test_fold_of_exact_pattern_returns_the_target():
    V, X, F = bent_sheet()
    Xf, _ = Folder(V[:, :2], F, X, lam=1.0).run(X + 0.01, 300, rel_tol=0)
    np.testing.assert_allclose(Xf, X, atol=1e-6)


def test_fold_is_unit_free():
    mesh, _ = load_mesh(DATA / "cut_torus_inner_saddle.obj")
    P = Flattener(mesh.V, mesh.F).run(lscm(mesh.V, mesh.F), 50)[0]
    X1, _ = Folder(P, mesh.F, mesh.V).run(mesh.V, 20)
    X2, _ = Folder(1000 * P, mesh.F, 1000 * mesh.V).run(1000 * mesh.V, 20)
    np.testing.assert_allclose(X2 / 1000, X1, atol=1e-9 * np.abs(X1).max())


def test_projection_makes_angle_sums_two_pi():
    mesh, _ = load_mesh(DATA / "cut_sphere_cap.obj")
    P = Flattener(mesh.V, mesh.F).run(lscm(mesh.V, mesh.F), 50)[0]
    X = mesh.V
    for lam in (10.0, 100.0, 1000.0, 10000.0):  # the continuation of design.exactify.exactify
        P = Flattener(X, mesh.F).run(P, 50)[0]
        X, _ = Folder(P, mesh.F, mesh.V, lam=lam).run(X, 100)
    res = project_developable(X, mesh.F)
    assert res.converged and res.max_defect_rad < 1e-9
    Pl = layout(res.X, mesh.F)
    assert isometry_error(res.X, Pl, mesh.F)[1] < 1e-8


def test_overlap_found_and_absent():
    V, F = grid_mesh(4, 4)
    assert pattern_overlaps(V[:, :2], F).area == 0
    # fold the right half back over the left: faces overlap
    P = V[:, :2].copy()
    right = P[:, 0] > 0.5 + 1e-9
    P[right, 0] = 1.0 - P[right, 0]
    F2 = F.copy()
    ov = pattern_overlaps(P, F2)
    assert ov.area > 0 and len(ov.pairs) > 0


def test_pipeline_guarantees_on_small_meshes():
    params = DesignParameters(hausdorff_samples=4000)
    for name in ("cube_no_bottom.obj", "cut_torus_inner_saddle.obj"):
        mesh, _ = load_mesh(DATA / name)
        d = design_surface(mesh, params)
        m = d.metrics
        assert m["final"]["iso_rel_max"] <= 1e-3, name
        assert m["final"]["flipped_faces"] == 0, name
        assert m["final"]["hausdorff_mean"] <= m["M1"]["hausdorff_mean"] + 1e-12, name
        assert isometry_error(d.X, d.P, d.F)[1] <= 1e-3
        assert len(d.hinges.angle_rad) == int((np.bincount(
            np.sort(np.concatenate([d.F[:, [0, 1]], d.F[:, [1, 2]], d.F[:, [2, 0]]]), 1) @ [len(d.X), 1]) == 2).sum())


def _dome():
    """A grid bent onto a sphere of radius 1.5: not developable, so a one-step finisher cannot make it exact."""
    V, F = grid_mesh(9, 9, size=2.0)
    x, y = V[:, 0] - 1.0, V[:, 1] - 1.0
    X = np.column_stack([x, y, np.sqrt(1.5 ** 2 - x * x - y * y) - 1.5])
    return V[:, :2], X, F


def _count_fallbacks(monkeypatch):
    import design.exactify as opt

    calls = []
    for name in ("isometric_fold", "isometric_flow"):
        real = getattr(opt, name)
        monkeypatch.setattr(opt, name, lambda *a, _real=real, _name=name, **k: calls.append(_name) or _real(*a, **k))
    return calls


def test_exactify_skips_its_fallbacks_only_when_an_exact_design_is_at_hand(monkeypatch):
    from design.closest_point import ClosestPoint
    from design.exactify import ExactMethod, SolveOptions, exactify

    P, X, F = _dome()
    tree = ClosestPoint(X, F)
    # no continuation, one projection step and one joint step: the pair stays far from isometric, so the
    # fallbacks would run
    params = DesignParameters(continuation_lams=(), projection_iterations=1, joint_iterations=1,
                              finish_iterations=2)
    calls = _count_fallbacks(monkeypatch)
    asked = []
    out = exactify(P, X, F, tree, params, exact_elsewhere=lambda: asked.append(1) or True)
    assert out.joint_max_error > params.isometry_accept_tol
    assert asked == [1] and calls == [] and out.fallbacks_skipped
    assert out.method not in (ExactMethod.CONTINUATION_FOLD, ExactMethod.FLOW)
    # with nothing exact elsewhere (or no one asked), they run as before
    out = exactify(P, X, F, tree, params, exact_elsewhere=lambda: False)
    assert "isometric_fold" in calls and "isometric_flow" in calls and not out.fallbacks_skipped
    assert len(calls) >= 2
    calls.clear()
    # asked again before each fallback: an answer that comes true meanwhile (the optimum made exact beside
    # M^(1)'s exactification, in the forked child) stops the rest
    asked.clear()
    out = exactify(P, X, F, tree, params, exact_elsewhere=lambda: asked.append(1) or len(calls) > 0)
    assert len(calls) == 1 and out.fallbacks_skipped and len(asked) >= 2
    calls.clear()
    exactify(P, X, F, tree, params, options=SolveOptions(flow=False))
    assert "isometric_fold" in calls and "isometric_flow" not in calls
    calls.clear()
    # no fallbacks asked for (a cut round from an exact design): none runs, as with an exact design at hand
    out = exactify(P, X, F, tree, params, options=SolveOptions(fallbacks=False))
    assert calls == [] and out.fallbacks_skipped


def test_exactify_does_not_ask_when_the_joint_finisher_succeeds():
    from design.closest_point import ClosestPoint
    from design.exactify import exactify

    V, X, F = bent_sheet()
    tree = ClosestPoint(X, F)
    asked = []
    out = exactify(V[:, :2], X, F, tree, DesignParameters(), exact_elsewhere=lambda: asked.append(1))
    assert asked == [] and isometry_error(out.X, out.P, F)[1] <= 1e-3 and out.foldable(F, 1e-3)


def test_a_foldable_design_ranks_before_a_closer_unfoldable_one():
    from design.optimize import design_rank
    from tests.conftest import figures

    p = DesignParameters()
    foldable = figures(iso_rel_max=6.5e-4, flipped_faces=0, hausdorff_mean=1.5e-3)
    closer = figures(iso_rel_max=5e-2, flipped_faces=0, hausdorff_mean=0.5e-3)
    flipped = figures(iso_rel_max=1e-9, flipped_faces=1, hausdorff_mean=0.1e-3)
    assert sorted([closer, flipped, foldable], key=lambda m: design_rank(m, p))[0] is foldable
    better = figures(iso_rel_max=6.5e-4, hausdorff_mean=1.4e-3)
    assert design_rank(better, p) < design_rank(foldable, p)
    # two unfoldable ones: the closer to isometric first
    assert design_rank(figures(iso_rel_max=2e-2, hausdorff_mean=0.9e-3), p) < design_rank(closer, p)


def test_the_first_fold_gets_its_full_budget_and_later_rounds_theirs(monkeypatch):
    """M^(1) is one whole flatten/fold step: its fold may take fold_iterations; each later round's fold at most
    round_fold_iterations (design.optimize.inner_loop)."""
    import design.optimize as opt

    V, X, F = bent_sheet()
    X = X + 0.02 * np.sin(3 * X[:, [1, 2, 0]])  # not developable: the loop has rounds to run
    budgets = []
    run = Folder.run

    def spy(self, X0, iterations=50, rel_tol=1e-6):
        budgets.append(iterations)
        return run(self, X0, iterations, rel_tol)

    monkeypatch.setattr(Folder, "run", spy)
    params = DesignParameters(fold_iterations=77, round_fold_iterations=11, max_inner_iterations=4,
                              stop_rel_drop=0.0)
    P0 = lscm(X, F)
    opt.inner_loop(X, F, X, P0, params)
    assert budgets[0] == 77 and budgets[1:] and set(budgets[1:]) == {11}


def test_a_stop_ends_the_inner_loop_at_the_pattern_it_was_shown(monkeypatch):
    """``stop(P)`` is asked about each round's new pattern; True ends the loop there with that pattern and the
    fold it flattens (the cut rounds' overlap screen), no further fold."""
    import design.optimize as opt

    V, X, F = bent_sheet()
    X = X + 0.02 * np.sin(3 * X[:, [1, 2, 0]])
    params = DesignParameters(max_inner_iterations=5, stop_rel_drop=0.0)
    P0 = lscm(X, F)
    folds = []
    run = Folder.run

    def spy(self, X0, iterations=50, rel_tol=1e-6):
        out = run(self, X0, iterations, rel_tol)
        folds.append(out[0].copy())
        return out

    monkeypatch.setattr(Folder, "run", spy)
    shown = []

    def stop(P):
        shown.append(P.copy())
        return len(shown) == 2

    first, Xb, Pb, rounds = opt.inner_loop(X, F, X, P0, params, stop=stop)
    assert len(shown) == 2 and rounds == 3
    assert np.array_equal(Pb, shown[1])
    # two folds ran (M^(1) and round 2's); the pair returned is round 2's fold and its flattening
    assert len(folds) == 2 and np.array_equal(Xb, folds[1]) and np.array_equal(first, folds[0])
    # without a stop the same loop runs all its rounds
    folds.clear()
    assert opt.inner_loop(X, F, X, P0, params)[3] == 5 and len(folds) == 5
