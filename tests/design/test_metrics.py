import numpy as np

from design.fold_angles import angle_summary, fold_angles
from design.metrics import e_apx, e_iso, e_rgd, flipped_faces, isometry_error
from tests.conftest import grid_mesh


def test_isometric_pair_has_zero_iso_and_rgd():
    V, F = grid_mesh(5, 4)
    P = V[:, :2]
    rng = np.random.default_rng(0)
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    if np.linalg.det(Q) < 0:
        Q[:, 0] *= -1
    X = V @ Q.T + 5.0
    assert e_iso(X, P, F) < 1e-24
    assert e_rgd(P, X, F) < 1e-20
    assert isometry_error(X, P, F)[1] < 1e-12


def test_stretch_is_measured():
    V, F = grid_mesh(5, 4)
    X = V * [1.1, 1.0, 1.0]
    mean, mx = isometry_error(X, V[:, :2], F)
    np.testing.assert_allclose(mx, 1 - 1 / 1.1, rtol=1e-12)  # horizontal edges: 1.1 l vs l, relative to l3
    assert e_rgd(V[:, :2], X, F) > 0
    assert e_apx(X, V) > 0


def test_relative_figures_are_scale_free():
    V, F = grid_mesh(5, 4)
    X = V.copy()
    X[:, 2] = 0.2 * np.sin(3 * V[:, 0])
    a = isometry_error(X, V[:, :2], F)
    b = isometry_error(1000 * X, 1000 * V[:, :2], F)
    np.testing.assert_allclose(a, b, rtol=1e-12)


def test_flipped_face_found():
    V, F = grid_mesh(3, 3)
    P = V[:, :2].copy()
    assert len(flipped_faces(P, F)) == 0
    P[4] = [2.0, 2.0]  # drags the centre vertex across its neighbours
    assert len(flipped_faces(P, F)) > 0


def two_panels(t):
    """Faces (0,1,2) and (0,3,1) across edge 0-1 along y; the second panel rotated by t about the edge."""
    V = np.array([[0, 0, 0], [0, 1, 0], [-1, 0.5, 0], [np.cos(t), 0.5, np.sin(t)]], float)
    F = np.array([[0, 1, 2], [0, 3, 1]])
    return V, F


def test_fold_angle_sign_and_value():
    # faces CCW seen from +z; the right panel lifted toward +z (the front) is a valley: positive
    for t in (0.3, 1.0, -0.5):
        V, F = two_panels(t)
        h = fold_angles(V, F)
        assert len(h.angle_rad) == 1
        np.testing.assert_allclose(h.angle_rad[0], t, atol=1e-12)
        np.testing.assert_allclose(h.length[0], 1.0)


def test_angle_summary_by_hand():
    a = np.radians([-100.0, 0.0, 10.0, 30.0, 70.0])
    s = angle_summary(a)
    assert s["count"] == 5
    assert np.isclose(s["abs_median_rad"], np.radians(30.0)) and np.isclose(s["abs_max_rad"], np.radians(100.0))
    assert np.isclose(s["share_above_60deg"], 0.4) and np.isclose(s["share_above_90deg"], 0.2)
    assert angle_summary(np.zeros(0)) == {"count": 0}
