import math

import pytest

from sim.motion import trapezoid


def test_trapezoid_reaching_the_feed():
    # 10 mm at 5 mm/s with 50 mm/s^2: 0.1 s up, 0.1 s down (0.25 mm each), 9.5 mm cruise in 1.9 s
    p = trapezoid(10.0, 5.0, 50.0)
    assert p.accel_s == pytest.approx(0.1)
    assert p.cruise_s == pytest.approx(1.9)
    assert p.duration_s == pytest.approx(10 / 5 + 5 / 50)
    assert p.travelled_mm(0.1) == pytest.approx(0.25)
    assert p.travelled_mm(1.05) == pytest.approx(5.0)
    assert p.travelled_mm(2.1) == pytest.approx(10.0)
    assert p.travelled_mm(99) == 10.0 and p.travelled_mm(-1) == 0.0


def test_triangle_when_too_short_to_reach_the_feed():
    # 0.1 mm, v^2/a = 0.5 mm > d: peak sqrt(d a) = sqrt(5) mm/s, T = 2 sqrt(d/a)
    p = trapezoid(0.1, 5.0, 50.0)
    assert p.cruise_s == 0.0
    assert p.duration_s == pytest.approx(2 * math.sqrt(0.1 / 50))
    assert p.peak_mm_s == pytest.approx(math.sqrt(5.0))
    assert p.travelled_mm(p.duration_s / 2) == pytest.approx(0.05)


def test_boundary_and_zero():
    p = trapezoid(0.5, 5.0, 50.0)  # exactly v^2/a: no cruise
    assert p.duration_s == pytest.approx(0.2)
    assert trapezoid(0.0, 5.0, 50.0).duration_s == 0.0
    assert trapezoid(-3.0, 1.0, 10.0).distance_mm == 3.0


def test_position_is_monotone_and_continuous():
    p = trapezoid(3.0, 2.0, 7.0)
    ts = [p.duration_s * i / 400 for i in range(401)]
    s = [p.travelled_mm(t) for t in ts]
    assert all(b >= a for a, b in zip(s, s[1:]))
    assert max(b - a for a, b in zip(s, s[1:])) <= p.peak_mm_s * p.duration_s / 400 + 1e-12


def test_rejects_nonpositive_feed():
    with pytest.raises(ValueError):
        trapezoid(1.0, 0.0, 10.0)
