"""Edges, their directions and the boundary loops of a triangle mesh (design.topology)."""

import numpy as np

from design.topology import boundary_loops, edge_index, edge_runs, topology
from tests.conftest import grid_mesh


def test_edge_runs_follow_their_first_face_and_edge_index_finds_either_order():
    V, F = grid_mesh(3, 3)
    topo = topology(F, len(V))
    runs = edge_runs(F, topo)
    for e, (a, b) in enumerate(runs):
        f = topo.EF[e, 0]
        j = list(F[f]).index(a)
        assert F[f, (j + 1) % 3] == b  # a -> b as the first face runs
        assert sorted((a, b)) == topo.E[e].tolist()
    np.testing.assert_array_equal(edge_index(topo, runs[:, ::-1]), np.arange(len(topo.E)))
    assert edge_index(topo, [[0, 8], [0, 1]]).tolist() == [-1, edge_index(topo, [[1, 0]])[0]]


def test_boundary_loop_of_a_grid_runs_with_its_faces():
    V, F = grid_mesh(3, 3)  # 3 x 3 vertices, counter-clockwise faces seen from +z
    loops = boundary_loops(F, len(V))
    assert len(loops) == 1 and len(loops[0]) == 8
    L = loops[0]
    area = 0.5 * np.sum(V[L, 0] * np.roll(V[L, 1], -1) - np.roll(V[L, 0], -1) * V[L, 1])
    assert area > 0  # counter-clockwise, as the faces


def test_a_boundary_that_touches_itself_keeps_every_edge():
    """Two triangles that share only vertex 0 (a bow tie): two boundary edges leave vertex 0, and each loop
    takes the one that closes it."""
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [-1, 0, 0], [-1, -1, 0.0]])
    F = np.array([[0, 1, 2], [0, 3, 4]])
    loops = boundary_loops(F, len(V))
    edges = {(int(a), int(b)) for L in loops for a, b in zip(L, np.roll(L, -1))}
    assert edges == {(0, 1), (1, 2), (2, 0), (0, 3), (3, 4), (4, 0)}  # every boundary edge, once
    assert sorted(L.tolist() for L in loops) == [[0, 1, 2], [0, 3, 4]]
