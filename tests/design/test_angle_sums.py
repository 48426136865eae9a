import numpy as np

from design.angle_sums import ELLIPTIC, FLATTENABLE, HYPERBOLIC, angle_sums, vertex_classes
from design.metrics import e_flt
from design.topology import topology
from tests.conftest import grid_mesh


def fan(heights, radius=1.0):
    """A vertex 0 at the origin ringed by len(heights) vertices at the given heights."""
    k = len(heights)
    a = np.linspace(0, 2 * np.pi, k, endpoint=False)
    V = np.vstack([[0, 0, 0], np.column_stack([radius * np.cos(a), radius * np.sin(a), heights])])
    F = np.array([[0, 1 + i, 1 + (i + 1) % k] for i in range(k)])
    return V, F


def test_flat_disk_is_two_pi_everywhere_inside():
    V, F = grid_mesh(7, 7)
    inner = ~topology(F, len(V)).boundary_vertex
    np.testing.assert_allclose(angle_sums(V, F)[inner], 2 * np.pi, atol=1e-12)
    assert e_flt(V, F) < 1e-24


def test_cone_of_known_apex_angle():
    # apex at height h over a regular hexagon of radius 1: each corner angle is 2 asin(sin(pi/6) / sqrt(1 + h^2))
    h = 0.7
    V, F = fan(np.zeros(6))
    V[0, 2] = h
    expected = 6 * 2 * np.arcsin(np.sin(np.pi / 6) / np.sqrt(1 + h * h))
    theta = angle_sums(V, F)[0]
    np.testing.assert_allclose(theta, expected, rtol=1e-12)
    assert theta < 2 * np.pi
    cls = vertex_classes(angle_sums(V, F), topology(F, len(V)).boundary_vertex)
    assert cls[0] == ELLIPTIC


def test_saddle_is_hyperbolic():
    V, F = fan(0.6 * np.array([1, -1, 1, -1, 1, -1]))
    theta = angle_sums(V, F)[0]
    assert theta > 2 * np.pi + np.pi / 16
    assert vertex_classes(angle_sums(V, F), topology(F, len(V)).boundary_vertex)[0] == HYPERBOLIC


def test_xi_band_is_flattenable():
    V, F = fan(0.01 * np.array([1, -1, 1, -1, 1, -1]))
    assert vertex_classes(angle_sums(V, F), topology(F, len(V)).boundary_vertex)[0] == FLATTENABLE


def test_rigid_motion_and_scale_leave_angle_sums():
    rng = np.random.default_rng(3)
    V, F = fan(rng.normal(size=7) * 0.3)
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    W = 3.7 * V @ Q.T + [1, 2, 3]
    np.testing.assert_allclose(angle_sums(W, F), angle_sums(V, F), atol=1e-12)
