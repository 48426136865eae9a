"""From a design bundle, a printer profile and a calibration to everything a print needs (in memory).

:func:`make_plan` computes; :mod:`fab.job_dir` writes. Steps: hinge widths for the design angles (calibration,
policy) -> placement on the build plane -> widths quantized to pixels across each placed hinge -> shrunk panels,
constraining strips, fiducials -> the four masks -> the predicted shape from the realized angles.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np

from fab.bundle_io import Bundle
from fab.errors import FabError
from fab.hinge_widths import HingeWidths, hinge_widths
from fab.masks import (MaskGeometry, fiducial_centres, hinge_strips, measure_gaps, pitch_along, render_layers,
                       shrunk_panels)
from fab.placement import Placement, place
from fab.predicted import dihedral_angles, fold_pattern, hausdorff, relax_fold, rigid_align
from fab.printer_profile import PrinterProfile
from fab.topology import EdgeMap, edge_map, hinge_edge_ids

log = logging.getLogger(__name__)


@dataclass
class Plan:
    """The computed job: geometry in build-plane mm, widths, masks, predicted shape, and the report dict."""

    bundle: Bundle
    profile: PrinterProfile
    placement: Placement
    Q: np.ndarray                 # (n, 2) placed pattern, build-plane mm (front side)
    emap: EdgeMap
    hinge_edges: np.ndarray       # (k,) edge id of each hinges.csv row
    widths: HingeWidths
    geometry: MaskGeometry
    masks: dict                   # name -> (H, W) uint8
    predicted: np.ndarray         # (n, 3) mm, aligned to the design's folded shape
    box_mm: tuple                 # (lo, hi) of the pattern in the build plane
    film_box_mm: tuple
    report: dict = field(default_factory=dict)


def _unit_normals(Q, edges):
    t = Q[edges[:, 1]] - Q[edges[:, 0]]
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    return np.stack([-t[:, 1], t[:, 0]], 1)


def _shared_edges(emap: EdgeMap, half: np.ndarray, ok: np.ndarray) -> np.ndarray:
    """(m, 3) bool: face f's edge k is rigid (no gap) and the face across it is printed too."""
    fe = emap.face_edges
    fo = emap.faces_of[fe]                                   # (m, 3, 2)
    me = np.arange(len(fe))[:, None]
    other = np.where(fo[..., 0] == me, fo[..., 1], fo[..., 0])
    return (half[fe] == 0) & (other >= 0) & ok[np.maximum(other, 0)] & ok[:, None]


def cut_side_edges(emap: EdgeMap, vertex_source) -> np.ndarray:
    """Ids of the pattern's boundary edges that are one side of a cut: another boundary edge comes from the same
    input edge (``vertex_source``: the input vertex of each pattern vertex). The input's own boundary is not."""
    b = np.flatnonzero(~emap.interior)
    if vertex_source is None or not len(b):
        return np.zeros(0, dtype=np.int64)
    src = np.asarray(vertex_source, dtype=np.int64)[emap.edges[b]]
    key = np.sort(src, axis=1)
    _, inv, count = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    return b[count[inv.reshape(-1)] > 1]


def make_plan(bundle: Bundle, profile: PrinterProfile, cal, policy: str = "error", progress=None,
              measure_max: int = 600) -> Plan:
    """Compute a job (see module doc).

    Raises
    ------
    FabError
        If the pattern does not fit, an angle is unreachable under ``policy`` ``error``, or the bundle is
        inconsistent.
    """
    progress = progress or (lambda *a, **k: None)
    t0 = time.perf_counter()
    timings = {}
    pr = profile.raw
    mk = profile.masks
    pitch = (profile.pitch_x_mm, profile.pitch_y_mm)
    image_mm = (profile.width_px * pitch[0], profile.height_px * pitch[1])
    F = bundle.faces
    emap = edge_map(F)
    hedges = hinge_edge_ids(emap, bundle.hinge_v, str(bundle.path / "hinges.csv"))
    if len(np.unique(hedges)) != len(hedges):
        raise FabError(f"{bundle.path / 'hinges.csv'}: a hinge is listed twice")
    warnings = []
    n_missing = int(emap.interior.sum() - len(hedges))
    if n_missing:
        warnings.append(f"{n_missing} interior edge(s) of pattern.obj are not in hinges.csv; printed rigid")

    progress("placement")
    r_fid = mk["fiducial_diameter_mm"] / 2
    border = mk["fiducial_inset_mm"] + 2 * r_fid
    placement = place(bundle.pattern_mm, profile.usable_area_mm(), image_mm, border_mm=border)
    Q = placement.to_build(bundle.pattern_mm)
    used = np.unique(F)
    lo, hi = Q[used].min(0), Q[used].max(0)

    progress("hinge widths")
    nrm = _unit_normals(Q, emap.edges[hedges]) if len(hedges) else np.zeros((0, 2))
    p_n = pitch_along(nrm, pitch)
    widths = hinge_widths(cal, bundle.hinge_angle_rad, p_n, policy=policy)
    timings["widths_s"] = time.perf_counter() - t0

    progress("geometry")
    half = np.zeros(len(emap.edges))
    half[hedges] = widths.realized_width_mm / 2
    # the two sides of a cut keep ``cut_clearance_mm`` of bare film between their panels: a slit closed in the
    # pattern (design.kirigami) has its sides at one line, where panels printed up to it would cure into one
    cut_sides = (cut_side_edges(emap, bundle.report.get("vertex_source")) if mk["cut_clearance_mm"] > 0
                 else np.zeros(0, dtype=np.int64))
    half[cut_sides] = mk["cut_clearance_mm"] / 2
    panels, ok = shrunk_panels(Q, F, emap.face_edges, half)
    if not np.all(ok):
        warnings.append(f"{int((~ok).sum())} panel(s) are narrower than their hinges and vanish: faces "
                        + ", ".join(map(str, np.nonzero(~ok)[0][:20])) + (" ..." if (~ok).sum() > 20 else ""))
    active = widths.n_px > 0
    sh = widths.realized_width_mm / 2 + mk["constraining_margin_mm"]
    sel_front = active & (widths.realized_angle_rad < 0)   # mountain: fold toward the back, hold the front
    sel_back = active & (widths.realized_angle_rad > 0)    # valley: fold toward the front, hold the back
    strips_front = hinge_strips(Q, emap.edges[hedges[sel_front]], sh[sel_front])
    strips_back = hinge_strips(Q, emap.edges[hedges[sel_back]], sh[sel_back])
    fl, fh = lo - mk["fiducial_inset_mm"] - r_fid, hi + mk["fiducial_inset_mm"] + r_fid
    geom = MaskGeometry(panels=panels, panel_ok=ok, strips_front=strips_front, strips_back=strips_back,
                        fiducials=fiducial_centres(fl, fh), fiducial_radius_mm=r_fid,
                        panel_shared=_shared_edges(emap, half, ok),
                        # hinge gaps, then the cuts' clearances: cleared from the body masks, as a face's corner
                        # at a cut's vertex would otherwise reach into it
                        gaps=np.concatenate([
                            hinge_strips(Q, emap.edges[hedges[active]], widths.realized_width_mm[active] / 2),
                            hinge_strips(Q, emap.edges[cut_sides], half[cut_sides])]))
    film_m = max(mk["film_margin_mm"], mk["fiducial_inset_mm"] + 2 * r_fid + 1.0)

    progress("masks")
    t1 = time.perf_counter()
    masks = render_layers(geom, profile.width_px, profile.height_px, pitch, mk["supersample"], pr["flip_axis"],
                          pr["projector"]["mirror_x"], pr["projector"]["mirror_y"])
    timings["masks_s"] = time.perf_counter() - t1

    progress("gap check")
    t_gap = time.perf_counter()
    gap = {}
    cand = np.nonzero(active)[0]
    if len(cand):
        Lpx = np.linalg.norm(Q[emap.edges[hedges[cand], 1]] - Q[emap.edges[hedges[cand], 0]], axis=1) / p_n[cand]
        cand = cand[Lpx > 8]
    if len(cand):
        rng = np.random.default_rng(0)
        if len(cand) > measure_max:
            cand = np.sort(rng.choice(cand, measure_max, replace=False))
        front = masks["body_front"]
        if pr["projector"]["mirror_x"]:
            front = front[:, ::-1]
        if pr["projector"]["mirror_y"]:
            front = front[::-1]
        ef = emap.faces_of[hedges[cand]]
        both = ok[ef[:, 0]] & ok[ef[:, 1]]
        cand, ef = cand[both], ef[both]
        act = np.nonzero(active)[0]
        pos = np.full(len(widths.n_px), -1)
        pos[cand] = np.arange(len(cand))
        meas, pn = measure_gaps(front, Q, emap.edges[hedges[cand]], widths.realized_width_mm[cand], pitch,
                                panels=panels[ef], obstacles=geom.gaps,
                                obstacle_ids=np.concatenate([pos[act], np.full(len(cut_sides), -1)]))
        good = np.isfinite(meas)
        err_px = (meas[good] - widths.realized_width_mm[cand][good]) / pn[good]
        if len(err_px):
            gap = {"hinges_measured": int(len(err_px)), "error_px_max_abs": float(np.abs(err_px).max()),
                   "error_px_mean": float(err_px.mean()), "error_px_rms": float(np.sqrt(np.mean(err_px ** 2))),
                   "method": "gray profile across the gap, isolated stations only"}

    timings["gap_check_s"] = time.perf_counter() - t_gap
    progress("predicted shape")
    t2 = time.perf_counter()
    edge_real = np.zeros(len(emap.edges))
    edge_real[hedges] = widths.realized_angle_rad
    edge_design = np.zeros(len(emap.edges))
    edge_design[hedges] = bundle.hinge_angle_rad
    fold_r = fold_pattern(bundle.pattern_mm, F, edge_real, emap)
    fold_d = fold_pattern(bundle.pattern_mm, F, edge_design, emap)
    target = bundle.folded_mm
    diag = float(np.linalg.norm(np.ptp(target[used], axis=0)))
    tol = 1e-6 * max(diag, 1.0)

    def settle(fold, edge_angle, iters):
        """The tree fold, or where its loops disagree the least-squares state (rigid panels first)."""
        if fold.closure_error_max <= tol:
            return fold.vertices, "spanning tree"
        return relax_fold(bundle.pattern_mm, F, edge_angle, emap, fold, iters=iters, hinge_weight=0.1), \
            "spanning tree + least squares (loops disagree)"

    def figures(V, edge_angle):
        A = np.zeros_like(V)
        A[used] = rigid_align(V[used], target[used])
        h = hausdorff(A, F, target, F)
        da = np.angle(np.exp(1j * (dihedral_angles(V, F, emap)[hedges] - edge_angle[hedges])))
        L0 = np.linalg.norm(bundle.pattern_mm[emap.edges[:, 0]] - bundle.pattern_mm[emap.edges[:, 1]], axis=1)
        L1 = np.linalg.norm(V[emap.edges[:, 0]] - V[emap.edges[:, 1]], axis=1)
        strain = np.abs(L1 / np.maximum(L0, 1e-300) - 1)
        return A, h, {"angle_residual_rad_rms": float(np.sqrt(np.mean(da ** 2))) if len(da) else 0.0,
                      "angle_residual_rad_max": float(np.abs(da).max(initial=0.0)),
                      "edge_strain_max": float(strain.max(initial=0.0))}

    Vr, method_r = settle(fold_r, edge_real, 40)
    Vd, method_d = settle(fold_d, edge_design, 20)
    predicted, h_pred, fit_r = figures(Vr, edge_real)
    _, h_refold, fit_d = figures(Vd, edge_design)
    realized_check = None if fold_r.closure_error_max > tol else fit_r["angle_residual_rad_max"] < 1e-6
    timings["predicted_s"] = time.perf_counter() - t2
    timings["total_s"] = time.perf_counter() - t0

    st = widths.status
    unreach = [int(i) for i in np.nonzero(widths.unreachable)[0]]
    dq = widths.realized_angle_rad - bundle.hinge_angle_rad
    report = {
        "policy": policy,
        "calibration": {k: (list(v) if isinstance(v, tuple) else v) for k in
                        ("label", "source", "a_rad", "b", "h_mm", "d_mm", "range_width_mm", "rigid_below_rad")
                        if isinstance(v := getattr(cal, k, None), (int, float, str, tuple))},
        "placement": {"rotation_deg": float(np.degrees(placement.theta_rad)), "pattern_box_mm": list(placement.size_mm),
                      "required_mm": list(placement.required_mm), "usable_mm": list(placement.usable_mm),
                      "box_lo_mm": lo.tolist(), "box_hi_mm": hi.tolist()},
        "hinges": {"count": int(len(st)), "rigid": int((st == "rigid").sum()), "ok": int((st == "ok").sum()),
                   "snapped": int((st == "snapped").sum()), "clamped": int((st == "clamped").sum()),
                   "valley": int(sel_back.sum()), "mountain": int(sel_front.sum()),
                   "unreachable": [{"id": i, "angle_rad": float(bundle.hinge_angle_rad[i]), "status": str(st[i]),
                                    "realized_angle_rad": float(widths.realized_angle_rad[i])} for i in unreach],
                   "angle_error_rad_max_abs": float(np.abs(dq).max(initial=0.0)),
                   "angle_error_rad_rms": float(np.sqrt(np.mean(dq ** 2))) if len(dq) else 0.0},
        "gap_measurement": gap,
        "panels_vanished": int((~ok).sum()),
        "predicted": {"hausdorff_max_mm": h_pred["max"], "hausdorff_mean_mm": h_pred["mean"],
                      "hausdorff_max_rel": h_pred["max"] / diag if diag else 0.0, "diagonal_mm": diag,
                      "sampling_resolution_mm": h_pred["resolution"],
                      "closure_error_max_mm": fold_r.closure_error_max, "method": method_r, **fit_r,
                      "design_refold_hausdorff_max_mm": h_refold["max"],
                      "design_refold_hausdorff_mean_mm": h_refold["mean"],
                      "design_refold_closure_error_max_mm": fold_d.closure_error_max,
                      "design_refold_method": method_d,
                      "design_refold_angle_residual_rad_max": fit_d["angle_residual_rad_max"],
                      "realized_angles_reproduced": realized_check},
        "warnings": warnings,
        "timings": timings,
    }
    for w in warnings:
        log.info(w)  # the CLI shows the warnings once, from the report
    return Plan(bundle=bundle, profile=profile, placement=placement, Q=Q, emap=emap, hinge_edges=hedges,
                widths=widths, geometry=geom, masks=masks, predicted=predicted, box_mm=(lo, hi),
                film_box_mm=(lo - film_m, hi + film_m), report=report)
