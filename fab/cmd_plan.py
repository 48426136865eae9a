"""``fab plan DESIGN_DIR --printer PRINTER.yaml [--calibration CAL.yaml] [--policy P] [--max-predicted-error E]
[--json] -o JOB_DIR``.

Reads a design bundle, computes hinge widths, masks for every layer, the film cut file, the print job, the
predicted shape and the .sl1 archives, and writes them to JOB_DIR atomically: everything is built in a temporary
directory beside JOB_DIR and moved into place with ``os.replace`` at the end, so a failure leaves no partial
JOB_DIR. An existing job there is replaced only with ``--force``; a folder holding anything else, or one of the
inputs, never is. Every plan ends with its verdict on stderr (fab.verdict); past ``--max-predicted-error`` it is
an error and nothing is written.
"""

from __future__ import annotations

import json
import sys

from calibration import POLICIES
from fab.pipeline import PlanOptions, plan_job
from fab.progress import Progress
from fab.verdict import parse_error_limit, plan_summary


def add_parser(sub) -> None:
    p = sub.add_parser("plan", help="masks, cut file, print job and .sl1 from a design bundle",
                       description=__doc__.split("\n\n")[1])
    p.add_argument("design_dir", metavar="DESIGN_DIR", help="a design bundle (fab design -o DIR)")
    p.add_argument("--printer", required=True, metavar="PRINTER.yaml", help="printer profile")
    p.add_argument("--calibration", metavar="CAL.yaml", help="angle-width calibration (default: the paper's fit)")
    p.add_argument("--policy", choices=POLICIES, default="error",
                   help="angles outside the calibrated range: error (default), snap, rigid or clamp")
    p.add_argument("-o", "--output", required=True, metavar="JOB_DIR", help="job directory to create")
    p.add_argument("--force", action="store_true", help="replace an existing JOB_DIR")
    p.add_argument("--name", help="job name (default: the design directory's name); it names the .sl1 archives' "
                                  "layer files, so no path separators, line breaks, '=' or '\"'")
    p.add_argument("--max-predicted-error", type=parse_error_limit, metavar="MM|P%",
                   help="exit 1, writing nothing, when the predicted part is further than this from the design "
                        "(Hausdorff max in mm, or a percentage of its diagonal like 1.5%%)")
    p.add_argument("--json", action="store_true", help="print the decisive figures as JSON on stdout")
    p.set_defaults(run=run)


def run(args) -> int:
    quiet = bool(getattr(args, "quiet", False))
    prog = Progress(enabled=not quiet)
    options = PlanOptions(printer=args.printer, calibration=args.calibration, policy=args.policy,
                          max_error=args.max_predicted_error, name=args.name)
    report = plan_job(args.design_dir, args.output, options, force=args.force, progress=prog)
    prog.done()
    show(report, args.output, as_json=args.json, quiet=quiet)
    return 0


def show(report: dict, output, as_json: bool = False, quiet: bool = False, file=None) -> None:
    """What ``fab plan`` prints: on stdout (or ``file``) the figures as JSON or the summary lines; on stderr,
    unless ``quiet``, the warnings and the verdict."""
    summary = plan_summary(report, output)
    if as_json:
        print(json.dumps(summary), file=file or sys.stdout)
    else:
        for line in summary_lines(report, output):
            print(line, file=file or sys.stdout)
    if not quiet:
        for w in summary["warnings"]:
            print(f"  warning: {w}", file=sys.stderr)
        print(f"fab plan: {summary['verdict']['text']}", file=sys.stderr)


def summary_lines(report: dict, output) -> list[str]:
    """The human summary of a job's report (stdout of ``fab plan``)."""
    h, p, g = report["hinges"], report["predicted"], report.get("gap_measurement") or {}
    gap = (f"gap error max {g['error_px_max_abs']:.3f} px over {g['hinges_measured']} hinges" if g else
           "no hinge gap measured (none long and wide enough)")
    out = [f"{output}: {report['layers']} layers, {h['count']} hinges ({h['rigid']} rigid, {h['valley']} valley, "
           f"{h['mountain']} mountain, {len(h['unreachable'])} unreachable under --policy {report['policy']})",
           f"  placement: rotated {report['placement']['rotation_deg']:.1f} deg, "
           f"{report['placement']['pattern_box_mm'][0]:.1f} x {report['placement']['pattern_box_mm'][1]:.1f} mm",
           f"  masks: {report['timings']['masks_s']:.2f} s; {gap}",
           f"  predicted shape: Hausdorff {p['hausdorff_max_mm']:.4f} mm max, {p['hausdorff_mean_mm']:.4f} mm mean "
           f"to the design's folded shape"]
    ti = p.get("to_input")
    if ti:
        of = (f"the {ti['simplified_from_faces']}-face mesh given, as simplified in input.obj"
              if ti.get("simplified_from_faces") else "the input mesh (input.obj)")
        out.append(f"  predicted shape: Hausdorff {ti['hausdorff_max_mm']:.4f} mm max "
                   f"({100 * ti['hausdorff_max_rel']:.2f} % of its diagonal), {ti['hausdorff_mean_mm']:.4f} mm mean "
                   f"to {of}")
    return out
