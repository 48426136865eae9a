"""From a design bundle, a printer profile and a calibration to everything a print needs (in memory).

:func:`make_plan` computes; :mod:`fab.job` writes. Its steps, each a function of this module: the pattern's
edges and hinges (:func:`hinge_edges`) -> placement on the build plane (:func:`placement`) -> hinge widths for
the design angles (calibration, policy), quantized to pixels across each placed hinge (:func:`widths`) -> shrunk
panels, constraining strips, fiducials (:func:`geometry`) -> the four masks (:func:`masks`) -> the hinge gaps
measured on the front body mask (:func:`gap_check`) -> the predicted shape from the realized angles
(:mod:`fab.plan_predicted`) -> the report (:func:`plan_report`).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np

from design.panels import PanelCheck, check_panels
from design.topology import Topology, edge_runs
from fab.bundle_io import Bundle, hinge_edge_ids, pattern_topology
from fab.hinge_widths import HingeWidths, hinge_widths
from fab.masks import (MaskGeometry, fiducial_centres, hinge_strips, measure_gaps, pitch_along, render_layers,
                       shrunk_panels)
from fab.placement import Placement, place
from fab.plan_predicted import PredictedShape, predicted_shape
from fab.printer_profile import PrinterProfile

log = logging.getLogger(__name__)

# the calibration's entries a job's report.json names it by (those it has: a monotone law has no a_rad, b)
CALIBRATION_KEYS = ("label", "source", "a_rad", "b", "h_mm", "d_mm", "range_width_mm", "rigid_below_rad")


@dataclass(frozen=True)
class PlanEdges:
    """The pattern's edges as the plan uses them.

    Attributes
    ----------
    topo : design.topology.Topology of the bundle's faces.
    runs : (E, 2) int64, each edge as it runs in its first face (design.topology.edge_runs).
    hinges : (k,) int64, the edge of each hinges.csv row.
    """

    topo: Topology
    runs: np.ndarray
    hinges: np.ndarray

    @property
    def interior(self) -> np.ndarray:
        return self.topo.EF[:, 1] >= 0


@dataclass(frozen=True)
class Placed:
    """The pattern on the build plane: the placement, the placed vertices Q (n, 2) mm, and the box of the used
    ones (lo, hi)."""

    placement: Placement
    Q: np.ndarray
    lo: np.ndarray
    hi: np.ndarray


@dataclass(frozen=True)
class Geometry:
    """What the masks are drawn from: the mask geometry, each edge's half gap (E,) mm (hinges: half their
    realized width; the sides of a cut: half the cut clearance), the cut sides' edge ids, and the panels (faces
    joined across rigid hinges) with the solid material each keeps ``masks.min_panel_inradius_mm`` clear of its
    gaps (design.panels)."""

    masks: MaskGeometry
    half_gap_mm: np.ndarray
    cut_sides: np.ndarray
    panels: PanelCheck


@dataclass
class Plan:
    """The computed job: geometry in build-plane mm, widths, masks, predicted shape, and the report dict."""

    bundle: Bundle
    profile: PrinterProfile
    placement: Placement
    Q: np.ndarray                 # (n, 2) placed pattern, build-plane mm (front side)
    edges: PlanEdges
    widths: HingeWidths
    geometry: MaskGeometry
    masks: dict                   # name -> (H, W) uint8
    predicted: np.ndarray         # (n, 3) mm, aligned to the design's folded shape
    box_mm: tuple                 # (lo, hi) of the pattern in the build plane
    film_box_mm: tuple
    report: dict = field(default_factory=dict)

    @property
    def topo(self) -> Topology:
        return self.edges.topo

    @property
    def hinge_edges(self) -> np.ndarray:
        """(k,) the edge id of each hinges.csv row."""
        return self.edges.hinges


def make_plan(bundle: Bundle, profile: PrinterProfile, cal, policy: str = "error", progress=None,
              measure_max: int = 600) -> Plan:
    """Compute a job (see module doc).

    Parameters
    ----------
    cal : calibration.Calibration
    policy : one of calibration.POLICIES, for the angles outside the calibrated range.
    measure_max : the most hinge gaps the gap check measures.

    Raises
    ------
    FabError
        If the pattern does not fit, an angle is unreachable under ``policy`` ``error``, or the bundle is
        inconsistent.
    """
    progress = progress or (lambda *a, **k: None)
    t0 = time.perf_counter()
    timings = {}
    edges = hinge_edges(bundle)
    warnings = []
    n_missing = int(edges.interior.sum() - len(edges.hinges))
    if n_missing:
        warnings.append(f"{n_missing} interior edge(s) of pattern.obj are not in hinges.csv; printed rigid")
    progress("placement")
    placed = placement(bundle, profile)
    progress("hinge widths")
    w, p_n = widths(bundle, edges, placed, profile, cal, policy)
    timings["widths_s"] = time.perf_counter() - t0
    progress("geometry")
    geom = geometry(bundle, edges, placed, w, profile)
    gone = geom.panels.vanished
    if len(gone):
        first = [int(geom.panels.faces_of(k)[0]) for k in gone[:20]]
        warnings.append(f"{len(gone)} panel(s) are narrower than their hinges and vanish (no solid material "
                        f"{profile.masks['min_panel_inradius_mm']:g} mm clear of the gaps): the panels of faces "
                        + ", ".join(map(str, first)) + (" ..." if len(gone) > 20 else ""))
    progress("masks")
    t1 = time.perf_counter()
    images = masks(geom.masks, profile)
    timings["masks_s"] = time.perf_counter() - t1
    progress("gap check")
    t_gap = time.perf_counter()
    gap = gap_check(images["body_front"], edges, placed.Q, w, p_n, geom, profile, measure_max)
    timings["gap_check_s"] = time.perf_counter() - t_gap
    progress("predicted shape")
    t2 = time.perf_counter()
    pred = predicted_shape(bundle, edges.topo, edges.hinges, w.realized_angle_rad)
    timings["predicted_s"] = time.perf_counter() - t2
    timings["total_s"] = time.perf_counter() - t0
    report = plan_report(bundle, cal, policy, placed, w, geom, gap, pred, warnings, timings)
    for text in warnings:
        log.info(text)  # the CLI shows the warnings once, from the report
    mk = profile.masks
    film_m = max(mk["film_margin_mm"], mk["fiducial_inset_mm"] + mk["fiducial_diameter_mm"] + 1.0)
    return Plan(bundle=bundle, profile=profile, placement=placed.placement, Q=placed.Q, edges=edges, widths=w,
                geometry=geom.masks, masks=images, predicted=pred.vertices, box_mm=(placed.lo, placed.hi),
                film_box_mm=(placed.lo - film_m, placed.hi + film_m), report=report)


def hinge_edges(bundle: Bundle) -> PlanEdges:
    """The pattern's topology and the edge of each hinge.

    Raises
    ------
    FabError
        For a non-manifold pattern, a hinge that is not an interior edge, or one listed twice.
    """
    topo = pattern_topology(bundle)
    return PlanEdges(topo=topo, runs=edge_runs(bundle.faces, topo), hinges=hinge_edge_ids(bundle, topo))


def placement(bundle: Bundle, profile: PrinterProfile) -> Placed:
    """Place the pattern in the usable area, with room for the fiducials round it.

    Raises
    ------
    FabError
        If the pattern does not fit.
    """
    mk = profile.masks
    image_mm = (profile.width_px * profile.pitch_x_mm, profile.height_px * profile.pitch_y_mm)
    border = mk["fiducial_inset_mm"] + mk["fiducial_diameter_mm"]
    p = place(bundle.pattern_mm, profile.usable_area_mm(), image_mm, border_mm=border)
    Q = p.to_build(bundle.pattern_mm)
    used = np.unique(bundle.faces)
    return Placed(placement=p, Q=Q, lo=Q[used].min(0), hi=Q[used].max(0))


def widths(bundle: Bundle, edges: PlanEdges, placed: Placed, profile: PrinterProfile, cal,
           policy: str) -> tuple[HingeWidths, np.ndarray]:
    """The hinge widths (fab.hinge_widths) and the pitch across each placed hinge (k,) mm.

    Raises
    ------
    FabError
        With policy ``error``, when any non-rigid angle is outside the calibrated range.
    """
    nrm = (_unit_normals(placed.Q, edges.runs[edges.hinges]) if len(edges.hinges) else np.zeros((0, 2)))
    p_n = pitch_along(nrm, (profile.pitch_x_mm, profile.pitch_y_mm))
    return hinge_widths(cal, bundle.hinge_angle_rad, p_n, policy=policy), p_n


def geometry(bundle: Bundle, edges: PlanEdges, placed: Placed, w: HingeWidths, profile: PrinterProfile) -> Geometry:
    """Shrunk panels, constraining strips on the side each hinge folds away from, gaps and fiducials."""
    mk = profile.masks
    Q, F, runs, hinges = placed.Q, bundle.faces, edges.runs, edges.hinges
    half = np.zeros(len(runs))
    half[hinges] = w.realized_width_mm / 2
    # the two sides of a cut keep ``cut_clearance_mm`` of bare film between their panels: a slit closed in the
    # pattern (design.kirigami) has its sides at one line, where panels printed up to it would cure into one
    cut_sides = (cut_side_edges(edges.topo, bundle.report.get("vertex_source")) if mk["cut_clearance_mm"] > 0
                 else np.zeros(0, dtype=np.int64))
    half[cut_sides] = mk["cut_clearance_mm"] / 2
    panels, ok = shrunk_panels(Q, F, edges.topo.FE, half)
    active = w.n_px > 0
    sh = w.realized_width_mm / 2 + mk["constraining_margin_mm"]
    sel_front = active & (w.realized_angle_rad < 0)   # mountain: fold toward the back, hold the front
    sel_back = active & (w.realized_angle_rad > 0)    # valley: fold toward the front, hold the back
    r_fid = mk["fiducial_diameter_mm"] / 2
    geom = MaskGeometry(panels=panels, panel_ok=ok,
                        strips_front=hinge_strips(Q, runs[hinges[sel_front]], sh[sel_front]),
                        strips_back=hinge_strips(Q, runs[hinges[sel_back]], sh[sel_back]),
                        fiducials=fiducial_centres(placed.lo - mk["fiducial_inset_mm"] - r_fid,
                                                  placed.hi + mk["fiducial_inset_mm"] + r_fid),
                        fiducial_radius_mm=r_fid,
                        panel_shared=_shared_edges(edges.topo, half, ok),
                        # hinge gaps, then the cuts' clearances: cleared from the body masks, as a face's corner
                        # at a cut's vertex would otherwise reach into it
                        gaps=np.concatenate([
                            hinge_strips(Q, runs[hinges[active]], w.realized_width_mm[active] / 2),
                            hinge_strips(Q, runs[cut_sides], half[cut_sides])]))
    return Geometry(masks=geom, half_gap_mm=half, cut_sides=cut_sides,
                    panels=check_panels(Q, F, edges.topo, half, mk["min_panel_inradius_mm"]))


def masks(geom: MaskGeometry, profile: PrinterProfile) -> dict:
    """The four mask images (fab.masks.render_layers) at the projector's size and orientation."""
    pr = profile.raw
    return render_layers(geom, profile.width_px, profile.height_px, (profile.pitch_x_mm, profile.pitch_y_mm),
                         profile.masks["supersample"], pr["flip_axis"], pr["projector"]["mirror_x"],
                         pr["projector"]["mirror_y"])


def gap_check(body_front: np.ndarray, edges: PlanEdges, Q: np.ndarray, w: HingeWidths, p_n: np.ndarray,
              geom: Geometry, profile: PrinterProfile, measure_max: int) -> dict:
    """The hinge gaps measured on the front body mask against their realized widths, in pixels (at most
    ``measure_max`` hinges longer than 8 pixels, between two printed panels); {} when none qualifies."""
    runs, hinges = edges.runs, edges.hinges
    active = w.n_px > 0
    cand = np.nonzero(active)[0]
    if len(cand):
        Lpx = np.linalg.norm(Q[runs[hinges[cand], 1]] - Q[runs[hinges[cand], 0]], axis=1) / p_n[cand]
        cand = cand[Lpx > 8]
    if not len(cand):
        return {}
    if len(cand) > measure_max:
        cand = np.sort(np.random.default_rng(0).choice(cand, measure_max, replace=False))
    projector = profile.raw["projector"]
    front = body_front[:, ::-1] if projector["mirror_x"] else body_front
    front = front[::-1] if projector["mirror_y"] else front
    ok = geom.masks.panel_ok
    ef = edges.topo.EF[hinges[cand]]
    both = ok[ef[:, 0]] & ok[ef[:, 1]]
    cand, ef = cand[both], ef[both]
    pos = np.full(len(w.n_px), -1)
    pos[cand] = np.arange(len(cand))
    meas, pn = measure_gaps(front, Q, runs[hinges[cand]], w.realized_width_mm[cand],
                            (profile.pitch_x_mm, profile.pitch_y_mm), panels=geom.masks.panels[ef],
                            obstacles=geom.masks.gaps,
                            obstacle_ids=np.concatenate([pos[np.nonzero(active)[0]],
                                                         np.full(len(geom.cut_sides), -1)]))
    good = np.isfinite(meas)
    err_px = (meas[good] - w.realized_width_mm[cand][good]) / pn[good]
    if not len(err_px):
        return {}
    return {"hinges_measured": int(len(err_px)), "error_px_max_abs": float(np.abs(err_px).max()),
            "error_px_mean": float(err_px.mean()), "error_px_rms": float(np.sqrt(np.mean(err_px ** 2))),
            "method": "gray profile across the gap, isolated stations only"}


def plan_report(bundle: Bundle, cal, policy: str, placed: Placed, w: HingeWidths, geom: Geometry, gap: dict,
                pred: PredictedShape, warnings: list[str], timings: dict) -> dict:
    """The plan's report (the job's report.json without the files' entries): docs/fabrication.md."""
    p = placed.placement
    st = w.status
    active = w.n_px > 0
    dq = w.realized_angle_rad - bundle.hinge_angle_rad
    return {
        "policy": policy,
        "calibration": {k: (list(v) if isinstance(v, tuple) else v) for k in CALIBRATION_KEYS
                        if isinstance(v := getattr(cal, k), (int, float, str, tuple))},
        "placement": {"rotation_deg": float(np.degrees(p.theta_rad)), "pattern_box_mm": list(p.size_mm),
                      "required_mm": list(p.required_mm), "usable_mm": list(p.usable_mm),
                      "box_lo_mm": placed.lo.tolist(), "box_hi_mm": placed.hi.tolist()},
        "hinges": {"count": int(len(st)), "rigid": int((st == "rigid").sum()), "ok": int((st == "ok").sum()),
                   "snapped": int((st == "snapped").sum()), "clamped": int((st == "clamped").sum()),
                   "valley": int((active & (w.realized_angle_rad > 0)).sum()),
                   "mountain": int((active & (w.realized_angle_rad < 0)).sum()),
                   "unreachable": [{"id": i, "angle_rad": float(bundle.hinge_angle_rad[i]), "status": str(st[i]),
                                    "realized_angle_rad": float(w.realized_angle_rad[i])}
                                   for i in map(int, np.nonzero(w.unreachable)[0])],
                   "angle_error_rad_max_abs": float(np.abs(dq).max(initial=0.0)),
                   "angle_error_rad_rms": float(np.sqrt(np.mean(dq ** 2))) if len(dq) else 0.0},
        "gap_measurement": gap,
        "panels_vanished": int(len(geom.panels.vanished)),
        "predicted": pred.report,
        "warnings": warnings,
        "timings": timings,
    }


def cut_side_edges(topo: Topology, vertex_source) -> np.ndarray:
    """Ids of the pattern's boundary edges that are one side of a cut: another boundary edge comes from the same
    input edge (``vertex_source``: the input vertex of each pattern vertex). The input's own boundary is not."""
    b = np.flatnonzero(topo.boundary_edge)
    if vertex_source is None or not len(b):
        return np.zeros(0, dtype=np.int64)
    src = np.asarray(vertex_source, dtype=np.int64)[topo.E[b]]
    key = np.sort(src, axis=1)
    _, inv, count = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    return b[count[inv.reshape(-1)] > 1]


def _unit_normals(Q, runs):
    t = Q[runs[:, 1]] - Q[runs[:, 0]]
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    return np.stack([-t[:, 1], t[:, 0]], 1)


def _shared_edges(topo: Topology, half: np.ndarray, ok: np.ndarray) -> np.ndarray:
    """(m, 3) bool: face f's edge k is rigid (no gap) and the face across it is printed too."""
    fe = topo.FE
    fo = topo.EF[fe]                                         # (m, 3, 2)
    me = np.arange(len(fe))[:, None]
    other = np.where(fo[..., 0] == me, fo[..., 1], fo[..., 0])
    return (half[fe] == 0) & (other >= 0) & ok[np.maximum(other, 0)] & ok[:, None]
