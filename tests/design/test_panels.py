"""design.panels: the faces joined across rigid hinges, and the solid material each keeps beside its gaps,
against hand-computed cases."""

import numpy as np
import pytest

from design.panels import check_panels, offset_polygons, panel_ids
from design.topology import topology


def _edge(topo, a, b):
    return topo.E.tolist().index(sorted([a, b]))


def test_an_equilateral_face_keeps_material_until_the_gaps_reach_its_inradius():
    s = 10.0
    P = np.array([[0.0, 0.0], [s, 0.0], [s / 2, s * np.sqrt(3) / 2]])
    F = np.array([[0, 1, 2]])
    topo = topology(F, 3)
    r = s / (2 * np.sqrt(3))     # the inradius: 2.887 mm
    for half, margin, alive in [(0.99 * r, 0.0, True), (1.01 * r, 0.0, False), (0.8 * r, 0.18 * r, True),
                                (0.8 * r, 0.21 * r, False)]:
        check = check_panels(P, F, topo, np.full(3, half), margin)
        assert bool(check.panel_ok[0]) is alive, (half, margin)


def test_a_square_split_by_a_hinge_is_two_panels_and_by_a_rigid_edge_one():
    P = np.array([[0.0, 0], [10, 0], [10, 10], [0, 10]])
    F = np.array([[0, 1, 2], [0, 2, 3]])
    topo = topology(F, 4)
    diag = _edge(topo, 0, 2)
    half = np.zeros(len(topo.E))
    half[diag] = 1.0
    assert check_panels(P, F, topo, half).face_panel.tolist() == [0, 1]
    # only the diagonal is a gap: each half keeps material until the gap reaches its height over the diagonal,
    # 10 / sqrt(2) = 7.07 mm
    half[diag] = 7.0
    assert check_panels(P, F, topo, half).panel_ok.all()
    half[diag] = 7.1
    assert not check_panels(P, F, topo, half).panel_ok.any()
    half[diag] = 0.0
    one = check_panels(P, F, topo, half)
    assert one.face_panel.tolist() == [0, 0] and one.panel_ok.tolist() == [True]


def test_a_panel_keeps_material_where_one_of_its_faces_keeps_none():
    # the square's diagonal rigid: face (0, 1, 2) has its two outer edges as 6 mm gaps and keeps nothing (a point
    # 6 mm from both legs is outside it), face (0, 2, 3) has no gap; the panel keeps the second face
    P = np.array([[0.0, 0], [10, 0], [10, 10], [0, 10]])
    F = np.array([[0, 1, 2], [0, 2, 3]])
    topo = topology(F, 4)
    half = np.zeros(len(topo.E))
    half[[_edge(topo, 0, 1), _edge(topo, 1, 2)]] = 6.0
    check = check_panels(P, F, topo, half)
    assert check.face_ok.tolist() == [False, True]
    assert check.panel_ok.tolist() == [True] and len(check.vanished) == 0


def test_panels_are_numbered_by_their_first_face():
    # a strip of four faces; the edges between faces 0-1 and 2-3 rigid, between 1-2 a hinge
    P = np.array([[0.0, 0], [0, 1], [1, 0], [1, 1], [2, 0], [2, 1]])
    F = np.array([[0, 2, 1], [1, 2, 3], [2, 4, 3], [3, 4, 5]])
    topo = topology(F, 6)
    gap = np.zeros(len(topo.E), dtype=bool)
    gap[_edge(topo, 2, 3)] = True
    assert panel_ids(F, topo, gap).tolist() == [0, 0, 1, 1]
    gap[:] = False
    assert panel_ids(F, topo, gap).tolist() == [0, 0, 0, 0]


def test_offsetting_a_square_inward_by_one_leaves_the_square_two_smaller():
    T = np.array([[[0.0, 0], [4, 0], [4, 4], [0, 4]]])
    out, ok = offset_polygons(T, 1.0)
    assert ok.all()
    np.testing.assert_allclose(out[0], [[1, 1], [3, 1], [3, 3], [1, 3]])
    _, ok = offset_polygons(T, 2.5)
    assert not ok.any()
