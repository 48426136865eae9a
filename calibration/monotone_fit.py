"""``fit_monotone``: a non-decreasing piecewise-linear angle-width law from (0, 0), with a random level per run.

Model, for hinge i of run j:  alpha_ij = f(L_ij) + u_j + e_ij,  f piecewise linear through (0, 0) and the knots
(w_k, y_k), k = 1..m, non-decreasing (0 <= y_1 <= ... <= y_m); u_j ~ N(0, sigma_between^2), e_ij ~
N(0, sigma_within^2). f is linear in the knot values (hat functions, :func:`calibration.piecewise.hat_basis`), so
this is the linear law's mixed model with another design matrix: the variance ratio by REML
(:mod:`calibration.mixed_model`), then the knot values by generalized least squares under the order constraint.
Writing y_k = d_1 + ... + d_k with every d >= 0 turns that into non-negative least squares on the whitened data.

Uncertainty: when no constraint binds (the data rise on their own), the knots' covariance is the GLS covariance,
with sigma_within from the residuals (n - m degrees of freedom) and sigma_between from REML, exactly as the linear
fit. Where the constraint binds, neighbouring knots are held equal; the covariance is then that of the fit with
those knots merged (conditional on which constraints bind), and they share one value and one standard error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize

from calibration.errors import CalibrationError
from calibration.mixed_model import gls, group_indices, reml_ratio, run_levels, satterthwaite_dof, whiten
from calibration.piecewise import hat_basis


@dataclass(frozen=True)
class MonotoneFit:
    """A fitted monotone law.

    knots_width_mm, knots_angle_rad : (m + 1,) the knots with the origin first (0, 0); angles non-decreasing.
    cov : (m + 1, m + 1) covariance of knots_angle_rad (rad^2); row and column 0 are zero (the origin is fixed).
    sigma_within_rad, sigma_between_rad : residual scatter within a run and of the run levels.
    dof_residual : n - (number of free knot values), the degrees of freedom of sigma_within.
    dof_knots : (m + 1,) Satterthwaite's degrees of freedom of each knot's variance (dof_residual without a run
        effect; the origin's entry is dof_residual).
    run_effects_rad : (n_runs,) BLUP of each run's level; r2 : against the fixed law.
    merged : (m + 1,) bool, True where the order constraint holds a knot equal to the one before it.
    """

    knots_width_mm: np.ndarray
    knots_angle_rad: np.ndarray
    cov: np.ndarray
    sigma_within_rad: float
    sigma_between_rad: float
    dof_residual: int
    dof_knots: np.ndarray
    run_effects_rad: np.ndarray
    r2: float
    merged: np.ndarray


def default_knots(width_mm: np.ndarray, designed_width_mm: np.ndarray) -> np.ndarray:
    """One knot per designed width of the coupons: the mean of the widths (measured or designed) in that group.

    Parameters
    ----------
    width_mm : (n,) the points' widths, measured where recorded, else designed.
    designed_width_mm : (n,) the widths the coupons were designed with.

    Returns
    -------
    (m,) strictly increasing positive knot widths, mm.
    """
    means = []
    for d in np.unique(designed_width_mm):
        w = width_mm[designed_width_mm == d]
        means.append(float(w[0]) if np.all(w == w[0]) else float(np.mean(w)))  # a designed width stays exact
    return np.unique(np.array([m for m in means if m > 0.0]))


def fit_monotone(width_mm, angle_rad, group, knots_mm) -> MonotoneFit:
    """Fit the monotone law to points (width_mm, angle_rad) of runs ``group``.

    Parameters
    ----------
    width_mm, angle_rad : (n,) float, the hinges' widths (mm) and fold angles (rad, >= 0).
    group : (n,) int, the run of each point.
    knots_mm : (m,) knot widths, mm, strictly increasing and > 0 (the origin is added).

    Raises
    ------
    CalibrationError
        If the knots are not increasing and positive, a knot has no hinge between its neighbours to fix it, or
        there are not more hinges than knots.
    """
    w = np.asarray(width_mm, dtype=float)
    y = np.asarray(angle_rad, dtype=float)
    kn = np.asarray(knots_mm, dtype=float)
    if kn.ndim != 1 or len(kn) < 1 or not np.all(np.isfinite(kn)) or kn[0] <= 0 or np.any(np.diff(kn) <= 0):
        raise CalibrationError(f"knots: expected widths in mm, positive and increasing, found {kn.tolist()}")
    kw = np.concatenate([[0.0], kn])
    n, p = len(y), len(kn)
    if n <= p:
        raise CalibrationError(f"{n} measured hinges for {p} knots: the monotone law needs more hinges than knots "
                               f"(measure more, or give fewer --knots-mm)")
    X = hat_basis(kw, w)[:, 1:]  # the origin's value is fixed at 0
    for k in range(p):
        if not np.any(np.abs(X[:, k]) > 1e-9):
            where = (f"between {kw[k]:g} and {kw[k + 2]:g} mm" if k + 2 < len(kw) else f"above {kw[k]:g} mm")
            raise CalibrationError(f"knot {kn[k]:g} mm: no measured hinge {where} fixes it; "
                                   f"drop that knot or measure hinges there")
    if np.linalg.matrix_rank(X) < p:
        raise CalibrationError(f"knots {kn.tolist()} mm: the measured widths do not determine every knot; "
                               f"use fewer knots")
    idx = group_indices(np.asarray(group))
    lam = reml_ratio(X, y, idx)
    T = np.tril(np.ones((p, p)))  # knot values = T @ increments
    beta = gls(X, y, idx, lam).beta
    constrained = not (beta[0] >= 0 and np.all(np.diff(beta) >= 0))
    if constrained:  # the increments of the binding constraints are 0: those knots merge with the one before
        Zw, yw = whiten(idx, lam, n, X @ T, y)
        inc, _ = optimize.nnls(Zw, yw)
        free = inc > 0
        Tf = T[:, free]
    else:
        free = np.ones(p, bool)
        Tf = np.eye(p)
    g = gls(X @ Tf, y, idx, lam)
    beta = Tf @ (np.maximum(g.beta, 0.0) if constrained else g.beta)
    merged = ~free
    q = Tf.shape[1]
    dof_res = n - q
    s2 = g.rVr / dof_res
    cov_theta = s2 * np.linalg.inv(g.XtVX)
    cov = Tf @ cov_theta @ Tf.T
    r = y - X @ beta
    u = run_levels(r, idx, lam)
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(r @ r) / ss_tot if ss_tot > 0 else float("nan")
    dof_k = np.full(p, float(dof_res))
    if lam > 0.0:
        dof_k = np.clip(satterthwaite_dof(X @ Tf, y, idx, s2, lam * s2, Tf), 1.0, dof_res)
    cov_full = np.zeros((p + 1, p + 1))
    cov_full[1:, 1:] = 0.5 * (cov + cov.T)
    return MonotoneFit(knots_width_mm=kw, knots_angle_rad=np.concatenate([[0.0], np.maximum.accumulate(beta)]),
                       cov=cov_full, sigma_within_rad=math.sqrt(s2), sigma_between_rad=math.sqrt(lam * s2),
                       dof_residual=int(dof_res), dof_knots=np.concatenate([[float(dof_res)], dof_k]),
                       run_effects_rad=u, r2=r2, merged=np.concatenate([[False], merged]))
