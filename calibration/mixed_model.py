"""Generalized least squares with a random level per run, for any law that is linear in its parameters.

Model: ``y = X beta + u_group + e`` with ``u_g ~ N(0, sigma_between^2)`` shared by the points of one run and
``e ~ N(0, sigma_within^2)``. The variance ratio ``lam = sigma_between^2 / sigma_within^2`` is chosen by REML;
with one run it is 0 and the fit is ordinary least squares. Both laws of :mod:`calibration.law` are linear in
their parameters: the straight line (X = [1, x]) and the piecewise-linear law (X = hat functions of the knots).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize


@dataclass(frozen=True)
class GLS:
    """One GLS solve at a fixed variance ratio.

    beta : (p,) parameters; XtVX : (p, p) X' V^-1 X with V = I + lam Z Z' (in units of sigma_within^2);
    rVr : r' V^-1 r of the residual r = y - X beta; reml : the REML log-likelihood (up to a constant).
    """

    beta: np.ndarray
    XtVX: np.ndarray
    rVr: float
    reml: float


def group_indices(group: np.ndarray) -> list[np.ndarray]:
    """The point indices of each distinct group (run), in the order of ``np.unique(group)``."""
    return [np.flatnonzero(group == g) for g in np.unique(group)]


def gls(X: np.ndarray, y: np.ndarray, idx: list[np.ndarray], lam: float) -> GLS:
    """GLS of y on X (n, p) at variance ratio ``lam``; per group V_g^-1 = I - lam / (1 + lam n_g) 11'."""
    n, p = X.shape
    XtVX, XtVy = np.zeros((p, p)), np.zeros(p)
    for ii in idx:
        c = lam / (1 + lam * len(ii))
        Xg, yg = X[ii], y[ii]
        sx, sy = Xg.sum(0), yg.sum()
        XtVX += Xg.T @ Xg - c * np.outer(sx, sx)
        XtVy += Xg.T @ yg - c * sx * sy
    beta = np.linalg.solve(XtVX, XtVy)
    r = y - X @ beta
    rVr = sum(r[ii] @ r[ii] - lam / (1 + lam * len(ii)) * r[ii].sum() ** 2 for ii in idx)
    logdetV = sum(math.log1p(lam * len(ii)) for ii in idx)
    reml = -0.5 * ((n - p) * math.log(max(rVr, 1e-300)) + logdetV + np.linalg.slogdet(XtVX)[1])
    return GLS(beta=beta, XtVX=XtVX, rVr=float(rVr), reml=float(reml))


def reml_ratio(X: np.ndarray, y: np.ndarray, idx: list[np.ndarray]) -> float:
    """The REML variance ratio sigma_between^2 / sigma_within^2 (0 for one group, or when no better than 0)."""
    lam = 0.0
    if len(idx) > 1:
        res = optimize.minimize_scalar(lambda t: -gls(X, y, idx, math.exp(t)).reml, bounds=(-12, 8),
                                       method="bounded")
        if -res.fun > gls(X, y, idx, 0.0).reml:
            lam = math.exp(res.x)
        if lam < 1e-5:
            lam = 0.0
    return lam


def run_levels(r: np.ndarray, idx: list[np.ndarray], lam: float) -> np.ndarray:
    """The BLUP of each group's level u_g from the residuals r (n,) of the fixed part: (n_groups,)."""
    u = np.zeros(len(idx))
    for k, ii in enumerate(idx):
        u[k] = lam / (1 + lam * len(ii)) * r[ii].sum()
    return u


def whiten(idx: list[np.ndarray], lam: float, n: int, *arrays: np.ndarray) -> list[np.ndarray]:
    """Each array (n, ...) times V^-1/2, so that least squares on the results is the GLS problem.

    Per group V_g = I + lam 11', whose inverse square root is I - c 11' with c = (1 - 1/sqrt(1 + lam n_g)) / n_g.
    """
    out = [np.array(a, dtype=float, copy=True) for a in arrays]
    for ii in idx:
        ng = len(ii)
        c = (1.0 - 1.0 / math.sqrt(1.0 + lam * ng)) / ng
        for a in out:
            a[ii] -= c * a[ii].sum(0)
    return out


def reml_and_cov(X, y, idx, s2w: float, s2b: float):
    """REML log-likelihood at variances (s2w, s2b) and the GLS covariance (X' V^-1 X)^-1."""
    p = X.shape[1]
    XtVX, XtVy, logdet = np.zeros((p, p)), np.zeros(p), 0.0
    for ii in idx:
        ng = len(ii)
        c = s2b / (s2w + ng * s2b)
        Xg, yg = X[ii], y[ii]
        sx, sy = Xg.sum(0), yg.sum()
        XtVX += (Xg.T @ Xg - c * np.outer(sx, sx)) / s2w
        XtVy += (Xg.T @ yg - c * sx * sy) / s2w
        logdet += ng * math.log(s2w) + math.log1p(ng * s2b / s2w)
    beta = np.linalg.solve(XtVX, XtVy)
    r = y - X @ beta
    rVr = sum((r[ii] @ r[ii] - s2b / (s2w + len(ii) * s2b) * r[ii].sum() ** 2) / s2w for ii in idx)
    return -0.5 * (logdet + np.linalg.slogdet(XtVX)[1] + rVr), np.linalg.inv(XtVX)


def satterthwaite_dof(X, y, idx, s2w: float, s2b: float, contrasts: np.ndarray) -> np.ndarray:
    """Satterthwaite's degrees of freedom of var(c' beta) for each row c of ``contrasts`` (k, p): (k,).

    2 var^2 / (g' A g), with g the gradient of var(c' beta) in (s2w, s2b) and A the inverse REML information
    (both by central differences). Where the information cannot be inverted or g' A g <= 0, n - p.
    """
    C = np.atleast_2d(np.asarray(contrasts, dtype=float))
    fallback = np.full(len(C), float(len(y) - X.shape[1]))
    th = np.array([s2w, s2b])
    h = 1e-3 * th
    E = np.eye(2) * h
    ll = lambda t: reml_and_cov(X, y, idx, *t)[0]  # noqa: E731
    H = np.empty((2, 2))
    for i in range(2):
        for j in range(2):
            H[i, j] = (ll(th + E[i] + E[j]) - ll(th + E[i] - E[j]) - ll(th - E[i] + E[j])
                       + ll(th - E[i] - E[j])) / (4 * h[i] * h[j])
    try:
        A = np.linalg.inv(-H)
    except np.linalg.LinAlgError:
        return fallback
    cov0 = reml_and_cov(X, y, idx, *th)[1]
    covs = [(reml_and_cov(X, y, idx, *(th + E[i]))[1], reml_and_cov(X, y, idx, *(th - E[i]))[1]) for i in range(2)]
    out = fallback.copy()
    for k, c in enumerate(C):
        va = c @ cov0 @ c
        g = np.array([(c @ covs[i][0] @ c - c @ covs[i][1] @ c) / (2 * h[i]) for i in range(2)])
        denom = float(g @ A @ g)
        if denom > 0:
            out[k] = 2 * va ** 2 / denom
    return out
