"""Opening edges keeps a valid two-manifold with boundary; cut paths follow the paper's rules (4.1, 4.2)."""

import numpy as np
import pytest

from design.cut_candidates import boundary_paths, integrated_defect, interior_cut, neighbours, path_to_source
from design.cuts import hole_loops, open_edges, path_edges
from design.developable import AngleSumConstraints
from design.errors import DesignError
from design.topology import boundary_loops, face_components, topology, vertex_fans
from tests.conftest import dome_grid as dome, grid_mesh, saddle_grid as saddle


def test_interior_slit_duplicates_the_middle_vertex_and_makes_one_hole():
    V, F = grid_mesh(7, 7)
    c = 3 * 7 + 3  # the centre vertex
    cm = open_edges(F, len(V), path_edges([c - 1, c, c + 1]))
    assert cm.n_vertices == len(V) + 1
    assert cm.parent[-1] == c
    assert (vertex_fans(cm.F, cm.n_vertices) == 1).all()
    assert face_components(cm.F, cm.n_vertices)[0] == 1
    loops = boundary_loops(cm.F, cm.n_vertices)
    assert sorted(len(l) for l in loops) == [4, 24]
    outer = topology(F, len(V)).boundary_vertex[cm.parent]
    holes = hole_loops(cm.F, cm.n_vertices, outer)
    assert [sorted(cm.parent[h].tolist()) for h in holes] == [sorted([c - 1, c, c, c + 1])]


def test_a_flat_slit_closes_and_a_lifted_one_does_not():
    """The holonomy rows of a hole: zero for a slit in a flat sheet (it lies flat as it is), nonzero once the
    sheet around it is curved, and their Jacobian matches finite differences."""
    V, F = grid_mesh(9, 9)
    c = 4 * 9 + 4
    cm = open_edges(F, len(V), path_edges([c - 2, c - 1, c, c + 1, c + 2]))
    outer = topology(F, len(V)).boundary_vertex[cm.parent]
    holes = hole_loops(cm.F, cm.n_vertices, outer)
    X = V[cm.parent]
    cons = AngleSumConstraints(cm.F, cm.n_vertices, holes=holes, X0=X)
    assert np.abs(cons.values(X)).max() < 1e-12
    Y = X.copy()
    r2 = ((Y[:, :2] - Y[c, :2]) ** 2).sum(1)
    Y[:, 2] = 0.3 * (Y[:, 0] - Y[c, 0]) ** 2 - 0.3 * (Y[:, 1] - Y[c, 1]) ** 2 + 0.01 * r2  # a saddle
    v, J = cons.jacobian(Y)
    assert np.abs(v[-3:]).max() > 1e-3
    d = 1e-7 * np.random.default_rng(0).standard_normal(Y.shape)
    fd = (cons.values(Y + d) - cons.values(Y - d)) / 2
    assert np.abs(fd - J @ d.ravel()).max() < 1e-12


def test_boundary_cut_splits_every_vertex_but_the_tip():
    V, F = grid_mesh(7, 7)
    path = [3, 10, 17, 24]  # from the bottom edge up to the centre
    cm = open_edges(F, len(V), path_edges(path))
    assert cm.n_vertices == len(V) + 3
    assert sorted(cm.parent[len(V):].tolist()) == [3, 10, 17]
    assert (vertex_fans(cm.F, cm.n_vertices) == 1).all()
    assert len(boundary_loops(cm.F, cm.n_vertices)) == 1


def test_bad_cuts_are_refused():
    V, F = grid_mesh(5, 5)
    with pytest.raises(DesignError, match="not an edge"):
        open_edges(F, len(V), [[0, 12]])
    with pytest.raises(DesignError, match="already on the boundary"):
        open_edges(F, len(V), [[0, 1]])
    with pytest.raises(DesignError, match="separate pieces"):
        open_edges(F, len(V), path_edges([2, 7, 12, 17, 22]))  # bottom to top: two halves


def test_interior_cut_is_straight_and_avoids_the_boundary():
    V, F = saddle()
    topo = topology(F, len(V))
    adj = neighbours(topo.E, len(V))
    c = 4 * 9 + 4
    path = interior_cut(c, V, adj, ~topo.boundary_vertex, half_length=0.6)
    assert path is not None and c in path[1:-1]
    assert not topo.boundary_vertex[path].any()
    a, b = V[path[0]] - V[c], V[path[-1]] - V[c]
    assert np.dot(a, b) < 0  # the two halves leave in opposite directions


def test_boundary_path_is_the_shortest_to_the_boundary():
    V, F = dome()
    topo = topology(F, len(V))
    src = np.flatnonzero(topo.boundary_vertex)
    dist, pred = boundary_paths(V, topo.E, topo.boundary_edge, topo.boundary_vertex, src, ~topo.boundary_vertex)
    c = 4 * 9 + 4
    path = path_to_source(c, pred)
    assert topo.boundary_vertex[path[0]] and path[-1] == c
    assert not topo.boundary_vertex[path[1:]].any()
    assert len(path) == 5  # four edges from the centre of a 9 x 9 grid


def test_integrated_defect_sign_follows_curvature():
    for mesh, sign in ((dome(), -1), (saddle(), +1)):
        V, F = mesh
        inner = ~topology(F, len(V)).boundary_vertex
        d = integrated_defect(V, F, inner, 0.8) - 2 * np.pi
        assert np.sign(d[4 * 9 + 4]) == sign
