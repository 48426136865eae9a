"""`fab design MESH -o DIR`: optimize a surface into a truly foldable pattern and write the design bundle."""

from __future__ import annotations

import json
import math
import sys

from fab.arg_types import finite_float, panel_sizes
from fab.pipeline import CUT_MODES, DEFAULT_MAX_FACES, DesignOptions, DesignResult, design_mesh
from fab.progress import Progress


def add_parser(sub) -> None:
    p = sub.add_parser("design", help="optimize a surface into a foldable pattern (the design bundle)",
                       description="Optimize MESH (STL, OBJ, PLY, OFF) into a flattenable surface and write the "
                                   "design bundle to DIR: pattern, folded shape, hinges, report, pictures.")
    p.add_argument("mesh", metavar="MESH")
    p.add_argument("-o", "--out", metavar="DIR", required=True,
                   help="bundle directory: new, empty, or (with --force) a bundle to replace atomically")
    p.add_argument("--force", action="store_true", help="replace the design bundle at DIR")
    p.add_argument("--unit-mm", type=finite_float, default=1.0, metavar="MM",
                   help="size of one model unit in millimetres (default 1)")
    p.add_argument("--lambda", dest="lam", type=finite_float, default=10.0,
                   help="rigidity weight of the fold (paper: 10)")
    p.add_argument("--max-rounds", type=int, default=20, help="flatten/fold rounds of the inner loop at most")
    p.add_argument("--samples", type=int, default=20000, help="Hausdorff samples per surface")
    p.add_argument("--max-faces", type=int, default=DEFAULT_MAX_FACES, metavar="N",
                   help="simplify a mesh with more faces than this first (design.simplify; the report measures "
                        f"what it cost); 0 keeps every face (default {DEFAULT_MAX_FACES})")
    p.add_argument("--json", action="store_true", help="print the final figures as JSON on stdout")
    p.add_argument("--accept-flat", action="store_true",
                   help="write the bundle even when the design failed to fold (its folded shape collapsed to the "
                        "flat sheet while the surface is curved); without it that is an error, exit 1")
    # cut insertion (kirigami, paper section 4)
    p.add_argument("--cuts", choices=CUT_MODES, default="none",
                   help="cut insertion: none, interior (routine A), hybrid (A then B), boundary (boundary cuts "
                        "only, the prior practice) (default none)")
    p.add_argument("--tolerance", default="1%", metavar="EPS",
                   help="largest vertex error allowed before cutting stops: model units, or a percentage of the "
                        "bounding-box diagonal like 2%% (default 1%%)")
    p.add_argument("--max-cut-length", metavar="L",
                   help="budget for the total length of the cuts (each leaves an artifact on the folded part): "
                        "model units, or a percentage of the bounding-box diagonal like 150%%; a cut that would "
                        "go past it is not tried (default: no budget)")
    p.add_argument("--xi-deg", type=finite_float, default=180.0 / 16, metavar="DEG",
                   help="angle-sum band around 360 deg left uncut (paper's xi, default 11.25 = pi/16)")
    p.add_argument("--printer", metavar="PRINTER.yaml",
                   help="design for the folds this printer makes (every hinge rigid or within the calibrated "
                        "law's range; design.printable); without it, a geometric design not checked against a "
                        "printer")
    p.add_argument("--calibration", metavar="CAL.yaml",
                   help="the fold law (with --printer; default: the paper's fit for the printer's layers)")
    p.add_argument("--size-mm", type=finite_float, metavar="MM",
                   help="the longest side of the input's bounding box in mm (sets --unit-mm)")
    p.add_argument("--panel-mm", type=panel_sizes, default="auto", metavar="MM|auto",
                   help="with --printer: the coarse triangles the panels are made of are about this long; several "
                        "(9,12) or auto (9, 10, 11, 12 and 14 mm, the default) are each tried, and the design whose "
                        "predicted print is nearest the mesh is kept")
    p.add_argument("--stages", action="store_true",
                   help="with --printer: design the paper's four stages (before optimization, shape optimization, "
                        "interior cuts, interior and boundary cuts) at the panel size kept, and report each one's "
                        "predicted print against the mesh (takes about three more hinge selections)")
    p.add_argument("--constraints", metavar="FILE", help="YAML file of forbidden/preferred regions, edge weights "
                                                          "and hand-picked cuts (see design.constraints)")
    p.set_defaults(run=run)


def summary_lines(report: dict) -> list[str]:
    m = report["metrics"]
    out = []
    for key, label in (("M1_weak", "M(1), paper's weak form (not foldable)"), ("M1", "M(1), one step, foldable"),
                       ("final", "final")):
        if key in m:
            f = m[key]
            if key == "M1" and (f["iso_rel_max"] > report["parameters"]["isometry_accept_tol"]
                                or f.get("flipped_faces")):
                label = "M(1), one step, not made exact"  # the optimum was exact first (design.optimize)
            out.append(f"{label:40s} Hausdorff mean {f['hausdorff_mean']:.4g} ({100 * f['hausdorff_mean_rel']:.3f} %)"
                       f"  max {f['hausdorff_max']:.4g} ({100 * f['hausdorff_max_rel']:.3f} %)"
                       f"  isometry max {f['iso_rel_max']:.1e}")
    h = report.get("hinges", {})
    if h.get("fold", {}).get("count"):
        deg = lambda d: "median {:.1f}, 99th percentile {:.1f}, max {:.1f} deg".format(  # noqa: E731
            *(math.degrees(d[k]) for k in ("abs_median_rad", "abs_p99_rad", "abs_max_rad")))
        out.append(f"{'hinges: |fold angle|':40s} {deg(h['fold'])}; {100 * h['fold']['share_above_60deg']:.1f} % "
                   f"above 60 deg (the input surface bends {deg(h['input_dihedral'])})")
    simp = report["input"].get("simplified")
    for key, f in (simp or {}).get("metrics_vs_input", {}).items():
        label = f"{key}, against the {simp['from_faces']}-face mesh given"
        out.append(f"{label:40s} Hausdorff mean {f['hausdorff_mean']:.4g} ({100 * f['hausdorff_mean_rel']:.3f} %)"
                   f"  max {f['hausdorff_max']:.4g} ({100 * f['hausdorff_max_rel']:.3f} %)")
    pr = report.get("printable")
    if pr:
        out.append(f"{'designed for the printer':40s} {report['printer'].get('name', '')}: {pr['folding_hinges']} "
                   f"hinges fold by {math.degrees(pr['fold_min_rad']):.1f}-{math.degrees(pr['fold_max_rad']):.1f} "
                   f"deg, {pr['rigid_hinges']} are rigid (it prints 0 or "
                   f"{math.degrees(pr['folds']['alpha_min_rad']):.1f}-{math.degrees(pr['folds']['alpha_max_rad']):.1f}"
                   f" deg)")
    else:
        out.append(f"{'not checked against a printer':40s} a geometric design: give --printer to design for the "
                   f"folds a printer makes")
    return out


def options_of(args) -> DesignOptions:
    """The design options of parsed ``fab design`` arguments (DesignError for a value out of range)."""
    return DesignOptions(unit_mm=args.unit_mm, lam=args.lam, max_rounds=args.max_rounds, samples=args.samples,
                         max_faces=args.max_faces, accept_flat=args.accept_flat, cuts=args.cuts,
                         tolerance=args.tolerance, max_cut_length=args.max_cut_length, xi_deg=args.xi_deg,
                         constraints=args.constraints, printer=args.printer, calibration=args.calibration,
                         size_mm=args.size_mm, panel_mm=args.panel_mm, stages=args.stages)


def run(args) -> int:
    progress = Progress(enabled=not args.quiet)
    result = design_mesh(args.mesh, args.out, options_of(args), force=args.force, progress=progress)
    progress.done()
    show(result, args.out, as_json=args.json)
    return 0


def show(result: DesignResult, out, as_json: bool = False, file=None) -> None:
    """What ``fab design`` prints on stdout (or ``file``): the final figures as JSON, or the summary lines and
    where the bundle is (``out``, as given)."""
    file = file or sys.stdout
    report = result.report
    if as_json:
        print(json.dumps({k: {kk: vv for kk, vv in v.items() if kk != "overlapping_face_pairs"}
                          for k, v in report["metrics"].items()}), file=file)
        return
    for line in summary_lines(report) + stage_lines(report):
        print(line, file=file)
    print(f"bundle written to {out}", file=file)


def stage_lines(report: dict) -> list[str]:
    """The paper's four stages (Table 2): Hausdorff mean and max, cuts and their length."""
    out = []
    for s in report.get("stages") or []:
        out.append(f"stage {s['name']:34s} Hausdorff mean {s['hausdorff_mean']:.4g} "
                   f"({100 * s['hausdorff_mean_rel']:.3f} %)  max {s['hausdorff_max']:.4g} "
                   f"({100 * s['hausdorff_max_rel']:.3f} %)  cuts {s['cuts']}  length {s['cut_length']:.4g}")
    for s in (report.get("printable") or {}).get("stages") or []:
        out.append(printable_stage_line(s))
    return out


def printable_stage_line(s: dict) -> str:
    """One of design.printable_stages' rows: the stage's exact pair and its predicted print against the mesh given
    (mean / max, % of its diagonal)."""
    from fab.design_report import stage_figure as pct

    head = f"printable stage {s['name']:27s} exact {pct(s['exact'])}"
    if s.get("outcome") != "printable":
        return f"{head}  not printable: {s['outcome']}"
    line = (f"{head}  print {pct(s['predicted'])}  {s['folding_hinges']} folding hinges, {s['cuts']} cuts")
    return line + (f" (as {s['same_as']})" if s.get("same_as") else "")
