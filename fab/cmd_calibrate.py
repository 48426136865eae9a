"""``fab calibrate``: plan a calibration coupon, record and measure its hinge angles, fit the angle-width law.

Subcommands: plan, record, measure, camera, fit, width. Each takes ``--json`` and then prints its result as JSON
on stdout. Degrees exist only here and in the YAML files; everything handed to ``calibration`` is radians.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys

from calibration import POLICIES
from fab.arg_types import finite_float

log = logging.getLogger(__name__)


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("calibrate", help="calibrate the hinge angle-width law (plan, record, measure, fit)",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="calibrate_command", metavar="SUBCOMMAND", required=True,
                           parser_class=type(p))

    def common(sp):
        sp.add_argument("--json", action="store_true", help="print the result as JSON on stdout")
        return sp

    sp = common(sub.add_parser("plan", help="design a coupon and its run file"))
    sp.add_argument("--widths-mm", required=True, help="designed hinge widths, comma separated, e.g. 0.5,1,1.5,2")
    sp.add_argument("--replicates", type=int, default=3, help="copies of each width and direction (default 3)")
    sp.add_argument("--film-mm", type=finite_float, required=True, help="h: film (active layer) thickness, mm")
    sp.add_argument("--resin-mm", type=finite_float, required=True, help="d: resin (passive layer) thickness, mm")
    sp.add_argument("--directions", default="valley,mountain", help="fold directions (default both)")
    sp.add_argument("--marker-mm", type=finite_float, default=20.0, help="ArUco marker side, mm (default 20)")
    sp.add_argument("--panel-mm", type=finite_float, default=None, help="panel side, mm (default: fits the marker)")
    sp.add_argument("--seed", type=int, default=0, help="seed of the shuffled flap positions")
    sp.add_argument("--calibration", default=None,
                    help="calibration for the nominal angles of folded.obj (default: the paper's a, b)")
    sp.add_argument("--operator", help="recorded in the run file (also editable there)")
    sp.add_argument("--film-name", help="film product/batch, recorded in the run file")
    sp.add_argument("--resin-name", help="resin product/batch, recorded in the run file")
    sp.add_argument("--d-measures", help="which layers the resin thickness d counts (recorded with the fit)")
    sp.add_argument("--force", action="store_true", help="overwrite an existing run file")
    sp.add_argument("-o", "--output", required=True, metavar="RUN.yaml")
    sp.set_defaults(run=_plan)

    sp = common(sub.add_parser("record", help="append measured angles (and widths) to a run file"))
    sp.add_argument("run_file", metavar="RUN")
    sp.add_argument("--hinge", type=int)
    g = sp.add_mutually_exclusive_group()
    g.add_argument("--angle-deg", type=finite_float)
    g.add_argument("--angle-rad", type=finite_float)
    g.add_argument("--angle", help=argparse.SUPPRESS)  # a unit is required: answer with a clear error
    sp.add_argument("--width-mm", type=finite_float, help="measured printed width of the hinge, mm")
    sp.add_argument("--note")
    sp.add_argument("--csv", metavar="FILE", help="many records: columns hinge, angle_deg|angle_rad[, width_mm, note]")
    sp.set_defaults(run=_record)

    sp = common(sub.add_parser("measure", help="measure hinge angles from photos of the markers"))
    sp.add_argument("run_file", metavar="RUN")
    sp.add_argument("photos", nargs="+", metavar="PHOTO")
    sp.add_argument("--camera", required=True, metavar="CAMERA.yaml")
    sp.add_argument("--out-dir", default=None, help="where annotated images go (default RUN.measure/)")
    sp.add_argument("--dry-run", action="store_true", help="measure and report, record nothing")
    sp.set_defaults(run=_measure)

    sp = common(sub.add_parser("camera", help="camera intrinsics from ChArUco board photos"))
    sp.add_argument("photos", nargs="*", metavar="PHOTO")
    sp.add_argument("-o", "--output", metavar="CAMERA.yaml", help="the camera file to write (needs photos)")
    sp.add_argument("--squares", default="7x5", help="board squares, COLSxROWS (default 7x5)")
    sp.add_argument("--square-mm", type=finite_float, default=30.0)
    sp.add_argument("--marker-mm", type=finite_float, default=22.0)
    sp.add_argument("--dictionary", default="DICT_5X5_100", help="the board's ArUco dictionary")
    sp.add_argument("--board-png", metavar="PNG", help="also write the board to print (then photos may be empty)")
    sp.set_defaults(run=_camera)

    sp = common(sub.add_parser("fit", help="fit the law to one or more runs and write the calibration file"))
    sp.add_argument("run_files", nargs="+", metavar="RUN")
    sp.add_argument("-o", "--output", required=True, metavar="CAL.yaml")
    sp.add_argument("--plot", metavar="PNG", help="plot of data, fit and residuals (default CAL.png)")
    sp.add_argument("--keep-outliers", action="store_true", help="flag outliers but keep them in the fit")
    sp.add_argument("--outlier-sigma", type=finite_float, default=3.5)
    sp.add_argument("--rigid-below-deg", type=finite_float, default=3.0)
    sp.add_argument("--label", default="")
    sp.add_argument("--model", choices=["linear", "monotone"], default="linear",
                    help="linear: the paper's alpha = a + b sqrt(h/d^3) L (default); monotone: a non-decreasing "
                         "piecewise-linear law from (0, 0) through knots at the measured widths")
    sp.add_argument("--knots-mm", metavar="W,W,...",
                    help="knot widths of the monotone law, mm (default: one per designed width of the runs)")
    sp.set_defaults(run=_fit)

    sp = common(sub.add_parser("width", help="the hinge width for a fold angle"))
    sp.add_argument("--calibration", required=True, metavar="CAL.yaml", help="a calibration file, or 'paper'")
    g = sp.add_mutually_exclusive_group(required=True)
    g.add_argument("--angle-deg", type=finite_float)
    g.add_argument("--angle-rad", type=finite_float)
    sp.add_argument("--policy", default="error", choices=POLICIES)
    sp.add_argument("--pitch-um", type=finite_float, help="projector pixel pitch, um: also the width in whole pixels")
    sp.set_defaults(run=_width)


# ------------------------------------------------------------------------------------------------ helpers
def _emit(args, result: dict, human: str) -> None:
    if args.json:
        json.dump(result, sys.stdout, indent=1, default=_jsonable)
        sys.stdout.write("\n")
    else:
        sys.stdout.write(human.rstrip("\n") + "\n")


def _jsonable(x):
    import numpy as np

    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    raise TypeError(type(x).__name__)


def _load_cal(spec: str):
    from calibration import Calibration

    return Calibration.paper_default() if spec == "paper" else Calibration.load(spec)


def _floats(text: str, opt: str) -> list[float]:
    from calibration import CalibrationError

    out = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        try:
            out.append(float(part))
        except ValueError:
            raise CalibrationError(f"{opt}: expected numbers separated by commas, found {part!r}") from None
    return out


def _now() -> str:
    from calibration.law import today_utc

    return today_utc()


# ------------------------------------------------------------------------------------------------ plan
def _plan(args):
    from calibration.plan import CouponSpec, plan_run

    law = _load_cal(args.calibration) if args.calibration else None
    spec = CouponSpec(widths_mm=tuple(_floats(args.widths_mm, "--widths-mm")), replicates=args.replicates,
                      directions=tuple(d.strip() for d in args.directions.split(",")),
                      marker_side_mm=args.marker_mm, panel_mm=args.panel_mm, seed=args.seed)
    res = plan_run(args.output, spec, h_mm=args.film_mm, d_mm=args.resin_mm, law=law, overwrite=args.force,
                   meta={"operator": args.operator, "film": args.film_name, "resin": args.resin_name,
                         "d_measures": args.d_measures})
    hinges = [{"id": h.id, "width_mm": h.width_mm, "direction": h.direction, "markers": list(h.markers),
               "slot": h.slot, "replicate": h.replicate,
               "nominal_angle_deg": math.degrees(res.nominal_angles_rad[h.id])} for h in res.run.hinges]
    result = {"run_file": res.run_path, "bundle": res.bundle_dir, "marker_sheets": list(res.marker_sheets),
              "marker_side_mm": res.run.marker_side_mm, "hinges": hinges}
    lines = [f"run file {res.run_path}; coupon bundle {res.bundle_dir}/ (print it like any design); "
             f"marker sheet(s) {', '.join(res.marker_sheets)}",
             "hinge  width_mm  direction  markers  slot"]
    lines += [f"{h['id']:5d}  {h['width_mm']:8.3f}  {h['direction']:9s}  {h['markers'][0]:2d},{h['markers'][1]:2d}"
              f"    {h['slot']:3d}" for h in hinges]
    _emit(args, result, "\n".join(lines))


# ------------------------------------------------------------------------------------------------ record
def _record(args):
    from calibration import CalibrationError
    from calibration.records_csv import read_records_csv
    from calibration.run_file import append_records, parse_record

    if args.angle is not None:
        raise CalibrationError(f"--angle {args.angle}: an angle needs a unit; use --angle-deg or --angle-rad")
    now = _now()
    if args.csv:
        if args.hinge is not None or args.angle_deg is not None or args.angle_rad is not None:
            raise CalibrationError("--csv: give either --csv FILE or --hinge with --angle-deg/--angle-rad, not both")
        records = read_records_csv(args.csv, source=f"csv:{args.csv}", time=now)
    else:
        if args.hinge is None or (args.angle_deg is None and args.angle_rad is None):
            raise CalibrationError("record: give --hinge K with --angle-deg A (or --angle-rad A), or --csv FILE")
        d = {"hinge": args.hinge, "source": "manual", "time": now}
        if args.angle_deg is not None:
            d["angle_deg"] = args.angle_deg
        else:
            d["angle_rad"] = args.angle_rad
        if args.width_mm is not None:
            d["width_mm"] = args.width_mm
        if args.note:
            d["note"] = args.note
        records = [parse_record(d, "record")]
    run = append_records(args.run_file, records)
    out = [{"hinge": r.hinge, "angle_deg": math.degrees(r.angle_rad), "angle_rad": r.angle_rad,
            "width_mm": r.width_mm} for r in records]
    _emit(args, {"run_file": args.run_file, "recorded": out, "records_in_run": len(run.records)},
          "\n".join(f"recorded hinge {r['hinge']}: {r['angle_deg']:.2f} degrees"
                    + (f", width {r['width_mm']:g} mm" if r["width_mm"] is not None else "") for r in out)
          + f"\n{len(run.records)} records in {args.run_file}")


# ------------------------------------------------------------------------------------------------ measure
def _measure(args):
    from calibration.camera import load_camera
    from calibration.measure import measure_photos

    cam = load_camera(args.camera)
    res = measure_photos(args.run_file, args.photos, cam, out_dir=args.out_dir, record=not args.dry_run)
    rows = [{"hinge": m.hinge, "photo": m.photo, "angle_deg": math.degrees(m.angle_rad), "angle_rad": m.angle_rad,
             "reprojection_px": m.reprojection_px, "marker_side_px": m.side_px, "pose_ambiguity": m.ambiguity,
             "direction_ok": m.direction_ok} for m in res.measurements]
    _emit(args, {"run_file": args.run_file, "measured": rows, "annotated": list(res.annotated),
                 "recorded": not args.dry_run},
          "\n".join(f"hinge {r['hinge']:3d}: {r['angle_deg']:7.2f} degrees  (reprojection {r['reprojection_px']:.2f} px"
                    f"{', direction differs from the plan' if not r['direction_ok'] else ''})  {r['photo']}"
                    for r in rows) + "\nannotated: " + ", ".join(res.annotated))


# ------------------------------------------------------------------------------------------------ camera
def _camera(args):
    from calibration.camera import CharucoSpec, calibrate_from_photos, save_camera, write_board_png
    from calibration.outputs import check_outputs

    from calibration import CalibrationError

    spec = CharucoSpec.parse(args.squares, args.square_mm, args.marker_mm, args.dictionary)
    check_outputs({"-o": args.output, "--board-png": args.board_png}, args.photos)
    if args.board_png:
        write_board_png(args.board_png, spec)
        if not args.photos:
            _emit(args, {"board_png": args.board_png, "board": spec.as_dict()},
                  f"wrote {args.board_png}: print it at 100 % and check a square measures {spec.square_mm:g} mm")
            return
    if not args.photos or not args.output:
        raise CalibrationError("camera: give board photos and -o CAMERA.yaml (or --board-png PNG to print a board)")
    cam, info = calibrate_from_photos(args.photos, spec)
    save_camera(args.output, cam, {"rms_px": info["rms_px"], "photos_used": info["photos_used"],
                                   "board": info["board"], "date": _now()})
    result = {"camera_file": args.output, "image_width": cam.image_width, "image_height": cam.image_height,
              "camera_matrix": cam.camera_matrix, "dist_coeffs": cam.dist_coeffs, **info}
    _emit(args, result, f"wrote {args.output}: {cam.image_width}x{cam.image_height}, fx {cam.camera_matrix[0][0]:.1f} "
                        f"fy {cam.camera_matrix[1][1]:.1f} px, RMS reprojection {info['rms_px']:.3f} px "
                        f"from {info['photos_used']} photos")


# ------------------------------------------------------------------------------------------------ fit
def _fit(args):
    import pathlib

    from calibration import CalibrationError
    from calibration.fit import fit_runs
    from calibration.outputs import check_outputs
    from calibration.plot import plot_fit

    plot = args.plot or str(pathlib.Path(args.output).with_suffix(".png"))
    check_outputs({"-o": args.output, "--plot": plot}, args.run_files)
    knots = _floats(args.knots_mm, "--knots-mm") if args.knots_mm else None
    if knots is not None and args.model != "monotone":
        raise CalibrationError("--knots-mm: knots belong to the monotone law; add --model monotone")
    res = fit_runs(args.run_files, model=args.model, knots_mm=knots, exclude_outliers=not args.keep_outliers,
                   outlier_sigma=args.outlier_sigma, rigid_below_rad=math.radians(args.rigid_below_deg),
                   label=args.label)
    res.calibration.save(args.output)
    plot_fit(plot, res)
    result, human = _fit_summary(res)
    _emit(args, {"calibration_file": args.output, "plot": plot, **result}, human + f"wrote {args.output} and {plot}")


def _fit_summary(res) -> tuple[dict, str]:
    """The fit's result for --json (degrees beside radians) and its human lines."""
    cal = res.calibration
    ci = res.ci95
    common = {"model": cal.model.value, "sha256": cal.sha256,
              "sigma_within_deg": math.degrees(cal.sigma_within_rad),
              "sigma_between_deg": math.degrees(cal.sigma_between_rad), "r2": cal.r2 if math.isfinite(cal.r2) else None, "n_points": cal.n_points,
              "dof": cal.dof, "range_width_mm": list(cal.range_width_mm),
              "range_angle_deg": [math.degrees(x) for x in cal.range_angle_rad],
              "rigid_below_deg": math.degrees(cal.rigid_below_rad),
              "outliers": [dict(o) for o in res.outliers], "runs": list(cal.runs)}
    if cal.model.value == "linear":
        result = {"a_rad": cal.a_rad, "b": cal.b, "a_deg": math.degrees(cal.a_rad), "ci95_a_rad": ci["a_rad"],
                  "ci95_b": ci["b"], **common}
        law = (f"a = {cal.a_rad:.4f} rad ({math.degrees(cal.a_rad):.2f} deg) [{ci['a_rad'][0]:.4f}, "
               f"{ci['a_rad'][1]:.4f}]\nb = {cal.b:.4f} [{ci['b'][0]:.4f}, {ci['b'][1]:.4f}]  (95 %)\n")
    else:
        knots = [{"width_mm": w, "angle_deg": math.degrees(a), "se_deg": math.degrees(se),
                  "ci95_deg": [math.degrees(lo), math.degrees(hi)], "merged": m}
                 for w, a, se, (lo, hi), m in zip(cal.knots_width_mm, cal.knots_angle_rad, ci["se_knots_rad"],
                                                  ci["knots_angle_rad"], ci["merged"])]
        result = {"knots": knots, **common}
        law = "monotone law, knots (width mm: angle deg +/- standard error, 95 %):\n" + "".join(
            f"  {k['width_mm']:7.3f}: {k['angle_deg']:7.2f} +/- {k['se_deg']:.2f}  [{k['ci95_deg'][0]:.2f}, "
            f"{k['ci95_deg'][1]:.2f}]{'  (flat: held equal to the knot before)' if k['merged'] else ''}\n"
            for k in knots[1:])
    human = (law + f"scatter within runs {math.degrees(cal.sigma_within_rad):.2f} deg, between runs "
             f"{math.degrees(cal.sigma_between_rad):.2f} deg; "
             + (f"R^2 {cal.r2:.4f}" if math.isfinite(cal.r2) else "R^2 undefined (every angle measured the same)")
             + f"; {cal.n_points} points\n"
             f"calibrated {cal.range_width_mm[0]:g}-{cal.range_width_mm[1]:g} mm = "
             f"{math.degrees(cal.range_angle_rad[0]):.1f}-{math.degrees(cal.range_angle_rad[1]):.1f} deg; "
             f"rigid below {math.degrees(cal.rigid_below_rad):.1f} deg; sha256 {cal.sha256[:16]}\n"
             + "".join(f"outlier: {o['run']} hinge {o['hinge']}: residual {o['residual_deg']:.1f} deg"
                       f"{' (excluded)' if o['excluded'] else ''}\n" for o in res.outliers))
    return result, human


# ------------------------------------------------------------------------------------------------ width
def _width(args):
    cal = _load_cal(args.calibration)
    angle = math.radians(args.angle_deg) if args.angle_deg is not None else args.angle_rad
    pitch_mm = args.pitch_um / 1000.0 if args.pitch_um is not None else None
    r = cal.width_for_angle(angle, policy=args.policy, pitch_mm=pitch_mm)
    result = {"angle_deg": math.degrees(r.angle_rad), "width_mm": r.width_mm, "width_lo_mm": r.width_lo_mm,
              "width_hi_mm": r.width_hi_mm, "status": r.status, "angle_sd_deg": math.degrees(r.angle_sd_rad),
              "calibration": args.calibration}
    human = (f"{r.width_mm:.4f} mm  (95 %: {r.width_lo_mm:.4f}-{r.width_hi_mm:.4f} mm)  {r.status}"
             f"  for {math.degrees(r.angle_rad):.2f} degrees")
    if pitch_mm is not None:
        result.update(pitch_um=args.pitch_um, quantized_width_mm=r.quantized_width_mm,
                      pixels=int(round(r.quantized_width_mm / pitch_mm)),
                      realized_angle_deg=math.degrees(r.realized_angle_rad),
                      quantization_error_deg=math.degrees(r.quantization_error_rad))
        human += (f"\n{result['pixels']} px = {r.quantized_width_mm:.4f} mm at {args.pitch_um:g} um: folds to "
                  f"{result['realized_angle_deg']:.2f} degrees ({result['quantization_error_deg']:+.2f})")
    _emit(args, result, human)
