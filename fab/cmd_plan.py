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

import logging
import pathlib
import sys

from design.atomic import atomic_directory, check_replaceable
from fab.errors import FabError
from fab.hinge_widths import POLICIES
from fab.verdict import parse_error_limit

log = logging.getLogger(__name__)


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


def load_calibration(path, profile):
    """The calibration from ``path``, or the paper's default fit for the profile's film and body thicknesses."""
    from calibration import Calibration

    if path:
        return Calibration.load(path)
    # the paper's a and b with this printer's film (h) and body layer (d) thicknesses
    h_mm = profile.film_thickness_um / 1000
    d_mm = profile.layer("body_front").thickness_um / 1000
    return Calibration.paper_default().replace(h_mm=h_mm, d_mm=d_mm)


def job_name(design_dir, name=None) -> str:
    """The job's name: ``name``, or the design directory's; it names the .sl1 files (:mod:`fab.sl1`).

    Raises
    ------
    FabError
        If the name cannot name the .sl1 archives' files.
    """
    from fab.sl1 import job_name_problem

    chosen = name if name is not None else pathlib.Path(design_dir).resolve().name
    problem = job_name_problem(chosen)
    if problem and name is not None:
        raise FabError(f"--name {chosen!r}: {problem}; the name becomes the .sl1 archives' jobDir and layer file "
                       f"names")
    if problem:
        raise FabError(f"the design directory's name {chosen!r} cannot name the job: {problem}; pass --name NAME")
    return chosen


def plan_to_dir(design_dir, printer, out, cal=None, calibration_path=None, policy="error", force=False,
                name=None, progress=None, now=None, max_error=None) -> dict:
    """Everything ``fab plan`` does, callable from Python; returns the job report.

    ``max_error`` (a :class:`fab.verdict.ErrorLimit`) refuses a plan whose predicted part is further from the
    design; the report carries the verdict (``verdict``) and the predicted shape's distance to input.obj
    (``predicted.to_input``).

    Raises
    ------
    FabError
        On any user-fixable problem, or a predicted error past ``max_error``; JOB_DIR is then left as it was.
    """
    from fab.bundle_io import read_bundle
    from fab.job import is_job_dir, layer_table, write_job
    from fab.plan import make_plan
    from fab.printer_profile import load_profile
    from fab.verdict import check_limit, distance_to_input, verdict

    out = pathlib.Path(out)
    inputs = [p for p in (design_dir, printer, calibration_path) if p]
    check_replaceable(out, force=force, is_own=is_job_dir, what="a print job", keep=inputs, error=FabError)
    name = job_name(design_dir, name)
    profile = load_profile(printer)
    layer_table(profile)  # every layer's Z within the travel and rising, before the masks' seconds
    bundle = read_bundle(design_dir)
    cal = cal if cal is not None else load_calibration(calibration_path, profile)
    plan = make_plan(bundle, profile, cal, policy=policy, progress=progress)
    if progress:
        progress("distance to input.obj")
    plan.report["predicted"]["to_input"] = distance_to_input(bundle, plan.predicted)
    v = verdict(plan.report)
    plan.report["verdict"] = v.as_dict()
    if max_error is not None:
        past = check_limit(v, max_error)
        plan.report["max_predicted_error"] = {"limit": max_error.text, "limit_mm": max_error.limit_mm(v.diagonal_mm),
                                              "passed": past is None}
        if past:
            raise FabError(f"{past}; {out} not written")
    with atomic_directory(out) as tmp:
        report = write_job(plan, tmp, name=name, progress=progress, now=now)
    return report


def run(args) -> int:
    import json

    from fab.progress import Progress
    from fab.verdict import plan_summary

    quiet = bool(getattr(args, "quiet", False))
    prog = Progress(enabled=not quiet)
    report = plan_to_dir(args.design_dir, args.printer, args.output, calibration_path=args.calibration,
                         policy=args.policy, force=args.force, name=args.name, progress=prog,
                         max_error=args.max_predicted_error)
    prog.done()
    summary = plan_summary(report, args.output)
    if args.json:
        print(json.dumps(summary))
    else:
        for line in summary_lines(report, args.output):
            print(line)
    if not quiet:
        for w in summary["warnings"]:
            print(f"  warning: {w}", file=sys.stderr)
        print(f"fab plan: {summary['verdict']['text']}", file=sys.stderr)
    return 0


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
