"""fit: hand-computed lines, synthetic runs from a known law recovered within the stated intervals,
run-to-run scatter, outliers, the CLI writing the calibration file and the plot."""

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image
from scipy import stats

from calibration import Calibration, CalibrationError
from calibration.fit import fit_law, fit_runs
from calibration.plan import CouponSpec, plan_run
from calibration.run_file import Record, append_records, new_run_doc, write_new_run

H, D = 0.3, 0.3
S = math.sqrt(H / D ** 3)
WIDTHS = [0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0]
A_TRUE, B_TRUE = 0.46, 0.1


def synthetic_runs(tmp_path, rng, n_runs=3, within_deg=3.0, between_deg=2.0, a=A_TRUE, b=B_TRUE,
                   measured_width_sd_mm=None, corrupt=None):
    """Plan n_runs runs (8 widths x 2 directions) and record angles from the law plus noise."""
    paths = []
    for j in range(n_runs):
        path = tmp_path / f"run{j}.yaml"
        run = write_new_run(path, new_run_doc(run_id=f"r{j}", created="", widths_mm=WIDTHS,
                                              directions=("valley", "mountain"), replicates=1, h_mm=H, d_mm=D,
                                              marker_side_mm=20.0, slots=list(range(16))))
        u = rng.normal(0, math.radians(between_deg))
        recs = []
        for h in run.hinges:
            w = h.width_mm if measured_width_sd_mm is None else h.width_mm + rng.normal(0, measured_width_sd_mm)
            alpha = a + b * S * w + u + rng.normal(0, math.radians(within_deg))
            if corrupt and (j, h.id) in corrupt:
                alpha += math.radians(corrupt[(j, h.id)])
            sign = 1 if h.direction == "valley" else -1
            recs.append(Record(hinge=h.id, angle_rad=sign * alpha, source="synthetic", time="",
                               width_mm=None if measured_width_sd_mm is None else w))
        append_records(path, recs)
        paths.append(path)
    return paths


def test_exact_line_hand_computed():
    x = np.array([1.0, 2.0, 3.0, 4.0])
    fit = fit_law(x, 0.5 + 0.25 * x, np.zeros(4, int))
    assert fit.beta == pytest.approx([0.5, 0.25]) and fit.r2 == pytest.approx(1.0)
    assert fit.sigma_within_rad == pytest.approx(0, abs=1e-12) and fit.sigma_between_rad == 0.0


def test_one_run_is_ordinary_least_squares():
    rng = np.random.default_rng(5)
    x = np.linspace(0, 10, 30)
    y = 0.4 + 0.3 * x + rng.normal(0, 0.05, 30)
    fit = fit_law(x, y, np.zeros(30, int))
    coef, cov = np.polyfit(x, y, 1, cov=True)  # numpy's cov uses the same RSS / (n - 2)
    assert fit.beta == pytest.approx(coef[::-1])
    assert fit.cov[0, 0] == pytest.approx(cov[1, 1]) and fit.cov[1, 1] == pytest.approx(cov[0, 0])
    assert fit.dof == 28 and fit.dof_a == 28


def test_run_effect_known_by_hand():
    # two runs, same x, run 1 sits 0.2 above run 0, tiny residual wiggle: most variance is between runs
    x = np.tile([1.0, 2.0, 3.0, 4.0], 4)
    g = np.repeat([0, 1, 2, 3], 4)
    wiggle = np.tile([0.01, -0.01, -0.01, 0.01], 4)
    level = np.array([0.0, 0.2, -0.1, 0.15])[g]
    fit = fit_law(x, 1.0 + 0.5 * x + level + wiggle, g)
    assert fit.beta[1] == pytest.approx(0.5)  # slope from within runs, untouched by the levels
    assert fit.beta[0] == pytest.approx(1.0 + level.mean(), abs=1e-9)  # balanced design: mean of the run levels
    assert fit.sigma_between_rad == pytest.approx(np.std([0.0, 0.2, -0.1, 0.15], ddof=1), rel=0.05)
    assert fit.run_effects_rad == pytest.approx(np.array([0.0, 0.2, -0.1, 0.15]) - level.mean(), abs=2e-3)


def test_synthetic_runs_recovered_within_their_intervals(tmp_path, fab_main, capsys):
    paths = synthetic_runs(tmp_path, np.random.default_rng(11))
    out = tmp_path / "cal.yaml"
    capsys.readouterr()
    assert fab_main(["calibrate", "fit", *map(str, paths), "-o", str(out), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    lo, hi = res["ci95_a_rad"]
    assert lo < A_TRUE < hi and hi - lo < math.radians(10)
    lo, hi = res["ci95_b"]
    assert lo < B_TRUE < hi and hi - lo < 0.02
    assert res["r2"] > 0.95 and res["n_points"] == 48 and res["outliers"] == []
    assert 1.5 < res["sigma_within_deg"] < 4.5
    cal = Calibration.load(out)
    assert cal.source == "fit" and cal.range_width_mm == (0.5, 4.0) and len(cal.runs) == 3
    # the width for 90 degrees: the true law's width is inside the stated interval
    r = cal.width_for_angle(math.radians(90))
    true_w = (math.radians(90) - A_TRUE) / (B_TRUE * S)
    assert r.width_lo_mm < true_w < r.width_hi_mm
    img = Image.open(res["plot"])
    assert img.size == (1000, 820)


def test_interval_coverage_is_close_to_95_percent():
    """Over many synthetic calibrations (3 runs x 16 hinges, 3 deg within, 2 deg between), the stated 95 %
    intervals hold the true a and b about 95 % of the time."""
    rng = np.random.default_rng(2024)
    n, hits_a, hits_b = 300, 0, 0
    x = S * np.tile(np.repeat(WIDTHS, 2), 3)
    g = np.repeat([0, 1, 2], 16)
    for _ in range(n):
        y = A_TRUE + B_TRUE * x + rng.normal(0, math.radians(2), 3)[g] + rng.normal(0, math.radians(3), 48)
        f = fit_law(x, y, g)
        se = np.sqrt(np.diag(f.cov))
        hits_a += abs(f.beta[0] - A_TRUE) < stats.t.ppf(0.975, f.dof_a) * se[0]
        hits_b += abs(f.beta[1] - B_TRUE) < stats.t.ppf(0.975, f.dof) * se[1]
    assert 0.90 < hits_a / n < 0.99 and 0.92 < hits_b / n < 0.98


def test_between_run_scatter_is_estimated():
    rng = np.random.default_rng(7)
    x = S * np.tile(np.repeat(WIDTHS, 2), 40)
    g = np.repeat(np.arange(40), 16)
    y = A_TRUE + B_TRUE * x + rng.normal(0, math.radians(2), 40)[g] + rng.normal(0, math.radians(3), len(x))
    f = fit_law(x, y, g)
    assert math.degrees(f.sigma_between_rad) == pytest.approx(2.0, rel=0.3)
    assert math.degrees(f.sigma_within_rad) == pytest.approx(3.0, rel=0.1)


def test_gross_outlier_is_flagged_and_excluded(tmp_path):
    paths = synthetic_runs(tmp_path, np.random.default_rng(11), corrupt={(1, 5): 40.0})
    res = fit_runs(paths)
    assert [(o["run"], o["hinge"]) for o in res.outliers] == [(str(paths[1]), 5)]
    assert res.outliers[0]["excluded"] and res.calibration.n_points == 47
    lo, hi = res.ci95["b"]
    assert lo < B_TRUE < hi
    kept = fit_runs(paths, exclude_outliers=False)
    assert kept.calibration.n_points == 48 and kept.outliers[0]["excluded"] is False


def test_measured_widths_are_used_where_given(tmp_path):
    paths = synthetic_runs(tmp_path, np.random.default_rng(3), n_runs=1, within_deg=0.5, between_deg=0.0,
                           measured_width_sd_mm=0.15)
    res = fit_runs(paths)
    assert res.points.width_measured.all()
    assert res.calibration.b == pytest.approx(B_TRUE, rel=0.03)  # designed widths would blur it 0.15 mm


def test_fit_errors(tmp_path):
    p = tmp_path / "empty.yaml"
    plan_run(p, CouponSpec(widths_mm=(1, 2)), h_mm=H, d_mm=D)
    with pytest.raises(CalibrationError, match="no recorded angles"):
        fit_runs([p])
    q = tmp_path / "other.yaml"
    plan_run(q, CouponSpec(widths_mm=(1, 2)), h_mm=H, d_mm=0.2)
    append_records(q, [Record(hinge=0, angle_rad=0.6)])
    append_records(p, [Record(hinge=0, angle_rad=0.6)])
    with pytest.raises(CalibrationError, match="differ from"):
        fit_runs([p, q])
    with pytest.raises(CalibrationError, match="need at least 3 hinges at 2 or more widths"):
        fit_runs([p])


@settings(max_examples=100, deadline=None)
@given(w=st.floats(0.5, 4.0))
def test_width_of_angle_is_identity_for_a_fitted_calibration(tmp_path_factory, w):
    cal = _fitted_once(tmp_path_factory)
    assert cal.width_for_angle(cal.angle_rad(w)).width_mm == pytest.approx(w, rel=1e-9)
    r = cal.width_for_angle(cal.angle_rad(w))
    assert r.width_lo_mm < w < r.width_hi_mm


_CACHE = {}


def _fitted_once(factory):
    if "cal" not in _CACHE:
        _CACHE["cal"] = fit_runs(synthetic_runs(factory.mktemp("fit"), np.random.default_rng(1))).calibration
    return _CACHE["cal"]
