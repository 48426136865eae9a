"""``fab plan DESIGN_DIR --printer PRINTER.yaml [--calibration CAL.yaml] [--policy P] -o JOB_DIR``.

Reads a design bundle, computes hinge widths, masks for every layer, the film cut file, the print job, the
predicted shape and the .sl1 archives, and writes them to JOB_DIR atomically: everything is built in a temporary
directory beside JOB_DIR and moved into place with ``os.replace`` at the end, so a failure leaves no partial
JOB_DIR. An existing job there is replaced only with ``--force``; a folder holding anything else, or one of the
inputs, never is.
"""

from __future__ import annotations

import logging
import pathlib
import sys

from design.atomic import atomic_directory, check_replaceable
from fab.errors import FabError
from fab.hinge_widths import POLICIES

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
    p.add_argument("--name", help="job name (default: the design directory's name)")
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


def plan_to_dir(design_dir, printer, out, cal=None, calibration_path=None, policy="error", force=False,
                name=None, progress=None, now=None) -> dict:
    """Everything ``fab plan`` does, callable from Python; returns the job report.

    Raises
    ------
    FabError
        On any user-fixable problem; JOB_DIR is then left as it was.
    """
    from fab.bundle_io import read_bundle
    from fab.job import is_job_dir, write_job
    from fab.plan import make_plan
    from fab.printer_profile import load_profile

    out = pathlib.Path(out)
    inputs = [p for p in (design_dir, printer, calibration_path) if p]
    check_replaceable(out, force=force, is_own=is_job_dir, what="a print job", keep=inputs, error=FabError)
    profile = load_profile(printer)
    bundle = read_bundle(design_dir)
    cal = cal if cal is not None else load_calibration(calibration_path, profile)
    plan = make_plan(bundle, profile, cal, policy=policy, progress=progress)
    with atomic_directory(out) as tmp:
        report = write_job(plan, tmp, name=name, progress=progress, now=now)
    return report


def run(args) -> int:
    from fab.progress import Progress

    prog = Progress(enabled=not getattr(args, "quiet", False))
    report = plan_to_dir(args.design_dir, args.printer, args.output, calibration_path=args.calibration,
                         policy=args.policy, force=args.force, name=args.name, progress=prog)
    prog.done()
    h, p, g = report["hinges"], report["predicted"], report.get("gap_measurement", {})
    print(f"{args.output}: {report['layers']} layers, {h['count']} hinges ({h['rigid']} rigid, {h['valley']} valley, "
          f"{h['mountain']} mountain, {len(h['unreachable'])} unreachable under --policy {report['policy']})")
    print(f"  placement: rotated {report['placement']['rotation_deg']:.1f} deg, "
          f"{report['placement']['pattern_box_mm'][0]:.1f} x {report['placement']['pattern_box_mm'][1]:.1f} mm")
    print(f"  masks: {report['timings']['masks_s']:.2f} s; gap error max {g.get('error_px_max_abs', float('nan')):.3f} "
          f"px over {g.get('hinges_measured', 0)} hinges")
    print(f"  predicted shape: Hausdorff {p['hausdorff_max_mm']:.4f} mm max, {p['hausdorff_mean_mm']:.4f} mm mean "
          f"to the design's folded shape")
    for w in report["warnings"] + report["sl1"]["warnings"]:
        print(f"  warning: {w}", file=sys.stderr)
    return 0
