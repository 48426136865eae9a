import numpy as np
import pytest

from fab.errors import FabError
from fab.placement import place


def _strip(length, width, deg):
    P = np.array([[0, 0], [length, 0], [length, width], [0, width]], float)
    t = np.radians(deg)
    return P @ np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]]).T


def test_unrotated_when_it_fits_and_centred():
    pl = place(_strip(40, 10, 0), (100, 50), (100, 50))
    assert pl.theta_rad == 0
    Q = pl.to_build(_strip(40, 10, 0))
    np.testing.assert_allclose((Q.min(0) + Q.max(0)) / 2, [50, 25])


def test_rotated_to_fit_a_narrow_area():
    P = _strip(90, 8, 35)  # its axis-aligned box is about 78 x 58 mm
    pl = place(P, (95, 20), (100, 25))
    Q = pl.to_build(P)
    w, h = np.ptp(Q, axis=0)
    assert w <= 95 + 1e-9 and h <= 20 + 1e-9
    # a rotation keeps lengths
    np.testing.assert_allclose(np.linalg.norm(Q[1] - Q[0]), 90)


def test_too_big_names_both_sizes():
    with pytest.raises(FabError, match=r"needs at least 9\d\.\d x \d+\.\d mm.*usable area is 50\.0 x 20\.0 mm"):
        place(_strip(90, 8, 35), (50, 20), (60, 30), border_mm=1.0)
