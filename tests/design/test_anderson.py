"""Anderson acceleration: exact on linear maps, monotone under its safeguard, same minimum as plain iteration."""

import numpy as np

from design.anderson import anderson
from design.flatten import Flattener
from design.fold import Folder
from design.lscm import lscm
from design.intake import load_mesh
from tests.conftest import DATA


def _linear_problem(n=6, seed=1):
    """Gradient descent on E(x) = x^T H x / 2 - b^T x: a linear contraction g(x) = x - t (H x - b)."""
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    H = Q @ np.diag(np.geomspace(1.0, 100.0, n)) @ Q.T
    b = rng.normal(size=n)
    t = 1.0 / 100.0

    def step(x):
        return x - t * (H @ x - b), float(0.5 * x @ H @ x - b @ x)

    return step, np.linalg.solve(H, b)


def test_anderson_solves_a_linear_contraction_far_faster_than_plain_iteration():
    step, x_star = _linear_problem()
    x, calls = anderson(step, np.zeros(6), iterations=200, rel_tol=0.0, window=8)
    assert np.linalg.norm(x - x_star) < 1e-8 * np.linalg.norm(x_star)
    # plain iteration contracts by 1 - 1/100 per step: after the same number of steps it is still far off
    y = np.zeros(6)
    for _ in range(calls):
        y = step(y)[0]
    assert np.linalg.norm(y - x_star) > 1e-3 * np.linalg.norm(x_star)


def test_anderson_energy_never_rises():
    step, _ = _linear_problem(seed=4)
    seen = []

    def logged(x):
        g, e = step(x)
        seen.append((x.copy(), e))
        return g, e

    x, _ = anderson(logged, np.ones(6), iterations=60, rel_tol=0.0, window=3)
    energies = [e for _, e in seen]
    # the returned point is the best one evaluated: a rejected extrapolation never replaces the accepted point
    assert step(x)[1] <= min(energies) + 1e-12


def test_accelerated_fold_and_flattening_reach_the_plain_minimum():
    mesh, _ = load_mesh(DATA / "cut_sphere_cap.obj")
    V, F = mesh.V, mesh.F
    P0 = lscm(V, F)
    fl = Flattener(V, F)
    Pa, na = fl.run(P0, 2000, 1e-12)
    Pp = P0.copy()
    for _ in range(4000):
        Pp = fl.step(Pp)[0]
    assert abs(fl.step(Pa)[1] - fl.step(Pp)[1]) <= 1e-6 * fl.step(Pp)[1]
    fo = Folder(Pa, F, V, lam=10.0)
    Xa, _ = fo.run(V, 2000, 1e-12)
    Xp = V.copy()
    for _ in range(4000):
        Xp = fo.step(Xp)[0]
    ea, ep = fo.step(Xa)[1], fo.step(Xp)[1]
    assert ea <= ep * (1 + 1e-6)
