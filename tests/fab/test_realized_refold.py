"""The plan's realized hinge angles re-fold to the design's folded shape within the bound the quantization gives.

Printable designs (``fab design --printer``) of three meshes of 768-1280 faces, each at a 95 mm diagonal with a
panel size the benchmark keeps (benchmarks/results_printable.md), planned by ``fab plan`` with its default policy;
the realized angles are read from the job.yaml it writes. The bound is derived per face corner from the angle
errors themselves (:func:`_deviation_bound`), not chosen.
"""

import pathlib

import numpy as np
import pytest
import yaml

from fab.cli import main

ROOT = pathlib.Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data"
PRINTER = ROOT / "examples" / "printer.yaml"

# mesh, model unit (mm) for a 95 mm bounding-box diagonal, panel edge (mm), cuts
CASES = {
    "saddle-9mm": ("cut_torus_inner_saddle", "49.79", "9", "none"),
    "face-mask-12mm-hybrid": ("face_mask_mediapipe", "3.71955", "12", "hybrid"),
    "sphere-cap-12mm": ("cut_sphere_cap", "7.2612", "12", "none"),
}

# floating-point allowance of the comparisons (mm per mm of diagonal): each fold composes a few dozen 3x3
# rotations, each rounded at ~1e-15 relative
FLOAT_REL = 1e-12
# the bundle's folded.obj against the design angles' own re-fold: both are the exact design, written and read
# back in full precision (observed below 1e-10 relative); far below the quantization's effect (1e-3 relative)
CROSS_REL = 1e-8
# job.yaml writes angles with 6 decimals
JOB_ROUND_RAD = 5e-7


@pytest.fixture(scope="module", params=list(CASES), ids=list(CASES))
def planned(request, tmp_path_factory):
    """(bundle, job.yaml as read) of a printable design planned with the default policy."""
    from fab.bundle_io import read_bundle

    mesh, unit_mm, panel_mm, cuts = CASES[request.param]
    tmp = tmp_path_factory.mktemp(request.param)
    design, job = tmp / "design", tmp / "job"
    assert main(["-q", "design", str(DATA / f"{mesh}.obj"), "-o", str(design), "--printer", str(PRINTER),
                 "--unit-mm", unit_mm, "--panel-mm", panel_mm, "--cuts", cuts]) == 0
    assert main(["-q", "plan", str(design), "--printer", str(PRINTER), "-o", str(job)]) == 0
    doc = yaml.load((job / "job.yaml").read_text(), Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    return read_bundle(design), doc


def _tree_path_hinges(P, F, topo, edges):
    """(len(edges), m) bool: whether edge ``edges[i]`` is on face f's path from the root in fold_pattern's tree.

    Read from fold_pattern itself rather than rebuilt: folded by that edge alone, a face moves exactly when the
    edge lies on its tree path (an off-tree edge moves no face); every other rotation is the identity, exactly.
    """
    from design.refold import fold_pattern

    flat = fold_pattern(P, F, np.zeros(len(topo.E)), topo).face_vertices
    on = np.zeros((len(edges), len(F)), bool)
    for i, e in enumerate(edges):
        one = np.zeros(len(topo.E))
        one[e] = 0.5
        on[i] = np.abs(fold_pattern(P, F, one, topo).face_vertices - flat).max(axis=(1, 2)) > 0
    return on


def _distance_to_lines(X, a, b):
    """Distance (..., ) of points X (..., 3) to the line through a, b (3,)."""
    u = (b - a) / np.linalg.norm(b - a)
    d = X - a
    return np.linalg.norm(d - (d @ u)[..., None] * u, axis=-1)


def _deviation_bound(F, topo, fold_design, delta, edges, on_path):
    """(m, 3) mm: how far each face corner of the realized tree fold can be from the design's tree fold.

    fold_pattern places face f by T_f = G_1 ... G_k, G_i the rotation about the pattern line of the i-th hinge on
    f's tree path by that hinge's angle. The design angles and the realized ones use the same tree and root, so
    T'_f p - T_f p = sum_i G'_1..G'_(i-1) (G'_i - G_i) G_(i+1)..G_k p: in term i a rigid motion of the move of
    q = G_(i+1)..G_k p by two rotations about one axis whose angles differ by delta_i, which is at most
    |delta_i| r_i (a chord is no longer than its arc), r_i the distance of q to that axis. The rigid motion
    G_1..G_i (G_i fixes its axis) takes q to p's corner of f in the design's tree fold and the axis to hinge i's
    edge there, and keeps distances: r_i is measured in the design's tree fold, exactly.
    """
    B = np.zeros(F.shape)
    fv = fold_design.face_vertices
    for e, on in zip(edges, on_path):
        if not on.any():
            continue                  # off the tree: the tree fold does not use this hinge's angle
        f0 = topo.EF[e, 0]
        ka, kb = (int(np.flatnonzero(F[f0] == v)[0]) for v in topo.E[e])
        B[on] += abs(delta[e]) * _distance_to_lines(fv[on], fv[f0, ka], fv[f0, kb])
    return B


def test_realized_angles_refold_to_the_design_within_the_quantization_bound(planned):
    from design.refold import fold_pattern, rigid_align
    from fab.bundle_io import hinge_edge_ids, pattern_topology
    from fab.hinge_widths import load_calibration
    from fab.printer_profile import load_profile

    bundle, doc = planned
    rows = doc["hinges"]
    assert [(r["v0"], r["v1"]) for r in rows] == [tuple(v) for v in bundle.hinge_v.tolist()]
    design = bundle.hinge_angle_rad
    realized = np.array([r["realized_angle_rad"] for r in rows])
    P, F = bundle.pattern_mm, bundle.faces
    topo = pattern_topology(bundle)
    hinge = hinge_edge_ids(bundle, topo)
    used = np.unique(F)
    diag = float(np.linalg.norm(np.ptp(bundle.folded_mm[used], axis=0)))

    # the quantization: a rigid hinge stays flat; a folding one is off by at most the angle half a pixel of width
    # makes (its width rounded to whole pixels, a pixel no wider than the larger pitch), read through the
    # monotone law
    cal = load_calibration(None, load_profile(PRINTER))
    flat = design == 0
    assert np.all(realized[flat] == 0)
    half_px_mm = max(doc["projector"]["pitch_x_um"], doc["projector"]["pitch_y_um"]) / 2000
    w = cal.widths_for_angles(np.abs(design[~flat])).width_mm
    a = np.abs(design[~flat])
    half_px_rad = np.maximum(cal.angle_rad(w + half_px_mm) - a, a - cal.angle_rad(w - half_px_mm))
    assert np.all(np.abs(realized - design)[~flat] <= half_px_rad + JOB_ROUND_RAD)

    edge_design = np.zeros(len(topo.E))
    edge_design[hinge] = design
    edge_real = np.zeros(len(topo.E))
    edge_real[hinge] = realized
    delta = edge_real - edge_design
    fold_d = fold_pattern(P, F, edge_design, topo)
    fold_r = fold_pattern(P, F, edge_real, topo)

    # cross-check: the design angles alone re-fold to the bundle's folded shape (placed on it by one rigid fit),
    # and their loops close; so the design's tree fold stands for the design's folded shape
    X = np.zeros_like(fold_d.vertices)
    X[used] = rigid_align(bundle.folded_mm[used], fold_d.vertices[used])
    cross = np.linalg.norm(X - fold_d.vertices, axis=1)
    assert cross.max() <= CROSS_REL * diag
    assert fold_d.closure_error_max <= CROSS_REL * diag
    # same tree and root: the root face sits at its pattern place in both folds, no alignment between them
    assert np.any(np.all(fold_r.face_vertices == fold_d.face_vertices, axis=(1, 2)))

    changed = np.flatnonzero(delta)
    on_path = _tree_path_hinges(P, F, topo, changed)
    B = _deviation_bound(F, topo, fold_d, delta, changed, on_path)
    slack = FLOAT_REL * diag

    # every face corner of the realized tree fold is within its bound of the design's
    dev_corner = np.linalg.norm(fold_r.face_vertices - fold_d.face_vertices, axis=2)
    assert np.all(dev_corner <= B + slack)
    # a vertex is the mean of its corners in both folds: within the largest of its corners' bounds; and so within
    # that plus the cross-check's residual of the bundle's folded shape, vertex by vertex
    Bv = np.zeros(len(P))
    np.maximum.at(Bv, F.ravel(), B.ravel())
    dev_v = np.linalg.norm(fold_r.vertices - X, axis=1)
    assert np.all(dev_v[used] <= Bv[used] + cross[used] + slack)
    # loops: where hinges close a loop, the realized angles need not (their tree fold ignores the off-tree
    # hinges' angles); what a corner can be from its vertex, the loop closure, follows from the bounds above
    gap_r = np.linalg.norm(fold_r.face_vertices - fold_r.vertices[F], axis=2)
    gap_d = np.linalg.norm(fold_d.face_vertices - fold_d.vertices[F], axis=2)
    assert np.all(gap_r <= B + Bv[F] + gap_d + 2 * slack)

    # and the bound is not vacuous: small against the part (a few tenths of a percent of the diagonal here),
    # while the realized fold visibly differs from the design's, because angles on the tree do
    assert Bv.max() <= 0.02 * diag
    assert np.abs(delta[changed[on_path.any(axis=1)]]).max(initial=0.0) >= 1e-3
    assert dev_v[used].max() >= 1e-4 * diag


def test_every_hinge_is_rigid_and_coplanar_or_reachable_and_no_panel_vanishes(planned):
    # the same three designs: what the issue asks of every printable design, on meshes of a few hundred faces
    import json

    from design.panel_fold import HingeFrame
    from fab.bundle_io import hinge_edge_ids, pattern_topology

    bundle, _ = planned
    folds = bundle.report["printable"]["folds"]
    a = np.abs(bundle.hinge_angle_rad)
    free = a != 0
    assert free.any() and (~free).any()
    assert a[free].min() >= folds["alpha_min_rad"] * (1 - 1e-6)          # none in the dead band
    assert a[free].max() <= folds["alpha_max_rad"] * (1 + 1e-6)
    # a rigid hinge's two faces are coplanar in the folded shape (one flat panel), measured on the bundle's
    # folded.obj, not taken from hinges.csv
    topo = pattern_topology(bundle)
    frame = HingeFrame.of(bundle.faces, topo)
    by_edge = dict(zip(frame.edge.tolist(), np.abs(frame.angles(bundle.folded_mm)).tolist()))
    dihedral = np.array([by_edge[e] for e in hinge_edge_ids(bundle, topo).tolist()])
    assert dihedral[~free].max() < 1e-6
    assert np.abs(dihedral[free] - a[free]).max() < 1e-6
    rep = json.loads((bundle.path.parent / "job" / "report.json").read_text())
    assert rep["hinges"]["unreachable"] == []
    assert rep["panels_vanished"] == 0
