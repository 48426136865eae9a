"""The monotone law: piecewise-linear arithmetic by hand, the constrained fit against hand-pooled values and numpy's
least squares, a synthetic lab whose coupons reach small folds, the inverse and monotonicity over the range
(hypothesis), uncertainty against replicates and runs, interval coverage, and the linear default unchanged."""

import math
import pathlib

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose
from scipy import stats

from calibration import Calibration, CalibrationError, LawModel
from calibration.fit import fit_runs
from calibration.monotone_fit import default_knots, fit_monotone
from calibration.piecewise import evaluate, hat_basis, inverse_narrowest

from synthetic_lab import WIDTHS_MM, narrow_runs, true_angle_rad

EXAMPLES = pathlib.Path(__file__).resolve().parents[2] / "examples" / "calibration"
PAPER_MIN_DEG = 31.13  # the paper's fit at its assumed 0.25 mm: 0.46 + 0.25 / 3 rad


# ------------------------------------------------------------------ piecewise-linear arithmetic
def test_piecewise_law_by_hand():
    kw, ky = [0.0, 1.0, 2.0, 4.0], [0.0, 0.5, 0.5, 1.5]
    assert_allclose(evaluate(kw, ky, [0.0, 0.5, 1.0, 1.5, 3.0, 4.0]), [0.0, 0.25, 0.5, 0.5, 1.0, 1.5])
    assert_allclose(evaluate(kw, ky, [-1.0, 5.0]), [-0.5, 2.0])  # end segments continue
    B = hat_basis(kw, [0.5, 3.0, 5.0])
    assert_allclose(B, [[0.5, 0.5, 0, 0], [0, 0, 0.5, 0.5], [0, 0, -0.5, 1.5]])
    assert_allclose(B @ ky, evaluate(kw, ky, [0.5, 3.0, 5.0]))
    w, seg = inverse_narrowest(kw, ky, np.array([0.0, 0.25, 0.5, 1.0, 1.5, 2.0]))
    # 0.5 is reached over the whole flat stretch 1-2 mm: the narrowest width, on the segment rising to it
    assert_allclose(w, [0.0, 0.5, 1.0, 3.0, 4.0, 5.0])
    assert list(seg) == [0, 0, 0, 2, 2, 2]
    w, _ = inverse_narrowest([0.0, 1.0, 2.0], [0.0, 1.0, 1.0], np.array([1.5]))
    assert w[0] == math.inf  # above a flat end: never reached


# ------------------------------------------------------------------ the fit
def test_constraint_pools_a_decreasing_pair_by_hand():
    # one run, two hinges at each knot: means 0.5, 1.0, 0.9 rise then fall; the order constraint pools the last
    # two into their mean 0.95 (equal weights), and the merged knots share one value and one variance
    w = np.array([1.0, 1.0, 2.0, 2.0, 3.0, 3.0])
    y = np.array([0.5, 0.5, 1.0, 1.0, 0.9, 0.9])
    f = fit_monotone(w, y, np.zeros(6, int), [1.0, 2.0, 3.0])
    assert_allclose(f.knots_angle_rad, [0.0, 0.5, 0.95, 0.95], atol=1e-12)
    assert list(f.merged) == [False, False, False, True]
    s2 = 4 * 0.05 ** 2 / (6 - 2)  # residuals 0, 0, +-0.05 x 4; two free values
    assert f.sigma_within_rad == pytest.approx(math.sqrt(s2))
    assert f.dof_residual == 4
    assert_allclose(f.cov, [[0, 0, 0, 0], [0, s2 / 2, 0, 0], [0, 0, s2 / 4, s2 / 4], [0, 0, s2 / 4, s2 / 4]],
                    atol=1e-15)


def test_unconstrained_fit_is_least_squares_on_the_hat_basis():
    rng = np.random.default_rng(3)
    w = rng.uniform(0.05, 6.0, 60)
    y = true_angle_rad(w) + rng.normal(0, 0.03, 60)
    knots = [0.3, 1.0, 2.0, 4.0, 6.0]
    f = fit_monotone(w, y, np.zeros(60, int), knots)
    X = hat_basis([0.0, *knots], w)[:, 1:]
    coef, rss, *_ = np.linalg.lstsq(X, y, rcond=None)
    assert not f.merged.any()
    assert_allclose(f.knots_angle_rad[1:], coef, rtol=1e-10)
    s2 = rss[0] / (60 - 5)
    assert_allclose(f.cov[1:, 1:], s2 * np.linalg.inv(X.T @ X), rtol=1e-8)
    assert f.sigma_between_rad == 0.0 and list(f.dof_knots) == [55.0] * 6


def test_default_knots_are_the_designed_widths_or_their_measured_means():
    designed = np.array([0.1, 0.1, 0.5, 0.5, 2.0])
    assert list(default_knots(designed, designed)) == [0.1, 0.5, 2.0]
    measured = np.array([0.11, 0.13, 0.5, 0.52, 1.9])
    assert_allclose(default_knots(measured, designed), [0.12, 0.51, 1.9])


def test_knots_the_data_cannot_fix_are_refused():
    w = np.repeat([0.5, 1.0, 2.0], 3)
    y = true_angle_rad(w)
    with pytest.raises(CalibrationError, match=r"knot 3 mm: no measured hinge between 2 and 4 mm fixes it"):
        fit_monotone(w, y, np.zeros(9, int), [0.5, 1.0, 2.0, 3.0, 4.0])
    with pytest.raises(CalibrationError, match=r"knot 4 mm: no measured hinge above 2 mm fixes it"):
        fit_monotone(w, y, np.zeros(9, int), [0.5, 1.0, 2.0, 4.0])
    with pytest.raises(CalibrationError, match="positive and increasing"):
        fit_monotone(w, y, np.zeros(9, int), [1.0, 0.5])
    with pytest.raises(CalibrationError, match="more hinges than knots"):
        fit_monotone(w[:3], y[:3], np.zeros(3, int), [0.5, 1.0, 2.0])


# ------------------------------------------------------------------ a lab whose coupons measure narrow hinges
_LAB = {}


def narrow_lab(factory):
    """3 runs x 12 widths (0.05-8 mm) x 2 directions x 3 replicates, 3 deg within and 2 deg between runs."""
    if "paths" not in _LAB:
        paths = narrow_runs(factory.mktemp("narrow"), seed=5)
        _LAB.update(paths=paths, monotone=fit_runs(paths, model="monotone"), linear=fit_runs(paths))
    return _LAB


def test_the_monotone_fit_reaches_the_small_folds_the_linear_cannot(tmp_path_factory):
    lab = narrow_lab(tmp_path_factory)
    mono, lin = lab["monotone"].calibration, lab["linear"].calibration
    assert mono.model is LawModel.MONOTONE and lin.model is LawModel.LINEAR
    assert mono.knots_width_mm == (0.0, *WIDTHS_MM) and mono.range_width_mm == (0.05, 8.0)
    lo_deg = math.degrees(mono.range_angle_rad[0])
    assert lo_deg < 8.0 < PAPER_MIN_DEG  # the true law folds 4.6 degrees at 0.05 mm
    assert math.degrees(lin.range_angle_rad[0]) > lo_deg + 8.0  # the line's intercept stays far above
    # the knots hold the true law within their 95 % intervals (a few misses at 95 % are expected)
    ci = np.array(lab["monotone"].ci95["knots_angle_rad"])[1:]
    truth = true_angle_rad(WIDTHS_MM)
    assert ((ci[:, 0] < truth) & (truth < ci[:, 1])).sum() >= 10
    # the reachable set says so: one pixel folds a few degrees, and a 15 degree fold is printable
    reach = mono.reachable_set(0.05)
    assert reach.width_px[0] == 1 and math.degrees(reach.quantized_angles_rad[0]) < 8.0
    assert reach.dead_band_rad[1] == mono.range_angle_rad[0]
    assert reach.reachable(math.radians(15)) and not Calibration.paper_default().reachable_set(0.05).reachable(
        math.radians(15))
    assert mono.width_for_angle(math.radians(15)).status == "ok"


def test_monotone_law_is_monotone_everywhere(tmp_path_factory):
    cal = narrow_lab(tmp_path_factory)["monotone"].calibration
    w = np.concatenate([np.linspace(-1.0, 12.0, 20001), np.array(cal.knots_width_mm)])
    w.sort()
    assert np.all(np.diff(cal.angle_rad(w)) >= 0)
    ang = np.linspace(*cal.range_angle_rad, 5001)
    assert np.all(np.diff(cal.widths_for_angles(ang).width_mm) >= 0)


@settings(max_examples=200, deadline=None)
@given(w=st.floats(0.05, 8.0), v=st.floats(-2.0, 12.0))
def test_width_of_angle_of_width_is_width_over_the_range(tmp_path_factory, w, v):
    cal = narrow_lab(tmp_path_factory)["monotone"].calibration
    r = cal.width_for_angle(cal.angle_rad(w))
    assert r.status == "ok" and r.width_mm == pytest.approx(w, rel=1e-9, abs=1e-12)
    assert r.width_lo_mm < w < r.width_hi_mm
    lo, hi = sorted((w, v))
    assert cal.angle_rad(lo) <= cal.angle_rad(hi)


def test_flat_stretch_inverts_to_its_narrowest_width():
    cal = Calibration(model="monotone", knots_width_mm=(0.0, 1.0, 2.0, 3.0), knots_angle_rad=(0.0, 0.5, 0.95, 0.95),
                      h_mm=0.3, d_mm=0.3, range_width_mm=(1.0, 3.0), dof=4,
                      knots_covariance=((0, 0, 0, 0), (0, 1e-4, 0, 0), (0, 0, 4e-4, 4e-4), (0, 0, 4e-4, 4e-4)))
    r = cal.width_for_angle(0.95)
    assert r.width_mm == 2.0
    sd = math.sqrt(4e-4) / 0.45  # the slope of the segment rising to the flat stretch
    assert r.width_hi_mm - r.width_mm == pytest.approx(stats.t.ppf(0.975, 4) * sd)
    assert cal.angle_rad(2.5) == 0.95 and cal.width_for_angle(cal.angle_rad(2.5)).width_mm == 2.0
    assert list(cal.reachable_set(0.5).width_px) == [2, 3, 4]  # 5 and 6 px fold no more than 4 px: dropped


def _knot_se(rng, n_runs, replicates, between_deg):
    """Mean standard error of the knots fitted to one synthetic lab (12 widths x 2 directions, 3 deg within)."""
    W = np.array(WIDTHS_MM)
    w = np.tile(np.repeat(W, 2 * replicates), n_runs)
    g = np.repeat(np.arange(n_runs), 24 * replicates)
    y = np.abs(true_angle_rad(w) + rng.normal(0, math.radians(between_deg), n_runs)[g]
               + rng.normal(0, math.radians(3), len(w)))
    return float(np.sqrt(np.diag(fit_monotone(w, y, g, W).cov)[1:]).mean())


def test_uncertainty_shrinks_with_replicates_and_with_runs():
    rng = np.random.default_rng(11)
    # one run, no run-to-run scatter: 4 replicates instead of 1 halve the standard error (1/sqrt(4)); the median
    # over 20 labs, as sigma_within itself is estimated from 12 degrees of freedom with one replicate
    ratio = np.median([_knot_se(rng, 1, 4, 0.0) / _knot_se(rng, 1, 1, 0.0) for _ in range(20)])
    assert 0.42 < ratio < 0.65
    # with 2 degrees of run-to-run scatter, 9 runs instead of 3 shrink it by about 1/sqrt(3)
    ratio = np.median([_knot_se(rng, 9, 1, 2.0) / _knot_se(rng, 3, 1, 2.0) for _ in range(20)])
    assert 0.45 < ratio < 0.75


def test_more_replicates_shrink_the_fitted_files_uncertainty(tmp_path):
    """The same end to end through run files and fit_runs: one run of 4 replicates against one of 1."""
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    se = [np.sqrt(np.diag(fit_runs(narrow_runs(tmp_path / sub, seed=1, n_runs=1, replicates=r, between_deg=0.0),
                                   model="monotone").calibration.knots_covariance))[1:] for sub, r in (("a", 1),
                                                                                                       ("b", 4))]
    assert np.all(se[1] < 0.7 * se[0])


def test_knot_intervals_cover_the_true_law():
    """Over many synthetic labs (5 runs x 12 widths x 2 directions, 3 deg within, 2 deg between), the stated
    95 % intervals of the knots hold the true law about 95 % of the time."""
    rng = np.random.default_rng(2026)
    W = np.array(WIDTHS_MM)
    w = np.tile(np.repeat(W, 2), 5)
    g = np.repeat(np.arange(5), 24)
    hits = []
    for _ in range(150):
        y = np.abs(true_angle_rad(w) + rng.normal(0, math.radians(2), 5)[g] + rng.normal(0, math.radians(3), len(w)))
        f = fit_monotone(w, y, g, W)
        q = stats.t.ppf(0.975, f.dof_knots[1:])
        hits.append(np.abs(f.knots_angle_rad[1:] - true_angle_rad(W)) < q * np.sqrt(np.diag(f.cov)[1:]))
    assert 0.91 < np.mean(hits) < 0.99


# ------------------------------------------------------------------ the file, its identity
def test_monotone_file_round_trip_keeps_law_and_sha256(tmp_path_factory, tmp_path):
    cal = narrow_lab(tmp_path_factory)["monotone"].calibration
    p = tmp_path / "cal.yaml"
    cal.save(p)
    d = yaml.safe_load(p.read_text())
    assert d["schema_version"] == 2 and d["model"] == "monotone" and "a_rad" not in d
    back = Calibration.load(p)
    assert back == cal and back.sha256 == cal.sha256
    assert cal.replace(notes="re-baked", label="x", date="").sha256 == cal.sha256  # descriptive entries: same
    assert cal.replace(rigid_below_rad=math.radians(2)).sha256 != cal.sha256
    assert cal.replace(sigma_within_rad=cal.sigma_within_rad * 1.01).sha256 != cal.sha256


def test_sha256_is_of_the_documented_canonical_json():
    import hashlib
    import json

    cal = Calibration.paper_default()
    doc = {"kind": "fab4d-calibration", "model": "linear", "a_rad": 0.46, "b": 0.1,
           "covariance": [[0.0, 0.0], [0.0, 0.0]], "h_mm": 0.3, "d_mm": 0.3, "range_width_mm": [0.25, 8.0],
           "rigid_below_deg": 3.0, "sigma_within_rad": 0.0, "sigma_between_rad": 0.0, "dof": None}
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"))
    assert cal.sha256 == hashlib.sha256(text.encode()).hexdigest()
    assert cal.replace(h_mm=0.25).sha256 != cal.sha256  # h enters the linear law


def test_older_linear_files_load_unchanged(tmp_path):
    src = EXAMPLES / "example-calibration.yaml"
    cal = Calibration.load(src)
    assert cal.model is LawModel.LINEAR and cal.knots_width_mm == ()
    p = tmp_path / "again.yaml"
    cal.save(p)
    assert p.read_bytes() == src.read_bytes()  # a linear calibration is still written as schema 1, byte for byte


def test_linear_default_is_unchanged_on_the_example_runs():
    shipped = Calibration.load(EXAMPLES / "example-calibration.yaml")
    runs = [EXAMPLES / "example-run1.yaml", EXAMPLES / "example-run2.yaml"]
    refit = fit_runs(runs).calibration
    assert refit.model is LawModel.LINEAR
    assert refit.a_rad == pytest.approx(shipped.a_rad, abs=1e-12) and refit.b == pytest.approx(shipped.b, abs=1e-12)
    assert_allclose(refit.covariance, shipped.covariance, rtol=1e-12)
    assert refit.sha256 == shipped.sha256


def test_the_monotone_example_is_the_synthetic_lab_and_refits_to_its_file(tmp_path):
    runs = [EXAMPLES / f"example-narrow-run{j}.yaml" for j in (1, 2, 3)]
    regenerated = narrow_runs(tmp_path, seed=2026, replicates=1, prefix="example-narrow-run")
    from calibration.run_file import load_run

    for shipped, again in zip(runs, regenerated):
        assert [r.angle_rad for r in load_run(shipped).records] == [r.angle_rad for r in load_run(again).records]
    cal = Calibration.load(EXAMPLES / "example-monotone-calibration.yaml")
    refit = fit_runs(runs, model="monotone").calibration
    assert_allclose(refit.knots_angle_rad, cal.knots_angle_rad, rtol=1e-12, atol=1e-15)
    assert refit.sha256 == cal.sha256
    assert math.degrees(cal.reachable_set(0.05).quantized_angles_rad[0]) < 6.0


def _monotone_doc():
    return yaml.safe_load((EXAMPLES / "example-monotone-calibration.yaml").read_text())


@pytest.mark.parametrize("mutate, pattern", [
    (lambda d: d.update(model="monotnoe"), r"model: expected linear or monotone, found 'monotnoe'"),
    (lambda d: d["knots_angle_rad"].__setitem__(3, 0.01), r"knots_angle_rad\[3\] 0.01 is below knots_angle_rad\[2\]"),
    (lambda d: d["knots_width_mm"].__setitem__(0, 0.02), r"the first knot must be the origin"),
    (lambda d: d["knots_width_mm"].__setitem__(2, 0.01), r"knots_width_mm: expected strictly increasing"),
    (lambda d: d["knots_width_mm"].pop(), r"same length"),
    (lambda d: d.update(knots_covariance=[[0.0]]), r"knots_covariance: expected a 13x13 nested list .*, found 1 rows"),
    (lambda d: d.update(a_rad=0.4), r"unknown key 'a_rad'"),
    (lambda d: d.pop("knots_angle_rad"), r"missing key 'knots_angle_rad'"),
    (lambda d: d.update(range_angle_deg=[3.0, 160.0]), r"range_angle_deg .* does not match .* fix the knots"),
])
def test_bad_monotone_files_give_one_clear_line(tmp_path, mutate, pattern):
    d = _monotone_doc()
    mutate(d)
    p = tmp_path / "cal.yaml"
    p.write_text(yaml.safe_dump(d))
    with pytest.raises(CalibrationError, match=pattern) as e:
        Calibration.load(p)
    assert str(p) in str(e.value) and "\n" not in str(e.value)


# ------------------------------------------------------------------ the reachable set
def test_paper_reachable_set_by_hand():
    r = Calibration.paper_default().reachable_set(0.05)
    # h = d = 0.3: slope 1/3 rad per mm; 0.25-8 mm is 5-160 whole pixels of 0.05 mm
    assert r.width_px[0] == 5 and r.width_px[-1] == 160 and len(r.width_px) == 156
    assert_allclose(r.width_mm, r.width_px * 0.05)
    assert_allclose(r.quantized_angles_rad, 0.46 + r.width_px * 0.05 / 3)
    assert r.alpha_min_rad == pytest.approx(0.46 + 0.25 / 3) and r.alpha_max_rad == pytest.approx(0.46 + 8 / 3)
    assert math.degrees(r.alpha_min_rad) == pytest.approx(PAPER_MIN_DEG, abs=0.005)
    assert r.dead_band_rad == (math.radians(3.0), r.alpha_min_rad) and r.model == "linear"
    assert r.calibration_sha256 == Calibration.paper_default().sha256
    assert list(r.reachable(np.radians([0.0, 2.9, 3.1, 20.0, 31.2, -90.0, 179.0, 179.5]))) == [
        True, True, False, False, True, True, True, False]
    q5, q6 = r.quantized_angles_rad[:2]
    assert_allclose(r.nearest_printable([0.01, -0.3, q5 + 0.001, -(q5 + q6) / 2 + 1e-9, 10.0]),
                    [0.0, -q5, q5, -q5, r.quantized_angles_rad[-1]])
    with pytest.raises(ValueError):
        r.quantized_angles_rad[0] = 0.0
    with pytest.raises(CalibrationError, match="pitch_mm"):
        Calibration.paper_default().reachable_set(0.0)


@pytest.mark.parametrize("which", ["paper", "monotone"])
def test_quantized_angles_are_printed_exactly(which):
    cal = (Calibration.paper_default() if which == "paper"
           else Calibration.load(EXAMPLES / "example-monotone-calibration.yaml"))
    r = cal.reachable_set(0.05)
    res = cal.widths_for_angles(r.quantized_angles_rad, pitch_mm=0.05)
    assert np.all(res.status == "ok")
    assert_allclose(res.quantized_width_mm, r.width_mm, rtol=0, atol=1e-12)
    assert np.array_equal(res.realized_angle_rad, r.quantized_angles_rad)
    assert_allclose(r.angle_sd_rad, cal.angle_sd_rad(r.width_mm))


def test_fab_hinge_widths_works_with_a_monotone_calibration():
    from fab.errors import FabError
    from fab.hinge_widths import hinge_widths

    cal = Calibration.load(EXAMPLES / "example-monotone-calibration.yaml")
    r = cal.reachable_set(0.05)
    a = np.concatenate([r.quantized_angles_rad[::7], -r.quantized_angles_rad[3::11], [0.01]])
    w = hinge_widths(cal, a, np.full(len(a), 0.05))
    assert list(w.status[:-1]) == ["ok"] * (len(a) - 1) and w.status[-1] == "rigid"
    assert np.array_equal(w.realized_angle_rad[:-1], a[:-1]) and not w.unreachable.any()
    with pytest.raises(FabError, match=r"hinge 1 \(3.5 deg\)"):  # the dead band, 3-4.45 degrees
        hinge_widths(cal, np.radians([10.0, 3.5]), np.full(2, 0.05))


# ------------------------------------------------------------------ the CLI
def test_cli_fit_model_monotone_end_to_end(tmp_path, fab_main, capsys):
    import json

    from PIL import Image

    paths = narrow_runs(tmp_path, seed=7, n_runs=3, replicates=1)
    out = tmp_path / "cal.yaml"
    capsys.readouterr()
    assert fab_main(["calibrate", "fit", *map(str, paths), "--model", "monotone", "-o", str(out), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    cal = Calibration.load(out)
    assert res["model"] == "monotone" and res["sha256"] == cal.sha256 and res["calibration_file"] == str(out)
    assert [k["width_mm"] for k in res["knots"]] == [0.0, *WIDTHS_MM]
    assert all(k["ci95_deg"][0] < k["angle_deg"] < k["ci95_deg"][1] for k in res["knots"][1:])
    assert res["range_angle_deg"][0] < 8.0 and res["n_points"] + len(res["outliers"]) == 72
    assert cal.model is LawModel.MONOTONE and len(cal.runs) == 3
    assert Image.open(res["plot"]).size == (1000, 820)
    # the human output lists the knots; the width of a 10 degree fold is printable with this calibration only
    assert fab_main(["calibrate", "fit", *map(str, paths), "--model", "monotone", "-o", str(tmp_path / "b.yaml")]) == 0
    human = capsys.readouterr().out
    assert "monotone law, knots" in human and "sha256" in human and f"wrote {tmp_path / 'b.yaml'}" in human
    assert fab_main(["calibrate", "width", "--calibration", str(out), "--angle-deg", "10", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["status"] == "ok"
    assert fab_main(["calibrate", "width", "--calibration", "paper", "--angle-deg", "10"]) == 1
    capsys.readouterr()
    # explicit knots
    assert fab_main(["calibrate", "fit", *map(str, paths), "--model", "monotone", "--knots-mm", "0.1,0.5,2,8",
                     "-o", str(tmp_path / "k.yaml"), "--json"]) == 0
    k = Calibration.load(tmp_path / "k.yaml")
    assert k.knots_width_mm == (0.0, 0.1, 0.5, 2.0, 8.0)
    # below 3 degrees at 0.05 mm: the rigid threshold is the smallest calibrated angle, which stays a fold
    assert k.rigid_below_rad == k.range_angle_rad[0] < math.radians(3)
    assert k.width_for_angle(k.range_angle_rad[0]).status == "ok"
    capsys.readouterr()


def test_cli_fit_linear_stays_the_default(tmp_path, fab_main, capsys):
    import json

    runs = [EXAMPLES / "example-run1.yaml", EXAMPLES / "example-run2.yaml"]
    out = tmp_path / "cal.yaml"
    capsys.readouterr()
    assert fab_main(["calibrate", "fit", *map(str, runs), "-o", str(out), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    shipped = Calibration.load(EXAMPLES / "example-calibration.yaml")
    assert res["model"] == "linear" and res["a_rad"] == shipped.a_rad and res["b"] == shipped.b
    assert res["sha256"] == shipped.sha256 and yaml.safe_load(out.read_text())["schema_version"] == 1


@pytest.mark.parametrize("extra, message", [
    (["--knots-mm", "0.5,1"], "--knots-mm: knots belong to the monotone law; add --model monotone"),
    (["--model", "monotone", "--knots-mm", "0.5,x"], "--knots-mm: expected numbers separated by commas"),
    (["--model", "monotone", "--knots-mm", "0.5,9,12"], "knot 12 mm: no measured hinge above 9 mm fixes it"),
])
def test_cli_fit_bad_knots_one_line_exit_1(tmp_path, fab_main, capsys, extra, message):
    paths = narrow_runs(tmp_path, seed=3, n_runs=1, replicates=1)
    out = tmp_path / "cal.yaml"
    capsys.readouterr()
    assert fab_main(["calibrate", "fit", *map(str, paths), "-o", str(out), *extra]) == 1
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not out.exists() and not (tmp_path / "cal.png").exists()


def test_cli_fit_unknown_model_is_a_usage_error(tmp_path, fab_main, capsys):
    with pytest.raises(SystemExit) as e:
        fab_main(["calibrate", "fit", str(EXAMPLES / "example-run1.yaml"), "--model", "spline", "-o",
                  str(tmp_path / "c.yaml")])
    assert e.value.code == 2


def test_plan_a_coupon_with_a_monotone_law_uses_its_angles(tmp_path):
    from calibration.plan import CouponSpec, plan_run

    cal = Calibration.load(EXAMPLES / "example-monotone-calibration.yaml")
    res = plan_run(tmp_path / "run.yaml", CouponSpec(widths_mm=(0.05, 0.5, 2.0)), h_mm=0.3, d_mm=0.3, law=cal)
    for h in res.run.hinges:
        want = cal.angle_rad(h.width_mm) * (1 if h.direction == "valley" else -1)
        assert res.nominal_angles_rad[h.id] == pytest.approx(want)
