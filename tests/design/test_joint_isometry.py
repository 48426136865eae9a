"""The fold-and-pattern finisher: restores exact isometry from a perturbed pair, keeps the pattern flip-free."""

import numpy as np

from design.joint_isometry import joint_isometry
from design.throttle import REPORT_EVERY_S
from design.metrics import flipped_faces, isometry_error
from tests.conftest import grid_mesh


def _cylinder_pair(nx=14, ny=8, radius=0.6):
    """A flat grid (pattern) and the same grid folded along its columns onto a cylinder: an isometric pair.

    Each column sits on the circle one chord of the grid spacing from the last, so every edge keeps its length.
    """
    V, F = grid_mesh(nx, ny, size=2.0)
    P = V[:, :2].copy()
    h = 2.0 / (nx - 1)
    a = np.round(P[:, 0] / h) * 2 * np.arcsin(h / (2 * radius))
    X = np.column_stack([radius * np.sin(a), P[:, 1], radius * (1 - np.cos(a))])
    return X, P, F


def _perturbed_pair(seed):
    """The cylinder pair with both sides moved by about 2 % of an edge: (X, P, F, Xp, Pp, edge length)."""
    X, P, F = _cylinder_pair()
    rng = np.random.default_rng(seed)
    h = 2.0 / 13
    Xp = X + rng.normal(scale=0.02 * h, size=X.shape)
    Pp = P + rng.normal(scale=0.02 * h, size=P.shape)
    return X, P, F, Xp, Pp, h


def test_exact_pair_is_left_alone():
    X, P, F = _cylinder_pair()
    assert isometry_error(X, P, F)[1] < 1e-12
    r = joint_isometry(X, P, F)
    assert r.iterations == 0 and np.allclose(r.X, X) and np.allclose(r.P, P)


def test_perturbed_pair_becomes_isometric_near_the_start():
    X, P, F, Xp, Pp, h = _perturbed_pair(3)
    before = isometry_error(Xp, Pp, F)[1]
    assert before > 1e-2
    r = joint_isometry(Xp, Pp, F, tol=1e-10)
    assert r.converged and r.max_rel_error <= 1e-9
    assert isometry_error(r.X, r.P, F)[1] <= 1e-9          # the independent measure agrees
    assert not len(flipped_faces(r.P, F))
    # the nearest isometric pair, not some far one: every vertex moved by a fraction of an edge
    assert np.abs(r.X - Xp).max() < 0.5 * h and np.abs(r.P - Pp).max() < 0.5 * h


def test_area_rows_have_the_right_jacobian():
    """With every face given its area row, the finisher still converges in as few steps as Gauss-Newton does
    (a wrong Jacobian for those rows would slow it to a crawl) and to the same exact pair."""
    X, P, F, Xp, Pp, h = _perturbed_pair(3)
    plain = joint_isometry(Xp, Pp, F, tol=1e-10, thin_deg=0.0)
    every = joint_isometry(Xp, Pp, F, tol=1e-10, thin_deg=90.0)
    assert every.converged and isometry_error(every.X, every.P, F)[1] <= 1e-9
    assert every.iterations <= plain.iterations + 2
    assert not len(flipped_faces(every.P, F))



def test_the_steps_do_not_depend_on_the_folded_shape_s_orientation():
    """The damping is per vertex, not per coordinate, so a rotated folded shape takes the same steps: the same
    iterations and the same pattern, and the rotated shape. (Per coordinate, the normal direction of a nearly flat
    region was hardly damped; see the module docstring.)"""
    X, P, F, Xp, Pp, h = _perturbed_pair(5)
    Q, _ = np.linalg.qr(np.random.default_rng(6).normal(size=(3, 3)))
    a = joint_isometry(Xp, Pp, F, tol=1e-10, max_iterations=3)   # three steps, still far from converged
    b = joint_isometry(Xp @ Q.T, Pp, F, tol=1e-10, max_iterations=3)
    assert a.iterations == b.iterations == 3 and a.max_rel_error > 1e-10
    assert np.allclose(b.P, a.P, atol=1e-9) and np.allclose(b.X, a.X @ Q.T, atol=1e-9)


def test_good_enough_does_not_cut_a_converging_run_short():
    """Below ``good_enough`` the finisher stops only once it stagnates: a run that converges goes on to tol."""
    X, P, F, Xp, Pp, h = _perturbed_pair(3)
    r = joint_isometry(Xp, Pp, F, tol=1e-10, good_enough=0.5)
    assert r.converged and r.max_rel_error <= 1e-9


def test_shortened_flipping_steps_keep_the_pattern_flip_free():
    """With shorten_flips a step that would flip a face is cut short, never taken whole: from a pattern with a
    nearly collapsed face (a cap) the result has no flipped face and is closer to isometric than the start."""
    X, P, F = _cylinder_pair()
    rng = np.random.default_rng(7)
    h = 2.0 / 13
    Pp = P + rng.normal(scale=0.03 * h, size=P.shape)
    a, b, c = F[40]
    Pp[c] = Pp[a] + 0.5 * (Pp[b] - Pp[a]) + 1e-4 * h * np.array([-(Pp[b] - Pp[a])[1], (Pp[b] - Pp[a])[0]])
    from design.metrics import signed_areas_2d

    assert (signed_areas_2d(Pp, F) > 0).all()  # the apex almost on the opposite edge: a cap, not flipped
    before = isometry_error(X, Pp, F)[1]
    r = joint_isometry(X, Pp, F, tol=1e-10, max_iterations=30, shorten_flips=True)
    assert not len(flipped_faces(r.P, F))
    assert r.max_rel_error < before


def test_slow_steps_are_reported_between_the_fifth_ones(monkeypatch):
    """Progress every fifth step, and at any step (or refused try) that comes design.throttle.REPORT_EVERY_S or
    more after the last report: on a 202k-face mesh steps took minutes."""
    import design.joint_isometry as J

    X, P, F, Xp, Pp, h = _perturbed_pair(5)
    msgs = []
    J.joint_isometry(Xp, Pp, F, progress=lambda stage, frac, detail: msgs.append(detail))
    assert msgs and all(int(m.split("step ")[1].split(":")[0]) % 5 == 0 for m in msgs)
    t = [0.0]

    def slow_clock():  # every reading a report interval later than the last
        t[0] += REPORT_EVERY_S
        return t[0]

    monkeypatch.setattr(J, "_clock", slow_clock)
    msgs.clear()
    r = J.joint_isometry(Xp, Pp, F, progress=lambda stage, frac, detail: msgs.append(detail))
    steps = [int(m.split("step ")[1].split(":")[0]) for m in msgs]
    assert r.iterations >= 2 and set(range(1, r.iterations + 1)) <= set(steps)
