"""exactify's fallbacks keep their progress lines coming, and the isometric flow gives up where it cannot get
closer (design.isometric_fold, design.exactify)."""

import numpy as np

import design.isometric_fold as IF
import design.joint_isometry as J
from design.closest_point import ClosestPoint
from design.exactify import exactify
from design.flatness import flatness
from design.metrics import isometry_error
from design.optimize import DesignParameters
from design.throttle import REPORT_EVERY_S
from tests.conftest import dome_grid


def dome_pair():
    """A grid bent onto a sphere and its flat pattern: not developable, so nothing short of cuts makes it exact."""
    V, F = dome_grid(9)
    return V[:, :2].copy(), V, F


def failing_restores(monkeypatch):
    """The flow's restores (25 steps each) get no step at all: each fails with its honest edge error."""
    real = IF.isometric_fold
    restores = []

    def fold(X0, P, F, tol=1e-10, max_iterations=200, **kw):
        if max_iterations == 25:
            restores.append(1)
            max_iterations = 0
        return real(X0, P, F, tol=tol, max_iterations=max_iterations, **kw)

    monkeypatch.setattr(IF, "isometric_fold", fold)
    return restores


def test_a_flow_whose_restores_fail_gives_up_after_three_and_ends_on_the_flat_sheet(monkeypatch):
    P, X, F = dome_pair()
    restores = failing_restores(monkeypatch)
    lines = []
    out = IF.isometric_flow(P, F, X, progress=lambda stage, frac, detail: lines.append(detail))
    assert len(restores) == IF.GIVE_UP_AFTER == 3           # not the six halvings down to a fraction of 1e-3
    assert any("3 restores in a row failed" in line for line in lines)
    # it never left the flat sheet: exact, and flat (what fab design refuses for a curved input)
    assert out.max_rel_error < 1e-12 and flatness(out.X, X, np.zeros(1)).collapsed
    restores.clear()
    IF.isometric_flow(P, F, X, give_up_after=100)
    assert len(restores) == 6                               # 0.05 halved six times is below 1e-3


def test_a_flow_that_gets_going_counts_its_failures_afresh(monkeypatch):
    """Only failures in a row count: a restore that works starts the count again. On a slow clock every step of
    a restore is reported too."""
    P, X, F = dome_pair()
    t = [0.0]

    def slow_clock():
        t[0] += REPORT_EVERY_S
        return t[0]

    monkeypatch.setattr(IF, "_clock", slow_clock)
    real = IF.isometric_fold
    outcome = iter([False, False, True, False, False, True, False, False, False] + [False] * 30)
    tries = []

    def fold(X0, P_, F_, tol=1e-10, max_iterations=200, **kw):
        if max_iterations == 25:
            ok = next(outcome)
            tries.append(ok)
            return real(X0, P_, F_, tol=tol, max_iterations=25 if ok else 0, **kw)
        return real(X0, P_, F_, tol=tol, max_iterations=max_iterations, **kw)

    monkeypatch.setattr(IF, "isometric_fold", fold)
    lines = []
    IF.isometric_flow(P, F, X, progress=lambda stage, frac, detail: lines.append(detail))
    assert tries == [False, False, True, False, False, True, False, False, False]
    # the restores that work (steps 3 and 6) report their own steps, and the step taken
    for k in (3, 6):
        assert any(line.startswith(f"isometric flow step {k}: restoring, fold to the pattern, step 1:")
                   for line in lines)
        assert any(line.startswith(f"isometric flow step {k}: edge error") for line in lines)


def test_every_fallback_reports_whenever_a_report_interval_has_passed(monkeypatch):
    """With a clock on which every reading comes a report interval after the last, each step of every fallback
    (the joint finisher, the folds to a pattern, the flow and its restores) says so: no phase is silent."""
    P, X, F = dome_pair()
    t = [0.0]

    def slow_clock():
        t[0] += REPORT_EVERY_S
        return t[0]

    monkeypatch.setattr(IF, "_clock", slow_clock)
    monkeypatch.setattr(J, "_clock", slow_clock)
    failing_restores(monkeypatch)
    tree = ClosestPoint(X, F)

    def run(**kw):
        params = DesignParameters(continuation_lams=(), projection_iterations=1, joint_iterations=2, **kw)
        lines = []
        out = exactify(P, X, F, tree, params, progress=lambda stage, frac, detail: lines.append(detail))
        assert out.joint_max_error > params.isometry_accept_tol  # the fallbacks ran
        joint = [line for line in lines if line.startswith("fold and pattern together, step")]
        assert {int(line.split("step ")[1].split(":")[0]) for line in joint} >= {1, 2}
        return out, lines

    def steps(lines, phase):
        """The fold steps reported between the line that starts ``phase`` and the next fallback's."""
        i = next(k for k, line in enumerate(lines) if line.startswith(phase))
        out = []
        for line in lines[i + 1:]:
            if line.startswith("fallback"):
                break
            if line.startswith("fold to the pattern, step"):
                out.append(int(line.split("step ")[1].split(":")[0]))
        return out

    # the fold to the layout, which here makes the pair exact: every step reported
    out, lines = run(finish_iterations=4)
    layout = steps(lines, "fallback: fold to the layout")
    assert layout and layout == list(range(1, len(layout) + 1))
    # no layout fold (a layout too far off) and two fold steps: the fold to the continuation's pattern, then the
    # flow
    out, lines = run(finish_iterations=2, layout_fold_max_error=1e-6)
    cont = steps(lines, "fallback: fold to the continuation's pattern")
    assert cont == list(range(1, len(cont) + 1)) and len(cont) >= 2
    for phase in ("fallback: isometric flow from the flat pattern", "isometric flow step 1: restore failed",
                  "isometric flow step 3: 3 restores in a row failed"):
        assert any(line.startswith(phase) for line in lines), phase
    # and the flow's flat sheet is what exactify keeps: exact, and flat
    assert isometry_error(out.X, out.P, F)[1] < 1e-9 and flatness(out.X, X, np.zeros(1)).collapsed
