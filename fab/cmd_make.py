"""``fab make MESH --printer PRINTER.yaml [--sim | --port PORT --projector SPEC] -o OUT_DIR``: the whole way.

design -> plan -> print -> report, each step the subcommand itself (``fab design``, ``fab plan``, ``fab print``,
``fab report``) run in-process, into one folder. The design is made for the printer (``fab design --printer``:
every hinge rigid or within the calibration's folds, every panel keeping material beside its gaps); ``--geometric``
makes the solver's exact design instead, which the plan then prints as well as the calibration allows.

    OUT_DIR/design/       the design bundle          OUT_DIR/job/     the print job
    OUT_DIR/run/          the print run's folder     OUT_DIR/report.html

Without ``--sim`` or ``--port`` nothing is printed: the design, the job and the report are made, and the command
to print the job is shown. The steps' own output goes to stderr; stdout gets the summary (``--json``: JSON).

Each step calls what its subcommand does (fab.pipeline: ``design_mesh``, ``plan_job``, ``print_job``,
``write_report``) and shows what the subcommand shows, after the command line that would do it alone.
"""

from __future__ import annotations

import contextlib
import io
import json
import pathlib
import sys

from calibration import POLICIES
from fab import cmd_design, cmd_plan, pipeline
from fab.arg_types import finite_float, panel_sizes
from fab.design_step import panel_words
from fab.errors import FabError
from fab.progress import Progress
from fab.verdict import parse_error_limit


class UsageError(FabError):
    """Options that do not go together (exit 2)."""

    exit_code = 2


def add_parser(sub) -> None:
    import argparse

    p = sub.add_parser("make", help="design, plan, print (or dry-run) and report in one command",
                       description=__doc__.split("\n\n")[1], formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("mesh", metavar="MESH", help="the surface to make (STL, OBJ, PLY, OFF)")
    p.add_argument("--printer", required=True, metavar="PRINTER.yaml", help="printer profile")
    p.add_argument("-o", "--out", required=True, metavar="OUT_DIR", help="folder for every output")
    where = p.add_argument_group("printing (neither: stop after the plan and the report)")
    where.add_argument("--sim", action="store_true", help="dry run against the simulated printer")
    where.add_argument("--port", help="serial port of the printer (with --projector)")
    where.add_argument("--projector", metavar="SPEC", help="record:DIR, fb:/dev/fbN or window:N (with --port)")
    where.add_argument("--yes", action="store_true", help="answer every operator step with yes")
    p.add_argument("--unit-mm", type=finite_float, default=1.0, metavar="MM", help="size of one model unit in mm")
    p.add_argument("--samples", type=int, default=20000, help="Hausdorff samples per surface (fab design)")
    p.add_argument("--panel-mm", type=panel_sizes, default="auto", metavar="MM|auto",
                   help="the printable design's coarse triangles are about this long (fab design; default auto)")
    p.add_argument("--geometric", action="store_true",
                   help="design without the printer (fab design without --printer): the exact design, whose "
                        "small folds the plan prints as --policy says")
    p.add_argument("--calibration", metavar="CAL.yaml", help="angle-width calibration (default: the paper's fit)")
    p.add_argument("--policy", default="rigid", choices=POLICIES,
                   help="angles outside the calibrated range (default rigid here: most meshes have folds under "
                        "the paper's 26 degrees; the report shows the predicted as-printed error)")
    p.add_argument("--max-predicted-error", type=parse_error_limit, metavar="MM|P%",
                   help="stop after the design when the planned part would be further than this from it "
                        "(fab plan --max-predicted-error: mm, or a percentage of its diagonal like 1.5%%)")
    p.add_argument("--force", action="store_true", help="replace the outputs of an earlier fab make in OUT_DIR")
    p.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    p.set_defaults(run=run)


def _check(args) -> None:
    if args.sim and (args.port or args.projector):
        raise UsageError("--sim does not go with --port or --projector")
    if bool(args.port) != bool(args.projector):
        raise UsageError("a real print needs both --port and --projector (or --sim for a dry run)")
    for what, path in (("mesh", args.mesh), ("printer profile", args.printer), ("calibration", args.calibration)):
        if path and not pathlib.Path(path).is_file():
            raise FabError(f"{what} {path} does not exist")
    from fab.printer_profile import load_profile

    load_profile(args.printer)  # a bad profile is found before the design's minutes, not after
    from design.atomic import check_replaceable

    inputs = [p for p in (args.mesh, args.printer, args.calibration) if p]
    check_replaceable(args.out, force=args.force, is_own=is_make_dir, what="the outputs of fab make",
                      keep=inputs, error=FabError)


def is_make_dir(path) -> bool:
    """Whether every entry of ``path`` is an output of fab make: the design bundle, the job, the run folder,
    report.html and make.json (so a folder holding anything else is never replaced)."""
    from design.bundle import is_design_bundle
    from fab.job import is_job_dir

    path = pathlib.Path(path)
    own = {"design": is_design_bundle, "job": is_job_dir,
           "run": lambda p: p.is_dir() and ((p / "run.json").exists() or (p / "journal.jsonl").exists()),
           "report.html": pathlib.Path.is_file, "make.json": pathlib.Path.is_file}
    try:
        entries = list(path.iterdir())
    except OSError:
        return False
    return all(e.name in own and own[e.name](e) for e in entries)


def _remove_new(out: pathlib.Path, before: set[str] | None, keep: set[str]) -> None:
    """Remove what this make created in ``out`` but the entries in ``keep`` (the outputs of steps that finished,
    like the design when the plan fails); ``out`` too when this make created it (``before`` is None) and it
    would be left empty."""
    import shutil

    for entry in {p.name for p in out.iterdir()} - (before or set()) - keep:
        e = out / entry
        shutil.rmtree(e, ignore_errors=True) if e.is_dir() and not e.is_symlink() else e.unlink(missing_ok=True)
    if before is None and not any(out.iterdir()):
        out.rmdir()


@contextlib.contextmanager
def _step(words: list[str], quiet: bool):
    """One step, announced as the command that does the same alone (``$ fab design ...``); its output to stdout
    goes to stderr, so that ours stays the summary (with -q: errors only, nothing of the step's)."""
    if not quiet:
        print("$ fab " + " ".join(words), file=sys.stderr, flush=True)
    with contextlib.redirect_stdout(io.StringIO() if quiet else sys.stderr):
        yield Progress(enabled=not quiet)


def _design(args, d: pathlib.Path, quiet: bool) -> None:
    force = d.exists()  # _check found any bundle there replaceable
    words = ["design", args.mesh, "-o", str(d), "--unit-mm", repr(args.unit_mm), "--samples", str(args.samples)]
    printer = None if args.geometric else args.printer
    if printer:
        words += ["--printer", printer, "--panel-mm", panel_words(args.panel_mm)]
        words += ["--calibration", args.calibration] if args.calibration else []
    with _step(words + (["--force"] if force else []), quiet) as progress:
        options = pipeline.DesignOptions(unit_mm=args.unit_mm, samples=args.samples, printer=printer,
                                         calibration=args.calibration if printer else None,
                                         panel_mm=args.panel_mm)
        result = pipeline.design_mesh(args.mesh, d, options, force=force, progress=progress)
        progress.done()
        cmd_design.show(result, str(d))


def _plan(args, d: pathlib.Path, j: pathlib.Path, quiet: bool) -> None:
    words = ["plan", str(d), "--printer", args.printer, "--policy", args.policy, "-o", str(j), "--force"]
    words += ["--calibration", args.calibration] if args.calibration else []
    words += ["--max-predicted-error", args.max_predicted_error.text] if args.max_predicted_error else []
    with _step(words, quiet) as progress:
        options = pipeline.PlanOptions(printer=args.printer, calibration=args.calibration, policy=args.policy,
                                       max_error=args.max_predicted_error)
        report = pipeline.plan_job(d, j, options, force=True, progress=progress)
        progress.done()
        cmd_plan.show(report, str(j), quiet=quiet)


def _print(args, j: pathlib.Path, r: pathlib.Path, quiet: bool) -> int:
    words = ["print", str(j), "--run-dir", str(r)] + (["--yes"] if args.yes else [])
    words += ["--sim"] if args.sim else ["--port", args.port, "--projector", args.projector]
    with _step(words, quiet):
        return pipeline.print_job(j, pipeline.PrintOptions(run_dir=str(r), sim=args.sim, port=args.port,
                                                           projector=args.projector, yes=args.yes, quiet=quiet))


def run(args) -> int:
    from fab.cli import COMMANDS

    _check(args)
    out = pathlib.Path(args.out)
    before = {p.name for p in out.iterdir()} if out.is_dir() else None
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        from design.atomic import unwritable_reason

        raise FabError(f"cannot write {out}: {unwritable_reason(out, exc)}") from None
    d, j, r, html = out / "design", out / "job", out / "run", out / "report.html"
    q = bool(getattr(args, "quiet", False))
    summary = {"mesh": args.mesh, "out": str(out), "design": str(d), "job": str(j), "report": str(html),
               "run": None, "printed": False, "steps": []}
    try:  # until the printer is involved, a failure leaves nothing of a step that did not finish
        _design(args, d, q)
        summary["steps"].append("design")
        _plan(args, d, j, q)
        summary["steps"].append("plan")
    except BaseException:
        _remove_new(out, before, keep={"design"} if "design" in summary["steps"] else set())
        raise
    rc = 0
    printing = args.sim or args.port
    if printing and "print" not in COMMANDS:
        summary["note"] = "this fab has no `fab print` (drivers not installed): stopped after the plan"
        printing = False
    if printing:
        if r.exists():
            import shutil

            shutil.rmtree(r)  # a run folder is never reused by fab print; --force said this one may go
        summary["run"] = str(r)
        try:
            rc = _print(args, j, r, q)
        except BaseException:
            if (r / "journal.jsonl").exists():  # the report then shows where the run stopped
                try:
                    pipeline.write_report(d, html, job_dir=j, run_dir=r)
                except FabError as exc:  # the print's own error is the one to show
                    print(f"fab make: the report could not be written: {exc}", file=sys.stderr)
            raise
        summary["steps"].append("print")
        summary["printed"] = rc == 0
    elif "note" not in summary:
        summary["note"] = (f"nothing printed (no --sim or --port); to print: fab print {j} --port PORT "
                           f"--projector SPEC, or: fab print {j} --sim --yes")
    rep = pipeline.write_report(d, html, job_dir=j, run_dir=r if summary["run"] else None)
    summary["steps"].append("report")
    summary["report_images"] = len(rep["images"])
    summary["exit_code"] = rc
    (out / "make.json").write_text(json.dumps(summary, indent=1))
    if args.json:
        print(json.dumps(summary))
    else:
        _show(summary, rc, d, j, r, html, out)
    return rc


def _show(summary: dict, rc: int, d, j, r, html, out) -> None:
    """The summary of fab make on stdout: the steps done and where each output is."""
    print(f"fab make: {' -> '.join(summary['steps'])}" + ("" if rc == 0 else f" (print exit code {rc})"))
    print(f"  design bundle: {d} (pattern.svg, preview.png, folded.obj, report.json)")
    print(f"  print job:     {j} (job.yaml, masks/, cut.svg, cut.dxf, front.sl1, back.sl1, contact_sheet.png)")
    if summary["run"]:
        print(f"  print run:     {r} (journal.jsonl, run.log, serial.log)")
    print(f"  report:        {html}")
    print(f"  summary:       {out / 'make.json'}")
    if summary.get("note"):
        print(f"  note: {summary['note']}")
