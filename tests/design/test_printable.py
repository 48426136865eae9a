"""Design for the printer (design.printable, design.panel_fold): the folds, the solver, the hinge selection."""

import numpy as np
import pytest

from design.closest_point import ClosestPoint
from design.panel_fold import HingeFrame, dihedral, dihedral_gradient, panel_fold
from design.hinge_selection import select_hinges
from design.printable import PrinterFolds, PrintableParameters, coarse_face_count, predicted_print
from design.refold import fold_pattern
from design.topology import topology
from tests.conftest import grid_mesh

ALPHA_MIN = 0.543


def paper_folds(**kw):
    """The paper's fit at 50 um pixels: widths 5-160 px, folds capped at 150 deg."""
    w = np.arange(5, 161) * 0.05
    q = 0.46 + 0.333 * w
    keep = q <= np.radians(150)
    return PrinterFolds(rigid_below_rad=np.radians(3), alpha_min_rad=q[0], alpha_max_rad=np.radians(150),
                        quantized_angles_rad=q[keep], quantized_widths_mm=w[keep], **kw)


def test_dihedral_gradient_matches_finite_differences():
    rng = np.random.default_rng(3)
    pts = [rng.normal(size=(6, 3)) for _ in range(4)]
    G = dihedral_gradient(*pts)
    eps = 1e-6
    for k in range(4):
        for j in range(3):
            up = [p.copy() for p in pts]
            dn = [p.copy() for p in pts]
            up[k][:, j] += eps
            dn[k][:, j] -= eps
            np.testing.assert_allclose(G[:, k, j], (dihedral(*up) - dihedral(*dn)) / (2 * eps), atol=1e-7)


def test_dihedral_sign_is_the_bundle_convention():
    # a valley seen from the front: both panels rise toward +z from the hinge along y
    a, b = np.array([[0.0, 0, 0]]), np.array([[0.0, 1, 0]])
    c, d = np.array([[-1.0, 0.5, 0.3]]), np.array([[1.0, 0.5, 0.3]])
    # face (a, b, c) is counter-clockwise seen from +z when c is on the left of a -> b
    assert dihedral(a, b, c, d)[0] > 0


def test_realized_folds_are_the_nearest_quantized_and_rigid_below_threshold():
    f = paper_folds()
    q = f.quantized_angles_rad
    got = f.realized(np.array([0.01, -0.01, q[3] + 0.2 * (q[4] - q[3]), -(q[3] + 0.8 * (q[4] - q[3])), 10.0]))
    np.testing.assert_allclose(got, [0.0, 0.0, q[3], -q[4], q[-1]])
    assert f.width_mm(np.array([q[7]]))[0] == pytest.approx(0.05 * 12)


def test_printer_folds_refuse_an_inverted_band():
    with pytest.raises(ValueError):
        PrinterFolds(rigid_below_rad=0.1, alpha_min_rad=0.05, alpha_max_rad=1.0)


def _folded_strip():
    """A 4 x 1 strip of squares (two triangles each) folded across its middle by 60 deg: an exact pair."""
    V, F = grid_mesh(5, 2, size=4.0)
    P = V[:, :2].copy()
    X = V.copy()
    right = X[:, 0] > 2.0 + 1e-9
    t = np.radians(60)
    dx = X[right, 0] - 2.0
    X[right, 0] = 2.0 + dx * np.cos(t)
    X[right, 2] = dx * np.sin(t)
    return P, X, F


def test_panel_fold_makes_a_rigid_pair_coplanar_and_keeps_the_pair_exact():
    P, X, F = _folded_strip()
    topo = topology(F, len(P))
    fr = HingeFrame.of(F, topo)
    th = fr.angles(X)
    rigid = np.abs(th) < 1e-9       # every flat hinge is to stay flat; the 60 deg fold is free
    # disturb the pair (not isometric, the flat hinges bent), then ask for it back
    rng = np.random.default_rng(0)
    X0 = X + 0.02 * rng.normal(size=X.shape)
    r = panel_fold(X0, P + 0.01 * rng.normal(size=P.shape), F, rigid, ALPHA_MIN, np.radians(150), frame=fr,
                   iterations=0, exact_iterations=80)
    assert r.max_rel_error < 1e-9
    assert r.rigid_angle_max < 1e-8
    assert r.converged
    # the free hinges still fold: the panels on the two sides are not one plane
    assert np.abs(fr.angles(r.X)[~rigid]).max() > np.radians(45)


def test_predicted_print_of_an_exact_design_with_quantized_folds_is_within_the_quantization():
    P, X, F = _folded_strip()
    from design.fold_angles import fold_angles

    h = fold_angles(X, F)
    f = paper_folds()
    Xp, closure = predicted_print(P, F, h, f)
    # a strip: no loops, the tree fold is exact; the fold differs from 60 deg by at most half a pixel's angle
    step = np.diff(f.quantized_angles_rad).max()
    got = HingeFrame.of(F, topology(F, len(P))).angles(Xp)
    assert np.abs(np.abs(got).max() - np.radians(60)) <= 0.5 * step + 1e-9
    assert closure < 1e-9


def test_coarse_face_count_follows_the_area():
    V, F = grid_mesh(11, 11, size=1.0)
    from design.mesh import Mesh

    m = Mesh(V, F)
    # 100 mm x 100 mm at unit_mm 100; 8 mm triangles: 10000 / (sqrt(3)/4 * 64) = 361
    assert coarse_face_count(m, 100.0, PrintableParameters(panel_edge_mm=8.0)) == 361
    assert coarse_face_count(m, 1.0, PrintableParameters(panel_edge_mm=8.0, min_faces=40)) == 40


@pytest.fixture(scope="module")
def saddle_design():
    """The bundled saddle at a 95 mm diagonal, designed for the paper's fit with 9 mm panels (design.printable)."""
    from design.intake import load_mesh
    from design.mesh import Mesh
    from design.optimize import design_surface
    from design.simplify import simplify
    from tests.conftest import DATA

    mesh, _ = load_mesh(DATA / "cut_torus_inner_saddle.obj")
    mesh = Mesh(mesh.V * (95.0 / mesh.bbox_diagonal), mesh.F)
    params = PrintableParameters(panel_edge_mm=9.0)
    coarse, _ = simplify(mesh, coarse_face_count(mesh, 1.0, params))
    base = design_surface(coarse)
    folds = paper_folds()
    res = select_hinges(base.P, base.X, base.F, folds, ClosestPoint(mesh.V, mesh.F), params, unit_mm=1.0)
    return mesh, folds, res


def test_every_hinge_of_the_printable_saddle_is_rigid_and_flat_or_reachable(saddle_design):
    mesh, folds, res = saddle_design
    h = res.hinges()
    th = np.abs(res.frame.angles(res.X))
    assert th[res.rigid].max() < 1e-6                                   # a rigid pair is coplanar
    free = th[~res.rigid]
    assert free.min() >= folds.alpha_min_rad * (1 - 1e-6)               # no hinge in the dead band
    assert free.max() <= folds.alpha_max_rad * (1 + 1e-6)
    a = np.abs(h.angle_rad)
    assert set(np.flatnonzero(a == 0)) == set(np.flatnonzero(res.rigid[_rows(res, h)]))
    # exactly isometric
    E = topology(res.F, len(res.P)).E
    ratio = np.linalg.norm(res.X[E[:, 0]] - res.X[E[:, 1]], axis=1) / np.linalg.norm(res.P[E[:, 0]] - res.P[E[:, 1]],
                                                                                     axis=1)
    assert np.abs(ratio - 1).max() < 1e-8


def test_no_panel_of_the_printable_saddle_vanishes(saddle_design):
    mesh, folds, res = saddle_design
    from design.panels import check_panels

    assert res.panels_vanished == 0
    # the same check from the hinges the bundle will hold: every panel keeps material the margin clear of its gaps
    topo = topology(res.F, len(res.P))
    h = res.hinges()
    half = np.zeros(len(topo.E))
    key = {tuple(e): k for k, e in enumerate(topo.E.tolist())}
    rows = [key[tuple(sorted((int(a), int(b))))] for a, b in zip(h.v0, h.v1)]
    half[rows] = folds.width_mm(folds.realized(h.angle_rad)) / 2
    check = check_panels(res.P, res.F, topo, half, folds.panel_margin_mm)
    assert check.panel_ok.all()
    # and the panels are the faces joined across the rigid hinges: as many as the rigid hinges leave
    assert len(check.panel_ok) < len(res.F)


def test_the_printable_saddle_prints_as_designed(saddle_design):
    mesh, folds, res = saddle_design
    from design.hausdorff import hausdorff
    from design.refold import rigid_align as align_to

    Xp, _ = predicted_print(res.P, res.F, res.hinges(), folds)
    Xp = align_to(Xp, res.X)
    d = hausdorff(res.X, res.F, mesh.V, mesh.F, samples=5000)
    p = hausdorff(Xp, res.F, mesh.V, mesh.F, samples=5000)
    assert p.mean <= 1.05 * d.mean
    # and the predicted print is the design's shape up to the quantization: within a few tenths of a mm
    assert np.abs(Xp - res.X).max() < 0.5


def _rows(res, h):
    E = topology(res.F, len(res.P)).E
    key = {tuple(sorted(e)): k for k, e in enumerate(E[res.frame.edge].tolist())}
    return np.array([key[tuple(sorted((int(a), int(b))))] for a, b in zip(h.v0, h.v1)])


def test_refold_of_a_tree_is_exact_and_its_angles_come_back():
    P, X, F = _folded_strip()
    topo = topology(F, len(P))
    fr = HingeFrame.of(F, topo)
    ang = np.zeros(len(topo.E))
    ang[fr.edge] = fr.angles(X)
    V = fold_pattern(P, F, ang, topo).vertices
    np.testing.assert_allclose(fr.angles(V), fr.angles(X), atol=1e-9)
