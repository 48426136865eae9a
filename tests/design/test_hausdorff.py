"""Hausdorff figures between surfaces (design.hausdorff): the grid estimate against hand-computed distances and
against the Metro-style random sampling."""

import numpy as np
import pytest

from design.errors import DesignError
from design.hausdorff import grid_hausdorff, grid_samples, hausdorff, surface_points
from tests.conftest import grid_mesh


def test_grid_hausdorff_of_a_lifted_copy_is_the_lift():
    V, F = grid_mesh(4, 4, size=15.0)
    assert grid_hausdorff(V, F, V, F).max == 0
    U = V + [0, 0, 0.25]
    h = grid_hausdorff(U, F, V, F)
    assert abs(h.max - 0.25) < 1e-12 and abs(h.mean - 0.25) < 1e-12
    assert h.max_a_to_b == h.max_b_to_a == h.max
    assert h.diagonal == pytest.approx(np.hypot(15.0, 15.0))


def test_grid_resolution_bounds_the_sampling_error():
    """A surface against a copy moved within its own plane: the true distance is 0, the grid's is at most its
    spacing."""
    V, F = grid_mesh(5, 5, size=4.0)
    for max_points in (50, 5000):
        h = grid_hausdorff(V + [0.37, 0.11, 0], F, V, F, max_points=max_points)
        _, k = grid_samples(V, F, max_points)
        assert h.resolution == pytest.approx(np.hypot(1.0, 1.0) / k)  # the longest edge (a diagonal) over k
        assert h.max <= h.resolution * 1.5 + 0.37


def test_grid_and_random_sampling_agree_on_a_curved_surface():
    V, F = grid_mesh(9, 9, size=2.0)
    W = V.copy()
    W[:, 2] = 0.2 * np.sin(3 * W[:, 0])
    g, r = grid_hausdorff(W, F, V, F), hausdorff(W, F, V, F, samples=20000)
    assert g.mean == pytest.approx(r.mean, rel=0.05) and g.max == pytest.approx(r.max, rel=0.05)


def test_random_points_lie_on_their_faces_and_a_flat_surface_has_no_area():
    V, F = grid_mesh(3, 3)
    P, face = surface_points(V, F, 500, seed=1)
    T = V[F[face]]
    lam = np.linalg.lstsq  # barycentric coordinates of each point in its face
    for p, t in zip(P[:50], T[:50]):
        w = lam(np.column_stack([t[1] - t[0], t[2] - t[0]])[:2], (p - t[0])[:2], rcond=None)[0]
        assert w.min() >= -1e-12 and w.sum() <= 1 + 1e-12
    with pytest.raises(DesignError, match="zero area"):
        surface_points(np.zeros((3, 3)), np.array([[0, 1, 2]]), 10)
