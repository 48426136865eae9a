"""Slits closed in the pattern, open in the fold (design.flatten's ``glue``).

Where the surface is hyperbolic, a slit's two sides cross over each other in a free flattening: the angle
around its vertices is more than 2 pi. Glued, the sides are one set of pattern vertices, so the pattern cannot
overlap there, and the fold is free to open the slit instead.
"""

import numpy as np

from design.closest_point import ClosestPoint
from design.cuts import open_edges, path_edges
from design.developable import AngleSumConstraints, _glued_edge_pairs
from design.flatten import Flattener
from design.joint_isometry import joint_isometry
from design.lscm import lscm
from design.metrics import flipped_faces, isometry_error
from design.exactify import SolveOptions, exactify
from design.optimize import DesignParameters, inner_loop
from design.overlap import pattern_overlaps
from tests.conftest import grid_mesh


def slit_saddle(n=13, k=0.9):
    """A strongly hyperbolic saddle with a slit through its centre along x, five edges long: (V, F, cm, glue)."""
    V, F = grid_mesh(n, n, size=2.0)
    V = V - [1.0, 1.0, 0.0]
    V[:, 2] = k * (V[:, 0] ** 2 - V[:, 1] ** 2)
    c = (n // 2) * n + n // 2
    path = [c - 2, c - 1, c, c + 1, c + 2, c + 3]
    cm = open_edges(F, len(V), path_edges(path))
    return V, F, cm, cm.parent.copy()  # parent: each copy glued to the vertex it came from


def test_glued_edge_pairs_are_the_two_sides_of_the_slit():
    V, F, cm, glue = slit_saddle()
    pairs = _glued_edge_pairs(cm.F, cm.n_vertices, glue)
    assert len(pairs) == 5  # one per slit edge
    a, b, a2, b2 = pairs.T
    assert (glue[a] == glue[a2]).all() and (glue[b] == glue[b2]).all()
    assert ((a != a2) | (b != b2)).all()  # two different edges of the cut mesh
    assert len(_glued_edge_pairs(F, len(V), np.arange(len(V)))) == 0  # nothing glued, no pair


def test_glued_constraints_sum_both_sides_and_match_finite_differences():
    V, F, cm, glue = slit_saddle()
    X = V[cm.parent]
    free = AngleSumConstraints(cm.F, cm.n_vertices)
    glued = AngleSumConstraints(cm.F, cm.n_vertices, X0=X, glue=glue)
    # the slit's six vertices (four inner ones, two tips) are on the cut mesh's boundary, interior in the pattern
    assert len(glued.vertices) == len(free.vertices) + 6
    assert glued.rows == len(glued.vertices) + 5
    c = glued.values(X)
    assert np.allclose(c[-5:], 0.0)  # the input's two sides have the same lengths
    # both sides' corners together: the uncut input's angle sums, vertex for vertex
    uncut = AngleSumConstraints(F, len(V))
    assert np.array_equal(glued.vertices, uncut.vertices)
    assert np.allclose(c[:len(glued.vertices)], uncut.values(V), atol=1e-12)
    assert c[:len(glued.vertices)].min() > 0.0  # and they are hyperbolic
    rng = np.random.default_rng(3)
    Y = X + 0.01 * rng.standard_normal(X.shape)
    v, J = glued.jacobian(Y)
    d = 1e-7 * rng.standard_normal(Y.shape)
    fd = (glued.values(Y + d) - glued.values(Y - d)) / 2
    assert np.allclose(J @ d.ravel(), fd, atol=1e-12)


def test_a_glued_flattening_keeps_the_slit_closed_and_a_free_one_does_not():
    V, F, cm, glue = slit_saddle()
    Vc = V[cm.parent]
    P0 = lscm(Vc, cm.F)
    P_free, _ = Flattener(Vc, cm.F).run(P0, 200)
    P_glued, _ = Flattener(Vc, cm.F, glue).run(P0, 200)
    copies = np.flatnonzero(np.arange(cm.n_vertices) >= len(V))
    assert np.linalg.norm(P_free[copies] - P_free[cm.parent[copies]], axis=1).max() > 1e-3
    assert np.array_equal(P_glued[copies], P_glued[cm.parent[copies]])
    # the glued flattening is the uncut input's, each face with its own rest shape (here the same)
    P_uncut, _ = Flattener(V, F).run(P0[:len(V)], 200)
    assert abs(Flattener(V, F).energy(P_glued[:len(V)]) - Flattener(V, F).energy(P_uncut)) < 1e-6
    assert len(pattern_overlaps(P_glued, cm.F).pairs) == 0
    assert len(flipped_faces(P_glued, cm.F)) == 0


def test_a_glued_slit_is_made_exact_closed_in_the_pattern_and_open_in_the_fold():
    V, F, cm, glue = slit_saddle()
    Vc = V[cm.parent]
    params = DesignParameters(max_inner_iterations=8)
    P1, _ = Flattener(Vc, cm.F, glue).run(lscm(Vc, cm.F), params.flatten_iterations)
    _, X, P, _ = inner_loop(Vc, cm.F, Vc, P1, params, glue=glue)
    out = exactify(P, X, cm.F, ClosestPoint(V, F), params, options=SolveOptions(flow=False, glue=glue))
    Pn, Xn = out.P, out.X
    copies = np.flatnonzero(np.arange(cm.n_vertices) >= len(V))
    assert np.array_equal(Pn[copies], Pn[cm.parent[copies]])  # closed in the pattern
    assert isometry_error(Xn, Pn, cm.F)[1] < 1e-6
    assert len(flipped_faces(Pn, cm.F)) == 0 and len(pattern_overlaps(Pn, cm.F).pairs) == 0
    gap = np.linalg.norm(Xn[copies] - Xn[cm.parent[copies]], axis=1).max()
    assert gap > 1e-2  # open in the fold (the saddle is 2 wide)


def test_joint_finisher_keeps_glued_vertices_together():
    V, F, cm, glue = slit_saddle(k=0.0)  # a flat sheet with a closed slit: an exact glued pair
    X = V[cm.parent]
    P = X[:, :2].copy()
    rng = np.random.default_rng(0)
    Xp = X + 0.002 * rng.standard_normal(X.shape)
    Pp = (P + 0.002 * rng.standard_normal(P.shape))[glue]  # one position per pattern vertex
    r = joint_isometry(Xp, Pp, cm.F, glue=glue)
    assert r.max_rel_error < 1e-8
    copies = np.flatnonzero(np.arange(cm.n_vertices) >= len(V))
    assert np.array_equal(r.P[copies], r.P[cm.parent[copies]])
