import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from calibration import Calibration
from fab.errors import FabError
from fab.hinge_widths import hinge_widths

CAL = Calibration.paper_default()
LO, HI = CAL.range_angle_rad


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(LO + 1e-6, HI - 1e-6), min_size=1, max_size=20), st.floats(0.02, 0.1),
       st.booleans())
def test_whole_pixels_within_half_a_pixel_and_the_law_gives_the_angle(angles, pitch, negate):
    a = np.array(angles) * (-1 if negate else 1)
    w = hinge_widths(CAL, a, np.full(len(a), pitch))
    assert np.all(w.status == "ok")
    np.testing.assert_allclose(w.realized_width_mm, w.n_px * pitch)
    assert np.all(np.abs(w.realized_width_mm - w.width_mm) <= pitch / 2 + 1e-12)
    np.testing.assert_allclose(np.abs(w.realized_angle_rad), CAL.angle_rad(w.realized_width_mm))
    assert np.all(np.sign(w.realized_angle_rad) == np.sign(a))
    np.testing.assert_allclose(CAL.angle_rad(w.width_mm), np.abs(a), atol=1e-9)


def test_rigid_snap_clamp_and_error_lists_all():
    a = np.radians([1.0, -2.0, 20.0, -25.0, 90.0, 179.5])
    p = np.full(len(a), 0.05)
    with pytest.raises(FabError) as e:
        hinge_widths(CAL, a, p)
    msg = str(e.value)
    assert "3 hinge angle(s)" in msg and "hinge 2 (20.0 deg)" in msg and "hinge 3 (-25.0 deg)" in msg
    assert "hinge 5 (179.5 deg)" in msg
    with pytest.raises(FabError, match="hinge 5"):
        hinge_widths(CAL, a, p, policy="snap")  # snap cannot take an angle above the range
    w = hinge_widths(CAL, a, p, policy="clamp")
    assert list(w.status) == ["rigid", "rigid", "snapped", "snapped", "ok", "clamped"]
    assert list(w.unreachable) == [False, False, True, True, False, True]
    assert w.realized_angle_rad[0] == 0 and w.n_px[0] == 0
    w = hinge_widths(CAL, a[:5], p[:5], policy="rigid")
    assert list(w.status) == ["rigid"] * 4 + ["ok"] and list(w.unreachable) == [False, False, True, True, False]


def test_pitch_across_the_hinge_sets_the_quantum():
    a = np.radians([60.0, 60.0])
    w = hinge_widths(CAL, a, np.array([0.05, 0.0707]))
    assert w.width_mm[0] == w.width_mm[1]
    np.testing.assert_allclose(w.realized_width_mm, w.n_px * np.array([0.05, 0.0707]))
