"""``fab report DESIGN_DIR [--job JOB_DIR] [--run RUN_DIR] -o REPORT.html``: one self-contained page to look at.

The page needs no network: pictures are inlined as data URIs, the style is inline, there are no scripts.
"""

from __future__ import annotations

import json
import pathlib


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


def _check_output(out: pathlib.Path) -> None:
    """Refuse an -o that is a folder, or a file other than an HTML page (a bundle's report.json, a job.yaml...)."""
    from fab.errors import FabError

    if out.is_dir():
        raise FabError(f"-o {out} is a folder; give the page's file name, e.g. {out / 'report.html'}")
    if out.exists():
        try:
            with open(out, "rb") as fh:
                head = fh.read(64).lstrip().lower()
        except OSError as exc:
            raise FabError(f"cannot read {out}: {exc.strerror}") from None
        if not head.startswith((b"<!doctype html", b"<html")):
            raise FabError(f"-o {out} exists and is not an HTML page; it is never replaced: choose another name")


def write_report(design_dir, out, job_dir=None, run_dir=None, hinge_rows: int = 40) -> dict:
    """Build the page and write it atomically; returns the summary (images, figures, absent parts).

    Raises
    ------
    FabError
        For unreadable inputs, or an ``out`` that is a folder, a file other than an HTML page, or unwritable.
    """
    from design.atomic import atomic_write
    from fab.errors import FabError
    from fab.report_html import build_report

    out = pathlib.Path(out)
    _check_output(out)
    page, summary = build_report(design_dir, job_dir=job_dir, run_dir=run_dir, hinge_rows=hinge_rows)
    atomic_write(out, page, error=FabError)
    summary["report"] = str(out)
    summary["bytes"] = len(page.encode("utf-8"))
    return summary


def run(args) -> int:
    from fab.errors import FabError

    if args.hinge_rows < 0:
        raise FabError(f"--hinge-rows must be 0 or more, got {args.hinge_rows}")
    summary = write_report(args.design_dir, args.output, job_dir=args.job, run_dir=args.run_dir,
                           hinge_rows=args.hinge_rows)
    if args.json:
        print(json.dumps(summary, default=str))
    else:
        absent = f"; absent: {', '.join(summary['absent'])}" if summary["absent"] else ""
        print(f"{args.output}: {len(summary['images'])} image(s), {summary['bytes'] / 1e3:.0f} kB{absent}")
    return 0
