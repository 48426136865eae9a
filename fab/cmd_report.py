"""``fab report DESIGN_DIR [--job JOB_DIR] [--run RUN_DIR] -o REPORT.html``: one self-contained page to look at.

The page needs no network: pictures are inlined as data URIs, the style is inline, there are no scripts.
"""

from __future__ import annotations

import json

from fab.errors import FabError
from fab.pipeline import write_report


def add_parser(sub) -> None:
    p = sub.add_parser("report", help="one self-contained HTML page for a design, its job and its print run",
                       description="Write one HTML page (no network needed) showing the input and folded shape, "
                                   "the design's heat map against the mesh, the predicted print against the mesh, "
                                   "the pattern as the job prints it, the hinges with their status (problems "
                                   "first), the masks in print order, the stage figures and the print run's "
                                   "summary.")
    p.add_argument("design_dir", metavar="DESIGN_DIR", help="a design bundle (fab design -o DIR)")
    p.add_argument("--job", metavar="JOB_DIR", help="a job directory (fab plan -o JOB_DIR)")
    p.add_argument("--run", dest="run_dir", metavar="RUN_DIR", help="a print run folder (fab print --run-dir RUN_DIR)")
    p.add_argument("-o", "--output", required=True, metavar="REPORT.html", help="the page to write")
    p.add_argument("--hinge-rows", type=int, default=40, metavar="N", help="hinge table rows shown (default 40)")
    p.add_argument("--json", action="store_true", help="print a JSON summary of what the page shows on stdout")
    p.set_defaults(run=run)


def run(args) -> int:
    if args.hinge_rows < 0:
        raise FabError(f"--hinge-rows must be 0 or more, got {args.hinge_rows}")
    summary = write_report(args.design_dir, args.output, job_dir=args.job, run_dir=args.run_dir,
                           hinge_rows=args.hinge_rows)
    if args.json:
        print(json.dumps(summary, default=str))
    else:
        print(summary_line(summary, args.output))
    return 0


def summary_line(summary: dict, output) -> str:
    """The line ``fab report`` prints: the page, its pictures, its size, and what was absent."""
    absent = f"; absent: {', '.join(summary['absent'])}" if summary["absent"] else ""
    return f"{output}: {len(summary['images'])} image(s), {summary['bytes'] / 1e3:.0f} kB{absent}"
