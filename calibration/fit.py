"""``fit``: the angle-width law from calibration runs by least squares, with a random effect between runs.

The linear law (the paper's form), for hinge i of run j:  alpha_ij = a + b * x_ij + u_j + e_ij,
x = sqrt(h/d^3) * L, u_j ~ N(0, sigma_between^2) (a run's oven, film batch...), e_ij ~ N(0, sigma_within^2). With
one run this is ordinary least squares; with several, generalized least squares with the variance ratio chosen by
REML. The monotone law replaces a + b x by a non-decreasing piecewise-linear f(L) from (0, 0)
(:mod:`calibration.monotone_fit`). Each point is one hinge: the mean |angle| of its records, at its measured width
if one was recorded (else the designed width). Outliers are flagged on residuals from the run's own level, scaled
by a robust (MAD) sigma.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from calibration.errors import CalibrationError
from calibration.law import Calibration, LawModel, Materials, today_utc
from calibration.mixed_model import gls, group_indices, reml_ratio, run_levels, satterthwaite_dof
from calibration.monotone_fit import MonotoneFit, default_knots, fit_monotone
from calibration.piecewise import evaluate, inverse_narrowest
from calibration.run_file import Run, load_run

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Points:
    """The data of a fit, one entry per measured hinge; arrays of shape (n,)."""

    run: np.ndarray  # int, index into runs
    hinge: np.ndarray  # int
    width_mm: np.ndarray
    angle_rad: np.ndarray  # |angle|, mean of the hinge's records
    width_measured: np.ndarray  # bool: width_mm is a measured printed width
    n_records: np.ndarray
    designed_width_mm: np.ndarray  # the width the coupon was designed with


@dataclass(frozen=True)
class LawFit:
    beta: np.ndarray  # (a_rad, b)
    cov: np.ndarray  # (2, 2)
    sigma_within_rad: float
    sigma_between_rad: float
    dof: int  # for b (and a without a run effect): n - 2
    run_effects_rad: np.ndarray  # (n_runs,) BLUP of u_j
    r2: float
    dof_a: float = 0.0  # for a: Satterthwaite's approximation when there is a run effect, else n - 2


@dataclass(frozen=True)
class FitResult:
    calibration: Calibration
    points: Points
    used: np.ndarray  # bool (n,): in the final fit
    outlier: np.ndarray  # bool (n,)
    conditional_residual_rad: np.ndarray  # (n,) alpha - (law(L) + u_run)
    run_effects_rad: np.ndarray
    ci95: dict
    outliers: tuple
    runs: tuple[str, ...]


def collect_points(runs: list[Run]) -> Points:
    rows = []
    for j, run in enumerate(runs):
        by_hinge: dict[int, list] = {}
        for r in run.records:
            by_hinge.setdefault(r.hinge, []).append(r)
        for hid in sorted(by_hinge):
            recs = by_hinge[hid]
            widths = [r.width_mm for r in recs if r.width_mm is not None]
            w = float(np.mean(widths)) if widths else run.hinge(hid).width_mm
            rows.append((j, hid, w, float(np.mean([abs(r.angle_rad) for r in recs])), bool(widths), len(recs),
                         run.hinge(hid).width_mm))
    if not rows:
        raise CalibrationError(f"{', '.join(r.path for r in runs)}: no recorded angles to fit; "
                               f"record some with `fab calibrate record` or `measure`")
    cols = list(zip(*rows))
    return Points(run=np.array(cols[0], int), hinge=np.array(cols[1], int), width_mm=np.array(cols[2], float),
                  angle_rad=np.array(cols[3], float), width_measured=np.array(cols[4], bool),
                  n_records=np.array(cols[5], int), designed_width_mm=np.array(cols[6], float))


def fit_law(x: np.ndarray, y: np.ndarray, group: np.ndarray) -> LawFit:
    """GLS/REML fit of y = a + b x + u_group + e.

    Parameters
    ----------
    x, y : (n,) float; group : (n,) int run index.
    """
    n = len(y)
    X = np.column_stack([np.ones(n), x])
    idx = group_indices(group)
    lam = reml_ratio(X, y, idx)
    g = gls(X, y, idx, lam)
    beta, XtVX, rVr = g.beta, g.XtVX, g.rVr
    s2 = rVr / (n - 2)
    cov = s2 * np.linalg.inv(XtVX)
    r = y - X @ beta
    u = run_levels(r, idx, lam)
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(r @ r) / ss_tot if ss_tot > 0 else float("nan")
    # b is learnt within runs: t with n - 2 degrees of freedom. a also carries the run-to-run scatter, which a
    # handful of runs estimates poorly: Satterthwaite's degrees of freedom for var(a) (simulated 95 % intervals
    # with 3 runs x 16 hinges: a covered 91 % with it against 89 % with n - 2; b 95 %).
    dof = n - 2
    dof_a = float(dof)
    if lam > 0.0:
        dof_a = float(min(dof, max(1.0, satterthwaite_dof(X, y, idx, s2, lam * s2, np.array([[1.0, 0.0]]))[0])))
    return LawFit(beta=beta, cov=cov, sigma_within_rad=math.sqrt(s2), sigma_between_rad=math.sqrt(lam * s2),
                  dof=dof, run_effects_rad=u, r2=r2, dof_a=dof_a)


def fit_runs(run_paths, *, model: str | LawModel = LawModel.LINEAR, knots_mm=None, exclude_outliers: bool = True,
             outlier_sigma: float = 3.5, rigid_below_rad: float = math.radians(3.0), label: str = "") -> FitResult:
    """Fit the law to the records of one or more run files (same h and d).

    Parameters
    ----------
    run_paths : paths of run files.
    model : "linear" (the paper's form, alpha = a + b sqrt(h/d^3) L) or "monotone" (non-decreasing piecewise
        linear from (0, 0), :func:`calibration.monotone_fit.fit_monotone`).
    knots_mm : (m,) knot widths of the monotone law, mm; default one knot per designed width of the runs.
    exclude_outliers, outlier_sigma : points whose residual from their run's level is beyond ``outlier_sigma``
        robust sigmas are flagged, and excluded unless ``exclude_outliers`` is False.
    rigid_below_rad : the rigid threshold recorded (lowered to the smallest calibrated angle if above it).

    Raises
    ------
    CalibrationError
        If runs differ in h or d, there are fewer than 3 points or 2 distinct widths, the linear slope is not
        positive, or (monotone) the knots do not suit the measured widths.
    """
    try:
        model = LawModel(model)
    except ValueError:
        raise CalibrationError(f"--model: expected linear or monotone, found {model!r}") from None
    runs = [load_run(p) for p in run_paths]
    h, d = runs[0].h_mm, runs[0].d_mm
    for r in runs[1:]:
        if (r.h_mm, r.d_mm) != (h, d):
            raise CalibrationError(f"{r.path}: h_mm {r.h_mm:g}, d_mm {r.d_mm:g} differ from {runs[0].path} "
                                   f"(h_mm {h:g}, d_mm {d:g}): fit each thickness pair separately")
    pts = collect_points(runs)
    s = math.sqrt(h / d ** 3)
    x = s * pts.width_mm
    if len(x) < 3 or len(np.unique(pts.width_mm)) < 2:
        raise CalibrationError(f"{len(x)} measured hinges at {len(np.unique(pts.width_mm))} width(s): need at least "
                               f"3 hinges at 2 or more widths to fit a line")
    if model is LawModel.LINEAR:
        def fitted(used):
            fit = fit_law(x[used], pts.angle_rad[used], pts.run[used])
            return fit, fit.beta[0] + fit.beta[1] * x
    else:
        def fitted(used):
            kn = (default_knots(pts.width_mm[used], pts.designed_width_mm[used]) if knots_mm is None
                  else np.asarray(knots_mm, dtype=float))
            fit = fit_monotone(pts.width_mm[used], pts.angle_rad[used], pts.run[used], kn)
            return fit, evaluate(fit.knots_width_mm, fit.knots_angle_rad, pts.width_mm)
    used = np.ones(len(x), bool)
    outlier = np.zeros(len(x), bool)
    for _ in range(10):
        fit, law_at = fitted(used)
        u_of = _run_effects(fit, pts.run, used)
        cres = pts.angle_rad - (law_at + u_of)
        med = np.median(cres[used])
        mad = 1.4826 * np.median(np.abs(cres[used] - med))
        scale = max(mad, 0.5 * fit.sigma_within_rad, 1e-9)
        new = np.abs(cres - med) > outlier_sigma * scale
        if np.array_equal(new, outlier):
            break
        outlier = new
        if not exclude_outliers:
            break
        if (~outlier).sum() < 3:
            raise CalibrationError("too many outliers: fewer than 3 hinges left; check the records")
        used = ~outlier
    wlo, whi = float(pts.width_mm[used].min()), float(pts.width_mm[used].max())
    if model is LawModel.LINEAR:
        law, ci, whi, dof = _linear_law(fit, s, wlo, whi)
    else:
        law, ci, whi, dof = _monotone_law(fit, wlo, whi)
    m0 = runs[0].meta
    mats = Materials(film=_str(m0.get("film")), resin=_str(m0.get("resin")),
                     exposure_s=_num(m0.get("exposure_s")), oven_temp_c=_num(m0.get("oven_temp_c")),
                     oven_time_s=_num(m0.get("oven_time_s")))
    for r in runs[1:]:
        for k in ("film", "resin", "exposure_s", "oven_temp_c", "oven_time_s"):
            if r.meta.get(k) != m0.get(k):
                log.warning("%s: %s is %r, %s has %r; the calibration records the first", r.path, k,
                            r.meta.get(k), runs[0].path, m0.get(k))
    kw = {}
    if m0.get("h_measures"):
        kw["h_measures"] = str(m0["h_measures"])
    if m0.get("d_measures"):
        kw["d_measures"] = str(m0["d_measures"])
    probe = Calibration(**law, h_mm=h, d_mm=d, range_width_mm=(wlo, whi), rigid_below_rad=0.0)
    cal = Calibration(
        **law, h_mm=h, d_mm=d, range_width_mm=(wlo, whi),
        sigma_within_rad=fit.sigma_within_rad, sigma_between_rad=fit.sigma_between_rad,
        dof=dof, r2=fit.r2, n_points=int(used.sum()), rigid_below_rad=min(rigid_below_rad, probe.range_angle_rad[0]),
        label=label or (f"{'' if model is LawModel.LINEAR else 'monotone '}fit of {len(runs)} run(s): "
                        f"{', '.join(r.run_id for r in runs)}"),
        source="fit", materials=mats, runs=tuple(r.path for r in runs), date=today_utc(),
        notes=(f"{int(used.sum())} hinges used, {int(outlier.sum())} flagged outliers"
               f" ({'excluded' if exclude_outliers else 'kept'}); widths measured for "
               f"{int(pts.width_measured[used].sum())} of them, designed otherwise"),
        **kw)
    outliers = tuple({"run": runs[pts.run[i]].path, "hinge": int(pts.hinge[i]), "width_mm": float(pts.width_mm[i]),
                      "angle_deg": math.degrees(pts.angle_rad[i]), "residual_deg": math.degrees(cres[i]),
                      "excluded": bool(not used[i])} for i in np.flatnonzero(outlier))
    for o in outliers:
        log.warning("outlier: %s hinge %d (%.2f mm, %.1f deg): residual %.1f deg%s", o["run"], o["hinge"],
                    o["width_mm"], o["angle_deg"], o["residual_deg"], " (excluded)" if o["excluded"] else "")
    return FitResult(calibration=cal, points=pts, used=used, outlier=outlier, conditional_residual_rad=cres,
                     run_effects_rad=_run_effects(fit, np.arange(len(runs)), np.ones(len(runs), bool),
                                                  groups_from=pts.run[used]),
                     ci95=ci, outliers=outliers, runs=tuple(r.path for r in runs))


def _linear_law(fit: LawFit, s: float, wlo: float, whi: float):
    """The linear law's Calibration fields, its 95 % intervals, the range's high end and the file's dof."""
    a, b = float(fit.beta[0]), float(fit.beta[1])
    if b <= 0:
        raise CalibrationError(f"fitted slope b = {b:.4g} is not positive: the angles do not grow with width; "
                               f"check the records and widths")
    qa, qb = stats.t.ppf(0.975, fit.dof_a), stats.t.ppf(0.975, fit.dof)
    se = np.sqrt(np.diag(fit.cov))
    ci = {"a_rad": [a - qa * se[0], a + qa * se[0]], "b": [b - qb * se[1], b + qb * se[1]],
          "dof_a": fit.dof_a, "dof_b": fit.dof, "se_a_rad": float(se[0]), "se_b": float(se[1])}
    if a + b * s * whi > math.pi:
        whi = (math.pi - a) / (b * s)
        log.warning("the fit folds past 180 degrees inside the data; calibrated range cut at %.3f mm", whi)
    law = dict(model=LawModel.LINEAR, a_rad=a, b=b, covariance=tuple(tuple(float(v) for v in row) for row in fit.cov))
    return law, ci, whi, max(1, int(math.floor(fit.dof_a)))  # width intervals carry a's run-to-run uncertainty


def _monotone_law(fit: MonotoneFit, wlo: float, whi: float):
    """The monotone law's Calibration fields, its knots' 95 % intervals, the range's high end and the file's dof."""
    kw, ka = fit.knots_width_mm, fit.knots_angle_rad
    se = np.sqrt(np.maximum(np.diag(fit.cov), 0.0))
    q = stats.t.ppf(0.975, fit.dof_knots)
    ci = {"knots_width_mm": kw.tolist(), "knots_angle_rad": [[float(a - t * e), float(a + t * e)]
                                                             for a, t, e in zip(ka, q, se)],
          "se_knots_rad": se.tolist(), "dof_knots": fit.dof_knots.tolist(), "dof_residual": fit.dof_residual,
          "merged": fit.merged.tolist()}
    if float(evaluate(kw, ka, whi)) > math.pi:
        whi = float(inverse_narrowest(kw, ka, np.array([math.pi]))[0][0])
        log.warning("the fit folds past 180 degrees inside the data; calibrated range cut at %.3f mm", whi)
    if fit.merged.any():
        log.warning("the angles do not rise between some knots (%s mm): the monotone law is flat there",
                    ", ".join(f"{kw[i - 1]:g}-{kw[i]:g}" for i in np.flatnonzero(fit.merged)))
    law = dict(model=LawModel.MONOTONE, knots_width_mm=tuple(kw.tolist()), knots_angle_rad=tuple(ka.tolist()),
               knots_covariance=tuple(tuple(float(v) for v in row) for row in fit.cov))
    # width intervals carry the run-to-run uncertainty: the smallest of the knots' degrees of freedom
    return law, ci, whi, max(1, int(math.floor(fit.dof_knots[1:].min())))


def _run_effects(fit: LawFit, run_idx: np.ndarray, used: np.ndarray, groups_from=None) -> np.ndarray:
    """The fitted run effect for each entry of run_idx (0 for runs with no used point)."""
    groups = np.unique(groups_from if groups_from is not None else run_idx[used])
    table = dict(zip(groups.tolist(), fit.run_effects_rad.tolist()))
    return np.array([table.get(int(j), 0.0) for j in run_idx])


def _str(v):
    return None if v is None else str(v)


def _num(v):
    return None if v is None else float(v)
