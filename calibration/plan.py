"""``plan``: design a calibration run, i.e. the run file, the coupon's design bundle and its marker sheet."""

from __future__ import annotations

import logging
import math
import os
import pathlib
from dataclasses import dataclass

import numpy as np

from calibration import coupon, marker_sheet
from calibration.config_keys import number
from calibration.errors import CalibrationError
from calibration.law import Calibration, LawModel, today_utc
from calibration.run_file import (DIRECTIONS, MARKERS_IN_DICTIONARY, Run, check_new_run_target, new_run_doc,
                                  write_new_run)

log = logging.getLogger(__name__)

MAX_HINGES = MARKERS_IN_DICTIONARY // 2  # DICT_4X4_50 holds 50 markers, two per hinge


@dataclass(frozen=True)
class PlannedRun:
    run: Run
    run_path: str
    bundle_dir: str
    marker_sheets: tuple[str, ...]  # markers.png, markers.svg[, markers-p2.png, markers-p2.svg ...]
    nominal_angles_rad: tuple[float, ...]


def bundle_dir_for(run_path: str | os.PathLike) -> pathlib.Path:
    """RUN.yaml -> RUN.coupon/ next to it."""
    p = pathlib.Path(run_path)
    return p.with_name(p.stem + ".coupon")


@dataclass(frozen=True)
class CouponSpec:
    """What a calibration coupon carries and how it is laid out.

    Attributes
    ----------
    widths_mm : tuple of float
        The designed hinge widths (mm, > 0).
    replicates : int
        Copies of each (width, direction).
    directions : tuple of str
        ``valley`` and/or ``mountain``.
    marker_side_mm : float
        The side of each ArUco marker.
    panel_mm : float or None
        The side of each square panel; None: the smallest that holds the marker and half the widest hinge.
    spacing_mm : float
        Between panels on the sheet.
    seed : int
        Of the shuffle that places the hinges.
    """

    widths_mm: tuple[float, ...]
    replicates: int = 1
    directions: tuple[str, ...] = DIRECTIONS
    marker_side_mm: float = 20.0
    panel_mm: float | None = None
    spacing_mm: float = 6.0
    seed: int = 0


def plan_run(run_path: str | os.PathLike, spec: CouponSpec, *, h_mm: float, d_mm: float,
             law: Calibration | None = None, run_id: str | None = None, overwrite: bool = False,
             meta: dict | None = None) -> PlannedRun:
    """Plan a run: hinge k for each (replicate, width, direction), flaps at shuffled positions.

    Parameters
    ----------
    run_path : path-like
        The run file to write; the coupon's bundle goes beside it (:func:`bundle_dir_for`).
    spec : CouponSpec
        The hinges and the coupon's layout.
    h_mm, d_mm : float
        Film (active) and resin (passive) thickness, recorded in the run and used for nominal angles.
    law : Calibration or None
        The law for the nominal angles of folded.obj (default: the paper's a, b at this h, d).
    meta : dict or None
        Run-file entries to fill in now (operator, film, resin, d_measures...); None values are skipped.

    Raises
    ------
    CalibrationError
        For a non-positive width, too many hinges for DICT_4X4_50, or a marker that does not fit on a panel.
    """
    widths_mm, replicates, directions = spec.widths_mm, spec.replicates, spec.directions
    marker_side_mm, panel_mm, spacing_mm, seed = spec.marker_side_mm, spec.panel_mm, spec.spacing_mm, spec.seed
    widths = [number(w, f"--widths-mm {w!r}", lo=0, lo_open=True, what="a hinge width in mm") for w in widths_mm]
    if not widths:
        raise CalibrationError("--widths-mm: expected at least one width")
    if replicates < 1:
        raise CalibrationError(f"--replicates: expected 1 or more, found {replicates}")
    h_mm = number(h_mm, "--film-mm", lo=0, lo_open=True, what="a film thickness in mm")
    d_mm = number(d_mm, "--resin-mm", lo=0, lo_open=True, what="a resin thickness in mm")
    marker_side_mm = number(marker_side_mm, "--marker-mm", lo=0, lo_open=True, what="a marker side in mm")
    if panel_mm is not None:
        panel_mm = number(panel_mm, "--panel-mm", lo=0, lo_open=True, what="a panel side in mm")
    directions = tuple(directions)
    for dname in directions:
        if dname not in DIRECTIONS:
            raise CalibrationError(f"--directions: expected valley and/or mountain, found {dname!r}")
    n = len(widths) * len(directions) * replicates
    if n > MAX_HINGES:
        raise CalibrationError(f"{n} hinges ({len(widths)} widths x {len(directions)} directions x {replicates} "
                               f"replicates) do not fit one coupon: DICT_4X4_50 marks {MAX_HINGES} hinges; "
                               f"plan several runs (they also give the run-to-run scatter)")
    panel_mm = float(panel_mm) if panel_mm is not None else float(math.ceil(marker_side_mm * 4 / 3 + max(widths) / 2 + 2))
    coupon.check_fits(panel_mm, marker_side_mm, widths)
    law = law or Calibration.paper_default()
    if law.model is LawModel.LINEAR:  # the law's a and b at this run's thicknesses
        k = law.b * math.sqrt(h_mm / d_mm ** 3)
        nominal_law = {"a_rad": law.a_rad, "b": law.b, "h_mm": h_mm, "d_mm": d_mm}
    else:  # a monotone law is its knots, for the thicknesses it was measured with
        nominal_law = {"model": law.model.value, "sha256": law.sha256, "h_mm": law.h_mm, "d_mm": law.d_mm}
    rng = np.random.default_rng(seed)
    slots = rng.permutation(n).tolist()
    run_path = pathlib.Path(run_path)
    bdir = bundle_dir_for(run_path)
    doc = new_run_doc(run_id=run_id or run_path.stem, created=today_utc(), widths_mm=widths,
                      directions=directions, replicates=replicates, h_mm=h_mm, d_mm=d_mm,
                      marker_side_mm=marker_side_mm, slots=slots,
                      extra={**{k: v for k, v in (meta or {}).items() if v is not None},
                             "coupon": {"bundle": bdir.name, "panel_mm": panel_mm, "spacing_mm": spacing_mm,
                                        "seed": seed}})
    hinges = doc["hinges"]
    nominal = []
    for hd in hinges:
        a = law.a_rad + k * hd["width_mm"] if law.model is LawModel.LINEAR else law.angle_rad(hd["width_mm"])
        if a > coupon.MAX_NOMINAL_RAD:
            log.warning("hinge %d: %.2f mm folds to %.1f degrees by the nominal law; folded.obj shows 179",
                        hd["id"], hd["width_mm"], math.degrees(a))
            a = coupon.MAX_NOMINAL_RAD
        nominal.append(a if hd["direction"] == "valley" else -a)
    check_new_run_target(run_path, overwrite=overwrite)
    coupon.check_bundle_target(bdir, overwrite=overwrite)
    lay = coupon.layout(nominal, slots, panel_mm=panel_mm, spacing_mm=spacing_mm, columns=4)
    meta = {"run_file": run_path.name, "marker_dictionary": "DICT_4X4_50", "marker_side_mm": marker_side_mm,
            "marker_placement": "centred on its panel, front (+z) side, marker top edge toward +y",
            "panel_mm": panel_mm, "nominal_law": {**nominal_law, "source": law.label or law.source},
            "note": "print each hinge at coupon.hinges[k].width_mm (hinges.csv row k); the angles in hinges.csv "
                    "are what the nominal law expects; other rows are panel diagonals (rigid)"}
    bh = [{"width_mm": hd["width_mm"], "direction": hd["direction"], "nominal_angle_rad": nominal[i],
           "markers": hd["markers"], "slot": hd["slot"], "replicate": hd["replicate"]} for i, hd in enumerate(hinges)]
    coupon.write_bundle(bdir, lay, bh, meta)
    ids = list(range(2 * n))
    sheets = marker_sheet.write_sheets(bdir, ids, marker_sheet.labels_for(ids, lambda m: m // 2), marker_side_mm)
    doc["coupon"]["marker_sheets"] = [f"{bdir.name}/{pathlib.Path(s).name}" for s in sheets]
    run = write_new_run(run_path, doc, overwrite=overwrite)  # last: a run file means its coupon exists
    return PlannedRun(run=run, run_path=str(run_path), bundle_dir=str(bdir), marker_sheets=tuple(sheets),
                      nominal_angles_rad=tuple(nominal))
