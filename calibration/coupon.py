"""A calibration coupon: separate two-panel flaps, one hinge each, written as a design bundle.

The bundle (docs/bundle-format.md) is what the rest of the pipeline reads, so fab turns a coupon into masks
like any job. Flap k is panels A (marker 2k) and B (marker 2k+1) side by side along +x, joined by the hinge
edge; pattern.obj is z = 0, folded.obj has panel B turned about the hinge by the flap's nominal angle (from the
forward law), hinges.csv lists every interior edge (the hinge, and each panel's diagonal as a rigid 0).
The designed widths in report.json ``coupon.hinges[].width_mm`` are what to print; the nominal angles only say
what the law expects.
"""

from __future__ import annotations

import json
import logging
import math
import os
import pathlib
from dataclasses import dataclass

import numpy as np

from calibration.atomic_write import atomic_write
from calibration.errors import CalibrationError

log = logging.getLogger(__name__)

MAX_NOMINAL_RAD = math.radians(179.0)  # folded.obj needs |angle| < pi (bundle contract)


@dataclass(frozen=True)
class CouponLayout:
    """Geometry of a planned coupon, in mm, pattern coordinates (z = 0, front = +z).

    Attributes
    ----------
    V : (n, 3) float64 pattern vertices; F : (m, 3) int64 faces, counter-clockwise from +z.
    V_folded : (n, 3) float64 folded vertices.
    hinge_rows : list of (v0, v1, angle_rad, length) for hinges.csv, the flap hinges first (row k = hinge k).
    marker_centers_mm : (2k, 2) centre of marker j on the pattern.
    """

    V: np.ndarray
    F: np.ndarray
    V_folded: np.ndarray
    hinge_rows: list
    marker_centers_mm: np.ndarray
    panel_mm: float
    spacing_mm: float


def layout(nominal_angles_rad, slots, *, panel_mm: float, spacing_mm: float, columns: int) -> CouponLayout:
    """Place flap k at grid position ``slots[k]`` and fold it by ``nominal_angles_rad[k]`` (+ valley).

    Parameters
    ----------
    nominal_angles_rad : (k,) signed angles; slots : (k,) distinct grid positions.
    """
    ang = np.asarray(nominal_angles_rad, dtype=float)
    V, Vf, F, rows_hinge, rows_rigid, centers = [], [], [], [], [], []
    P = panel_mm
    for k, (alpha, slot) in enumerate(zip(ang, slots)):
        r, c = divmod(int(slot), columns)
        x0, y0 = c * (2 * P + spacing_mm), -r * (P + spacing_mm)
        base = len(V)
        quad = [(x0, y0), (x0 + P, y0), (x0 + P, y0 + P), (x0, y0 + P), (x0 + 2 * P, y0), (x0 + 2 * P, y0 + P)]
        V += [(x, y, 0.0) for x, y in quad]
        # panel B turns about the hinge line x = x0 + P: a valley (alpha > 0) rises toward +z
        for x, y in quad:
            u = x - (x0 + P)
            Vf.append((x0 + P + u * math.cos(alpha), y, u * math.sin(alpha)) if u > 1e-12 else (x, y, 0.0))
        v0, v1, v2, v3, v4, v5 = range(base, base + 6)
        F += [(v0, v1, v2), (v0, v2, v3), (v1, v4, v5), (v1, v5, v2)]
        # v1 -> v2 runs counter-clockwise in panel A, so A is f1 of the bundle's sign rule
        rows_hinge.append((v1, v2, float(alpha), P))
        rows_rigid += [(v0, v2, 0.0, P * math.sqrt(2)), (v1, v5, 0.0, P * math.sqrt(2))]
        centers += [(x0 + P / 2, y0 + P / 2), (x0 + 1.5 * P, y0 + P / 2)]
    return CouponLayout(V=np.array(V, float), F=np.array(F, np.int64), V_folded=np.array(Vf, float),
                        hinge_rows=rows_hinge + rows_rigid, marker_centers_mm=np.array(centers, float),
                        panel_mm=P, spacing_mm=spacing_mm)


def fold_angle_rad(V: np.ndarray, f1, f2, v0: int, v1: int) -> float:
    """The bundle's signed fold angle of edge v0->v1 (running in f1): atan2(dot(cross(n2, n1), e), dot(n1, n2))."""
    def normal(f):
        a, b, c = V[list(f)]
        n = np.cross(b - a, c - a)
        return n / np.linalg.norm(n)

    n1, n2 = normal(f1), normal(f2)
    e = V[v1] - V[v0]
    e = e / np.linalg.norm(e)
    return float(math.atan2(np.dot(np.cross(n2, n1), e), np.dot(n1, n2)))


def _obj(V, F, comment: str) -> str:
    lines = [f"# {comment}"] + [f"v {x:.15g} {y:.15g} {z:.15g}" for x, y, z in V]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in F]
    return "\n".join(lines) + "\n"


def _svg(lay: CouponLayout, hinges: list[dict]) -> str:
    V = lay.V
    xmin, ymin = V[:, 0].min() - 5, V[:, 1].min() - 5
    w, h = V[:, 0].max() - xmin + 5, V[:, 1].max() - ymin + 5
    ymax = V[:, 1].max() + 5
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w:.3f}mm" height="{h:.3f}mm" '
           f'viewBox="0 0 {w:.3f} {h:.3f}">']
    tx = lambda x, y: (x - xmin, ymax - y)  # noqa: E731 - svg y runs down
    for a, b, c in lay.F:
        pts = " ".join("%.3f,%.3f" % tx(*V[i, :2]) for i in (a, b, c))
        out.append(f'<polygon points="{pts}" fill="#eeeeee" stroke="none"/>')
    for k, hd in enumerate(hinges):
        v0, v1, _, _ = lay.hinge_rows[k]
        (x0, y0), (x1, y1) = tx(*V[v0, :2]), tx(*V[v1, :2])
        colour = "#1f5fbf" if hd["direction"] == "valley" else "#bf3f1f"
        out.append(f'<line x1="{x0:.3f}" y1="{y0:.3f}" x2="{x1:.3f}" y2="{y1:.3f}" stroke="{colour}" '
                   f'stroke-width="{max(hd["width_mm"], 0.2):.3f}"/>')
        out.append(f'<text x="{x0 + 1:.3f}" y="{y0 - 1:.3f}" font-size="3">H{k} {hd["width_mm"]:g} mm '
                   f'{hd["direction"]}</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"


_FILES = ("pattern.obj", "folded.obj", "input.obj", "hinges.csv", "report.json", "pattern.svg")


def is_coupon_bundle(directory: str | os.PathLike) -> bool:
    """Whether ``directory`` holds a coupon written by :func:`write_bundle` and its marker sheets, nothing else."""
    d = pathlib.Path(directory)
    try:
        names = [p.name for p in d.iterdir()]
        report = json.loads((d / "report.json").read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):
        return False
    sheet = lambda n: n.startswith("markers") and n.endswith((".png", ".svg"))  # noqa: E731 - marker_sheet's names
    return (isinstance(report, dict) and report.get("kind") == "calibration-coupon"
            and all(n in _FILES or sheet(n) for n in names))


def check_bundle_target(directory: str | os.PathLike, *, overwrite: bool = False) -> None:
    """Refuse to write a coupon at ``directory`` unless it is missing, empty, or (with ``overwrite``) a coupon.

    Raises
    ------
    CalibrationError
        For a file there, a folder holding other files, or (without ``overwrite``) an earlier coupon.
    """
    d = pathlib.Path(directory)
    if not os.path.lexists(d):
        return
    if not d.is_dir():
        raise CalibrationError(f"{d}: exists and is not a folder; the coupon goes there (choose another run name)")
    if not any(d.iterdir()):
        return
    if not is_coupon_bundle(d):
        raise CalibrationError(f"{d}: holds files that are not a coupon's; it is never replaced (choose another "
                               f"run name)")
    if not overwrite:
        raise CalibrationError(f"{d}: a coupon is there already; pass --force to replace it")


def write_bundle(directory: str | os.PathLike, lay: CouponLayout, hinges: list[dict], coupon_meta: dict) -> None:
    """Write the coupon as a design bundle in ``directory`` (created; files written atomically).

    ``hinges``: per hinge k, a mapping with width_mm, direction, nominal_angle_rad, markers, slot, replicate.

    Raises
    ------
    CalibrationError
        If ``directory`` cannot be made (a file in the way, a read-only place).
    """
    d = pathlib.Path(directory)
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise CalibrationError(f"{d}: cannot make the coupon folder ({e.strerror}: {e.filename})") from None
    folded = _obj(lay.V_folded, lay.F, "calibration coupon, flaps folded at their nominal angles (mm)")
    atomic_write(d / "pattern.obj", _obj(lay.V, lay.F, "calibration coupon pattern, z = 0, mm"))
    atomic_write(d / "folded.obj", folded)
    atomic_write(d / "input.obj", folded)  # a coupon has no target surface: its input is its folded shape
    csv_lines = ["v0,v1,angle_rad,length"] + [f"{a},{b},{ang!r},{L!r}" for a, b, ang, L in lay.hinge_rows]
    atomic_write(d / "hinges.csv", "\n".join(csv_lines) + "\n")
    zero = {"hausdorff_mean": 0.0, "hausdorff_max": 0.0, "hausdorff_mean_rel": 0.0, "hausdorff_max_rel": 0.0,
            "iso_rel_max": 0.0, "iso_rel_mean": 0.0, "E_flt": 0.0, "E_iso": 0.0, "E_rgd": 0.0, "E_apx": 0.0,
            "flipped_faces": 0, "overlap_area": 0.0, "overlapping_face_pairs": 0}
    coupon = dict(coupon_meta)
    coupon["hinges"] = [dict(h, id=k, hinges_csv_row=k,
                             marker_centers_mm=lay.marker_centers_mm[2 * k:2 * k + 2].tolist())
                        for k, h in enumerate(hinges)]
    report = {"kind": "calibration-coupon", "vertex_source": list(range(len(lay.V))),
              "units": {"model_unit_mm": 1.0}, "cuts": [], "stages": [],
              "metrics": {"M1": zero, "final": zero}, "coupon": coupon}
    atomic_write(d / "report.json", json.dumps(report, indent=1) + "\n")
    atomic_write(d / "pattern.svg", _svg(lay, hinges))
    log.info("wrote coupon bundle %s (%d flaps)", d, len(hinges))


def check_fits(panel_mm: float, marker_side_mm: float, widths_mm) -> None:
    """A marker with a 1-module quiet zone (side/6 each way) must fit on a panel shrunk by half the widest hinge."""
    need = marker_side_mm * (1 + 2 / 6) + max(widths_mm) / 2
    if panel_mm < need:
        raise CalibrationError(f"--panel-mm {panel_mm:g}: a {marker_side_mm:g} mm marker with its quiet zone next to a "
                               f"{max(widths_mm):g} mm hinge needs panels of at least {need:.1f} mm")
