"""Folding a pattern from its dihedral angles, and the predicted shape's distance to the design."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from design.topology import edge_runs, topology
from design.refold import edge_fold_angles, fold_pattern, rigid_align
from synth import grid, hexagon_fan, interior, strip


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-3.0, 3.0), min_size=7, max_size=7))
def test_fold_then_measure_gives_the_angles_back(angles):
    P, F = strip(4, 10.0)
    em = topology(F, len(P))
    ang = np.zeros(len(em.E))
    ang[interior(em)] = angles
    fo = fold_pattern(P, F, ang, em)
    assert fo.closure_error_max < 1e-9  # a strip has no loops
    # design.fold_angles measures the angles the fold was made with: one sign convention for both
    np.testing.assert_allclose(edge_fold_angles(fo.vertices, F, em), ang, atol=1e-9)
    # folding keeps every edge length
    L0 = np.linalg.norm(P[em.E[:, 0]] - P[em.E[:, 1]], axis=1)
    L1 = np.linalg.norm(fo.vertices[em.E[:, 0]] - fo.vertices[em.E[:, 1]], axis=1)
    np.testing.assert_allclose(L1, L0, atol=1e-9)


def test_valley_rises_toward_the_front():
    P = np.array([[0, 0], [1, 0], [0, 1], [0, -1.0]])
    F = np.array([[0, 1, 2], [1, 0, 3]])  # edge 0->1 runs in face 0; face 1 lies at y < 0
    em = topology(F, len(P))
    assert edge_runs(F, em)[interior(em)].tolist() == [[0, 1]]
    ang = np.zeros(len(em.E))
    ang[interior(em)] = np.radians(90)
    V = fold_pattern(P, F, ang, em).vertices
    assert V[3, 2] > 0.99  # both panels rise toward +z (the front): a valley seen from the front


def test_loops_that_disagree_are_reported():
    P, F = hexagon_fan(10.0)
    em = topology(F, len(P))
    ang = np.zeros(len(em.E))
    ang[interior(em)] = np.radians(30)  # six valleys round a flat vertex: not a real folded state
    assert fold_pattern(P, F, ang, em).closure_error_max > 1.0
    ang[interior(em)] = 0.0
    assert fold_pattern(P, F, ang, em).closure_error_max < 1e-12


def test_alignment_undoes_a_rigid_motion():
    P, F = grid(3, 3, 5.0)
    V = np.zeros((len(P), 3))
    V[:, :2] = P
    t = np.radians(40)
    R = np.array([[np.cos(t), 0, np.sin(t)], [0, 1, 0], [-np.sin(t), 0, np.cos(t)]])
    W = V @ R.T + [1, 2, 3]
    np.testing.assert_allclose(rigid_align(W, V), V, atol=1e-9)


def test_least_squares_settles_disagreeing_loops():
    from design.refold import relax_fold

    P, F = hexagon_fan(10.0)
    em = topology(F, len(P))
    ang = np.zeros(len(em.E))
    ang[interior(em)] = np.radians(30)
    tree = fold_pattern(P, F, ang, em)
    V = relax_fold(P, F, ang, em, tree, iters=80, hinge_weight=0.1)
    L0 = np.linalg.norm(P[em.E[:, 0]] - P[em.E[:, 1]], axis=1)

    def strain(X):
        return np.abs(np.linalg.norm(X[em.E[:, 0]] - X[em.E[:, 1]], axis=1) / L0 - 1).max()

    assert strain(V) < 0.5 * strain(tree.vertices)
    # every panel keeps folding the same way, most of the way
    got = edge_fold_angles(V, F, em)[interior(em)]
    assert np.all(got > np.radians(5))


def test_least_squares_keeps_a_consistent_fold():
    from design.refold import relax_fold

    P, F = strip(4, 10.0)
    em = topology(F, len(P))
    ang = np.zeros(len(em.E))
    ang[interior(em)] = np.linspace(-1, 1, interior(em).sum())
    tree = fold_pattern(P, F, ang, em)
    V = relax_fold(P, F, ang, em, tree, iters=10)
    np.testing.assert_allclose(rigid_align(V, tree.vertices), tree.vertices, atol=1e-6)


def test_boundary_loop_runs_round_a_cut_slit(tmp_path):
    from fab.bundle_io import read_bundle
    from fab.cutfile import cut_loops, write_svg
    from synth import make_bundle

    P, F = grid(4, 2, 1.0)  # vertex (i, j) is j * 5 + i
    # slit along y = 1 from the left edge to x = 2: duplicate (0, 1) and (1, 1) for the faces above
    dup = {5: len(P), 6: len(P) + 1}
    P = np.vstack([P, P[[5, 6]]])
    top = P[F].mean(1)[:, 1] > 1
    F = F.copy()
    for old, new in dup.items():
        F[top & np.any(F == old, axis=1)] = np.where(F[top & np.any(F == old, axis=1)] == old, new,
                                                     F[top & np.any(F == old, axis=1)])
    loops = cut_loops(F, topology(F, len(P)))
    assert len(loops) == 1 and len(loops[0]) == 12 + 2 + 2  # the outline plus both lips of the slit
    make_bundle(tmp_path / "b", P, F, lambda e: np.zeros(len(e.E)))
    b = read_bundle(tmp_path / "b")
    write_svg(tmp_path / "c.svg", [b.pattern_mm[loops[0]]], np.zeros((4, 2)), np.zeros((0, 2)), 1.0, (10, 10))
    assert (tmp_path / "c.svg").read_text().count('class="cut"') == 1
