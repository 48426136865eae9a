"""Anderson acceleration of the local/global iterations (flattening, folding), with an energy safeguard.

A local/global solver is a fixed-point map x -> g(x) that never raises the energy, and it converges linearly,
slowly where the shape bends softly: the folds of the inner loop often used their whole budget of 100 iterations.
Anderson acceleration (type II, window ``m``) extrapolates from the last few iterates: with residuals
f_k = g(x_k) - x_k it takes

    x_{k+1} = g(x_k) - dG gamma,   gamma = argmin |f_k - dF gamma|

where dF, dG hold the differences of the last m residuals and images. As in Peng et al., "Anderson acceleration
for geometry optimization and physics simulation" (SIGGRAPH 2018), the accelerated point is kept only if its
energy is below that of the last accepted point; otherwise the plain step is taken and the history restarts, so the
energy still decreases monotonically. The step function returns the energy of its input for free, so the check
costs nothing beyond the step the next iteration needs anyway.
"""

from __future__ import annotations

from typing import Callable

import numpy as np


def anderson(step: Callable[[np.ndarray], tuple[np.ndarray, float]], x0: np.ndarray, iterations: int,
             rel_tol: float, window: int = 5,
             plain: Callable[[np.ndarray, np.ndarray], np.ndarray | None] | None = None,
             admissible: Callable[[np.ndarray], bool] | None = None) -> tuple[np.ndarray, int]:
    """Iterate ``step`` (x -> (g(x), E(x))) from x0 with Anderson acceleration; returns (x, iterations).

    Stops when the accepted energy drops by less than ``rel_tol`` relative, or after ``iterations`` calls of
    ``step``. ``plain(x, gx)`` turns a plain step into the next iterate (default: gx itself; the flattening uses it
    for its flip-safe line search, and returns None when no safe step exists). ``admissible(x)`` may veto an
    accelerated point (the flattening refuses one that flips a face).
    """
    shape = x0.shape
    x = np.asarray(x0, dtype=np.float64).copy()
    gx, e = step(x)
    calls = 1
    dF: list[np.ndarray] = []
    dG: list[np.ndarray] = []
    f_prev = g_prev = None
    while calls < iterations:
        f = (gx - x).ravel()
        if f_prev is not None:
            dF.append(f - f_prev)
            dG.append(gx.ravel() - g_prev)
            if len(dF) > window:
                dF.pop(0)
                dG.pop(0)
        f_prev, g_prev = f, gx.ravel().copy()
        candidate = None
        if dF:
            A = np.asarray(dF)  # (k, N), k <= window: the normal equations are k x k
            gram = A @ A.T
            gram.flat[::len(dF) + 1] *= 1.0 + 1e-10
            try:
                gamma = np.linalg.solve(gram, A @ f)
            except np.linalg.LinAlgError:
                gamma = np.linalg.lstsq(A.T, f, rcond=1e-10)[0]
            xa = (gx.ravel() - gamma @ np.asarray(dG)).reshape(shape)
            if np.all(np.isfinite(xa)) and (admissible is None or admissible(xa)):
                candidate = xa
        if candidate is not None:
            ga, ea = step(candidate)
            calls += 1
            if ea < e:
                converged = e - ea <= rel_tol * max(e, 1e-300)
                x, gx, e = candidate, ga, ea
                if converged:
                    break
                continue
            dF.clear()
            dG.clear()
            f_prev = g_prev = None
            if calls >= iterations:
                break
        xp = gx if plain is None else plain(x, gx)
        if xp is None:
            break
        gp, ep = step(xp)
        calls += 1
        converged = e - ep <= rel_tol * max(e, 1e-300)
        x, gx, e = xp, gp, ep
        if converged:
            break
    return x, calls
