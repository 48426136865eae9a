"""design.flatness: a folded shape that collapsed to the flat sheet, told from one that folds."""

import numpy as np
import pytest

from design.flatness import COLLAPSE_RATIO, depth, flatness
from tests.conftest import dome_grid, grid_mesh


def test_depth_is_the_rms_distance_to_the_best_plane():
    V, _ = grid_mesh(9, 9)
    assert depth(V) < 1e-15
    # half the points 0.1 above the plane, half 0.1 below (tilted and moved: the best plane follows)
    W = V.copy()
    W[:, 2] = np.where(np.arange(len(V)) % 2, 0.1, -0.1)
    R = np.linalg.qr(np.random.default_rng(0).standard_normal((3, 3)))[0]
    assert depth(W @ R.T + [3.0, -1.0, 2.0]) == pytest.approx(0.1, rel=1e-3)


def test_a_flat_sheet_folded_from_a_curved_surface_has_collapsed():
    V, _ = dome_grid(9)
    sheet = np.column_stack([V[:, :2], np.zeros(len(V))])
    f = flatness(sheet, V, np.zeros(10))
    assert f.collapsed and f.depth_rel == pytest.approx(0.0, abs=1e-12) and f.max_fold_rad == 0.0
    assert not flatness(V, V, np.full(3, 0.2)).collapsed
    # a shape keeping a little more than the ratio of the input's depth is not collapsed, a little less is
    h = V[:, 2] - V[:, 2].mean()
    for share, collapsed in ((1.2 * COLLAPSE_RATIO, False), (0.8 * COLLAPSE_RATIO, True)):
        X = np.column_stack([V[:, :2], share * h])
        assert flatness(X, V, np.zeros(1)).collapsed is collapsed
    # a flat part designs flat, rightly
    assert not flatness(sheet, sheet, np.zeros(1)).collapsed
