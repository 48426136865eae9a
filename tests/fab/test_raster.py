"""The rasterizer's area coverage: cured area equals polygon area within a perimeter bound; gap profiles."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from fab.raster import offset_polygons, rasterize, signed_area


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(3, 60), min_size=6, max_size=6), st.sampled_from([2, 4, 8]))
def test_cured_area_equals_polygon_area_within_perimeter_bound(xy, ss):
    T = np.array(xy).reshape(1, 3, 2)
    area = abs(signed_area(T)[0])
    per = np.linalg.norm(T[0] - np.roll(T[0], -1, 0), axis=1).sum()
    img = rasterize([T], 64, 64, ss)
    assert img.shape == (64, 64) and img.dtype == np.uint8
    # every edge may be off by at most half a fine pixel, plus 8-bit rounding
    assert abs(img.sum() / 255 - area) <= 0.5 / ss * per + 64 * 64 * 0.5 / 255 * (img > 0).mean() + 1e-9


def test_hand_computed_square_and_gap():
    A = np.array([[[10, 10], [30.2, 10], [30.2, 40], [10, 40]]])
    B = np.array([[[33.5, 10], [50, 10], [50, 40], [33.5, 40]]])
    img = rasterize([A, B], 64, 64, 8)
    assert abs(img.sum() / 255 - (20.2 * 30 + 16.5 * 30)) < 0.5 * (2 * 20.2 + 2 * 30) / 8
    gap = (1 - img[25, 25:40] / 255).sum()
    assert abs(gap - 3.3) < 0.1


def test_offset_triangle_and_collapse():
    T = np.array([[[0, 0], [10, 0], [0, 10]]], float)
    out, ok = offset_polygons(T, np.array([[1.0, 0, 0]]))
    assert ok[0]
    np.testing.assert_allclose(out[0, :, 1].min(), 1.0)
    _, ok = offset_polygons(T, np.array([[6.0, 6.0, 6.0]]))
    assert not ok[0]


def test_shared_edge_leaves_no_seam():
    T = np.array([[[10, 10], [50, 10], [50, 50]], [[10, 10], [50, 50], [10, 50]]], float) + 0.37
    img = rasterize([T], 64, 64, 4)
    # joined along the diagonal: no seam away from the acute corners (the bias inset nicks those)
    assert img[14:46, 14:46].min() == 255
