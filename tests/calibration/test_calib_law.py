"""The law, its inverse with the small- and large-angle policies, quantization, and the calibration file."""

import math

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from calibration import POLICIES, Calibration, CalibrationError, WidthResult

PAPER = Calibration.paper_default()


def fitted(**kw):
    base = dict(a_rad=0.45, b=0.11, h_mm=0.3, d_mm=0.2, range_width_mm=(0.5, 3.5),
                covariance=((4e-4, -1e-5), (-1e-5, 2e-5)), sigma_within_rad=0.05, sigma_between_rad=0.03, dof=40)
    base.update(kw)
    return Calibration(**base)


def test_paper_default_is_the_papers_numbers():
    assert PAPER.a_rad == 0.46 and PAPER.b == 0.1 and PAPER.h_mm == 0.3 and PAPER.d_mm == 0.3
    assert "paper" in PAPER.label and PAPER.source == "paper"
    assert "film" in PAPER.h_measures and "resin" in PAPER.d_measures


def test_hand_computed_forward_and_inverse():
    # h = d = 0.3: sqrt(0.3 / 0.027) = 10/3, slope = 1/3 rad per mm (the notes' "about 19 degrees per mm")
    assert PAPER.slope_rad_per_mm == pytest.approx(1 / 3)
    assert math.degrees(PAPER.slope_rad_per_mm) == pytest.approx(19.0986, abs=1e-3)
    assert PAPER.angle_rad(3.0) == pytest.approx(1.46)
    assert_allclose(PAPER.angle_rad(np.array([0.0, 1.5])), [0.46, 0.96])
    r = PAPER.width_for_angle(1.46)
    assert isinstance(r, WidthResult) and r.status == "ok" and r.width_mm == pytest.approx(3.0)
    # the paper's inverse formula verbatim: L = (alpha - 0.46) / (0.1 sqrt(h/d^3))
    alpha = math.radians(90)
    assert r.width_mm != pytest.approx(0)
    assert PAPER.width_for_angle(alpha).width_mm == pytest.approx((alpha - 0.46) / (0.1 * math.sqrt(0.3 / 0.3 ** 3)))
    # h = 0.3, d = 0.2: the notes' "35 degrees per mm"
    assert math.degrees(fitted(b=0.1).slope_rad_per_mm) == pytest.approx(35.08, abs=0.01)


def test_sign_does_not_change_the_width():
    assert PAPER.width_for_angle(-1.2).width_mm == PAPER.width_for_angle(1.2).width_mm
    assert PAPER.width_for_angle(-1.2).angle_rad == -1.2


def test_small_angles_are_rigid_whatever_the_policy():
    for policy in POLICIES:
        r = PAPER.width_for_angle(math.radians(2.9), policy=policy)
        assert (r.status, r.width_mm, r.width_lo_mm, r.width_hi_mm) == ("rigid", 0.0, 0.0, 0.0)


def test_between_rigid_and_reach_is_an_error_by_default_naming_angle_and_range():
    with pytest.raises(CalibrationError) as e:
        PAPER.width_for_angle(math.radians(20))
    msg = str(e.value)
    assert "20.00 degrees" in msg and "31.13" in msg and "179.14" in msg and "snap" in msg


def test_snap_and_rigid_policies_below_reach():
    r = PAPER.width_for_angle(math.radians(20), policy="snap")
    assert r.status == "snapped" and r.width_mm == 0.25
    r = PAPER.width_for_angle(math.radians(20), policy="rigid")
    assert r.status == "rigid" and r.width_mm == 0.0


def test_above_range_errors_unless_clamp():
    cal = fitted()
    top = cal.range_angle_rad[1]
    for policy in ("error", "snap", "rigid"):
        with pytest.raises(CalibrationError, match="above the largest calibrated angle"):
            cal.width_for_angle(top + 0.1, policy=policy)
    r = cal.width_for_angle(top + 0.1, policy="clamp")
    assert r.status == "clamped" and r.width_mm == 3.5


def test_refused_is_what_the_policy_raises_for():
    cal = fitted()
    lo, hi = cal.range_angle_rad
    a = np.array([math.radians(2.0), -(cal.rigid_below_rad + lo) / 2, (lo + hi) / 2, -(hi + 0.1), lo, hi])
    expect = {"error": [0, 1, 0, 1, 0, 0], "snap": [0, 0, 0, 1, 0, 0], "rigid": [0, 0, 0, 1, 0, 0],
              "clamp": [0, 0, 0, 0, 0, 0]}
    assert set(expect) == set(POLICIES)
    for policy, want in expect.items():
        got = cal.refused(a, policy)
        assert got.tolist() == [bool(x) for x in want], policy
        for angle, no in zip(a, got):  # the same answer as the width's own check
            if no:
                with pytest.raises(CalibrationError):
                    cal.width_for_angle(angle, policy=policy)
            else:
                cal.width_for_angle(angle, policy=policy)
    with pytest.raises(CalibrationError, match="policy"):
        cal.refused(a, "nearest")


def test_not_an_angle_is_refused():
    for bad in (float("nan"), float("inf"), 4.0):
        with pytest.raises(CalibrationError, match="not a fold angle"):
            PAPER.width_for_angle(bad)
    with pytest.raises(CalibrationError, match="policy"):
        PAPER.width_for_angle(1.0, policy="nearest")


def test_interval_by_the_delta_method_hand_computed():
    cal = fitted()
    k = cal.slope_rad_per_mm
    alpha = 1.2
    L = (alpha - 0.45) / k
    g = np.array([-1 / k, -L / 0.11])
    sd = math.sqrt(g @ np.array(cal.covariance) @ g)
    from scipy.stats import t

    q = t.ppf(0.975, 40)
    r = cal.width_for_angle(alpha)
    assert r.width_mm == pytest.approx(L)
    assert r.width_lo_mm == pytest.approx(L - q * sd) and r.width_hi_mm == pytest.approx(L + q * sd)
    x = L * math.sqrt(0.3 / 0.2 ** 3)
    var = 4e-4 - 2e-5 * x + 2e-5 * x * x + 0.05 ** 2 + 0.03 ** 2
    assert r.angle_sd_rad == pytest.approx(math.sqrt(var))


def test_quantization_to_the_pixel_pitch():
    r = PAPER.width_for_angle(PAPER.angle_rad(3.33), pitch_mm=0.05)
    assert r.quantized_width_mm == pytest.approx(3.35)
    assert r.realized_angle_rad == pytest.approx(PAPER.angle_rad(3.35))
    assert r.quantization_error_rad == pytest.approx(0.02 / 3)
    # never rounded down to zero unless rigid
    assert PAPER.replace(range_width_mm=(0.01, 8.0)).width_for_angle(0.4634, pitch_mm=0.05).quantized_width_mm == 0.05
    rr = PAPER.width_for_angle(0.01, pitch_mm=0.05)
    assert (rr.quantized_width_mm, rr.realized_angle_rad, rr.quantization_error_rad) == (0.0, 0.0, 0.0)


@settings(max_examples=200, deadline=None)
@given(w=st.floats(0.25, 8.0), a=st.floats(0.2, 0.6), b=st.floats(0.05, 0.2), h=st.floats(0.1, 0.5),
       d=st.floats(0.15, 0.6))
def test_width_of_angle_of_width_is_width_over_the_calibrated_range(w, a, b, h, d):
    k = b * math.sqrt(h / d ** 3)
    hi = min(8.0, (math.pi - a) / k)
    w = min(w, hi)
    cal = Calibration(a_rad=a, b=b, h_mm=h, d_mm=d, range_width_mm=(0.25, hi),
                      rigid_below_rad=min(math.radians(3), a))
    assert cal.width_for_angle(cal.angle_rad(w)).width_mm == pytest.approx(w, rel=1e-9, abs=1e-9)
    assert cal.widths_for_angles(np.array([cal.angle_rad(w)])).width_mm[0] == pytest.approx(w, rel=1e-9, abs=1e-9)


def test_vectorized_matches_scalar_and_is_read_only():
    cal = fitted()
    rng = np.random.default_rng(1)
    ang = np.concatenate([rng.uniform(-2.0, 2.0, 500), [0.0, 0.01]])
    res = cal.widths_for_angles(ang, policy="clamp", pitch_mm=0.05)
    assert len(res) == len(ang)
    for i in (0, 7, 250, 500, 501):
        assert res[i] == cal.width_for_angle(ang[i], policy="clamp", pitch_mm=0.05)
    with pytest.raises(ValueError):
        res.width_mm[0] = 1.0


def test_vectorized_policy_error_names_hinge_index_and_angle():
    ang = np.full(100_000, 1.5)
    ang[73_456] = math.radians(-15)
    with pytest.raises(CalibrationError) as e:
        PAPER.widths_for_angles(ang)
    assert str(e.value).startswith("hinge 73456: angle -15.00 degrees")


def test_yaml_round_trip(tmp_path):
    cal = fitted(label="run 3", runs=("a.yaml", "b.yaml"), r2=0.97, n_points=48)
    p = tmp_path / "cal.yaml"
    cal.save(p)
    back = Calibration.load(p)
    assert back == cal
    assert yaml.safe_load(p.read_text())["schema_version"] == 1
    assert list(tmp_path.iterdir()) == [p]  # no temp file left behind


def _write(tmp_path, mutate):
    d = PAPER.to_dict()
    mutate(d)
    p = tmp_path / "cal.yaml"
    p.write_text(yaml.safe_dump(d))
    return p


@pytest.mark.parametrize("mutate, pattern", [
    (lambda d: d.update(sigma_withn_rad=0.1), r"unknown key 'sigma_withn_rad'; did you mean 'sigma_within_rad'\?"),
    (lambda d: d.pop("b"), r"missing key 'b'"),
    (lambda d: d.update(schema_version=3), r"schema_version 3 is not supported"),
    (lambda d: d.update(schema_version=2), r"model: expected linear or monotone, found .alpha_rad"),
    (lambda d: d.update(h_mm=-0.3), r"h_mm: expected a thickness in mm > 0, found -0.3"),
    (lambda d: d.update(range_width_mm=[-1, 3]), r"range_width_mm\[0\]: expected a width in mm >= 0, found -1"),
    (lambda d: d.update(a_rad="0.46 rad"), r"a_rad: expected a number, found '0.46 rad'"),
    (lambda d: d.update(range_angle_deg=[30, 170]), r"range_angle_deg .* does not match"),
    (lambda d: d.update(covariance=[[1, 2], [3, 4]]), r"symmetric"),
    (lambda d: d.update(rigid_below_deg=40.0), r"rigid_below_deg 40.00: expected between 0 and the smallest calibrated angle, 31.13"),
    (lambda d: d["materials"].update(ovn_temp_c=160), r"materials: unknown key 'ovn_temp_c'; did you mean 'oven_temp_c'"),
])
def test_bad_calibration_files_give_one_clear_line(tmp_path, mutate, pattern):
    p = _write(tmp_path, mutate)
    with pytest.raises(CalibrationError, match=pattern) as e:
        Calibration.load(p)
    assert str(p) in str(e.value) and "\n" not in str(e.value)


def test_missing_and_non_yaml_files(tmp_path):
    with pytest.raises(CalibrationError, match="cannot read"):
        Calibration.load(tmp_path / "nope.yaml")
    (tmp_path / "x.yaml").write_text("a: [1,\n")
    with pytest.raises(CalibrationError, match="not valid YAML"):
        Calibration.load(tmp_path / "x.yaml")
