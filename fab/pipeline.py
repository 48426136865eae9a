"""What each fab command does, as functions of typed options: the application layer under the CLI.

    design_mesh(mesh, out_dir, DesignOptions)    -> DesignResult   the design bundle (fab design)
    plan_job(design_dir, out_dir, PlanOptions)   -> dict           the print job and its report (fab plan)
    print_job(job_dir, PrintOptions)             -> int            a print or a dry run (fab print)
    write_report(design_dir, out, ...)           -> dict           the HTML page (fab report)
    inspect_part(scan, design_dir, ...)          -> dict           a scan against the design (fab inspect)

``design_mesh`` and its options live in :mod:`fab.design_step` and are named here with the others. The
``fab.cmd_*`` modules parse the command line into these options, call these functions and print what they
return; ``fab make`` (fab.cmd_make) calls them in turn. Each function checks its outputs before its work (nothing a
user made is replaced) and writes them atomically; an expected problem is a FabError or DesignError naming the
file, key or option, the CLI's exit code 1.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import pathlib
from dataclasses import dataclass

from calibration import POLICIES
from fab.design_step import CUT_MODES, DEFAULT_MAX_FACES, MIN_SAMPLES, DesignOptions, DesignResult, design_mesh, quiet
from fab.errors import FabError
from fab.verdict import ErrorLimit

__all__ = ["CUT_MODES", "DEFAULT_MAX_FACES", "MIN_SAMPLES", "DesignOptions", "DesignResult", "PlanOptions",
           "PrintOptions", "design_mesh", "inspect_part", "plan_job", "print_job", "write_report"]


# ---------------------------------------------------------------------------------------------- fab plan

@dataclass(frozen=True)
class PlanOptions:
    """How ``fab plan`` plans a job.

    Attributes
    ----------
    printer : the printer profile's path.
    calibration : a calibration file's path, or None for the paper's fit (fab.hinge_widths.load_calibration).
    policy : one of calibration.POLICIES, for the angles outside the calibrated range.
    max_error : refuse a plan whose predicted part is further than this from the design (None: no limit).
    name : the job's name (default: the design folder's).

    Raises
    ------
    FabError
        For an unknown policy.
    """

    printer: str | os.PathLike
    calibration: str | os.PathLike | None = None
    policy: str = "error"
    max_error: ErrorLimit | None = None
    name: str | None = None

    def __post_init__(self):
        if self.policy not in POLICIES:
            raise FabError(f"unknown policy {self.policy!r}; use one of {', '.join(POLICIES)}")


def plan_job(design_dir, out_dir, options: PlanOptions, *, force: bool = False, progress=None, now=None) -> dict:
    """Plan the bundle at ``design_dir`` for ``options.printer`` and write the job at ``out_dir``
    (docs/job-format.md); returns the job's report.

    Steps: the output folder, the job's name, the profile and its layers' Z are checked before the masks'
    seconds; the plan (:func:`fab.plan.make_plan`), its distance to input.obj and its verdict (fab.verdict);
    past ``options.max_error`` nothing is written; else the job is written atomically (fab.job).

    Raises
    ------
    FabError
        On any user-fixable problem, or a predicted error past ``options.max_error``; ``out_dir`` is then left as
        it was.
    """
    from design.atomic import atomic_directory, check_replaceable
    from fab.bundle_io import read_bundle
    from fab.hinge_widths import load_calibration
    from fab.printer_design import check_made_for
    from fab.job import is_job_dir, job_name, layer_table, write_job
    from fab.plan import make_plan
    from fab.printer_profile import load_profile
    from fab.verdict import check_limit, distance_to_input, verdict

    progress = progress or quiet
    out = pathlib.Path(out_dir)
    inputs = [p for p in (design_dir, options.printer, options.calibration) if p]
    check_replaceable(out, force=force, is_own=is_job_dir, what="a print job", keep=inputs, error=FabError)
    name = job_name(design_dir, options.name)
    profile = load_profile(options.printer)
    layer_table(profile)  # every layer's Z within the travel and rising, before the masks' seconds
    bundle = read_bundle(design_dir)
    cal = load_calibration(options.calibration, profile)
    check_made_for(bundle.report, options.printer, cal, design_dir, force)
    plan = make_plan(bundle, profile, cal, policy=options.policy, progress=progress)
    progress("distance to input.obj")
    plan.report["predicted"]["to_input"] = distance_to_input(bundle, plan.predicted)
    v = verdict(plan.report)
    plan.report["verdict"] = v.as_dict()
    limit = options.max_error
    if limit is not None:
        past = check_limit(v, limit)
        plan.report["max_predicted_error"] = {"limit": limit.text, "limit_mm": limit.limit_mm(v.diagonal_mm),
                                              "passed": past is None}
        if past:
            raise FabError(f"{past}; {out} not written")
    with atomic_directory(out) as tmp:
        return write_job(plan, tmp, name=name, progress=progress, now=now)


# ---------------------------------------------------------------------------------------------- fab print

@dataclass(frozen=True)
class PrintOptions:
    """How ``fab print`` runs a job: on the printer (``port`` and ``projector``) or simulated (``sim``), with the
    options of that command (fab.cmd_print)."""

    run_dir: str | None = None
    port: str | None = None
    projector: str | None = None
    sim: bool = False
    faults: str = ""
    seed: int = 0
    dialect: str = "marlin"
    baud: int | None = None
    yes: bool = False
    json: bool = False
    quiet: bool = False


def print_job(job_dir, options: PrintOptions) -> int:
    """Print the job at ``job_dir`` (or dry-run it): ``fab print`` itself (fab.cmd_print.run, where the operator's
    keys, the simulator and its ledger check are), given these options. Returns its exit code (0, or 3 when the
    simulator's ledger differs from the job); its messages go to stdout and stderr as the command's.

    Raises
    ------
    drivers' errors (JobError, PrinterError, ...), KeyboardInterrupt
        As ``fab print``: the projector black first.
    """
    from fab.cmd_print import run

    return int(run(argparse.Namespace(job_dir=str(job_dir), resume=None, **dataclasses.asdict(options))) or 0)


# ---------------------------------------------------------------------------------------------- fab report

def write_report(design_dir, out, job_dir=None, run_dir=None, hinge_rows: int = 40) -> dict:
    """Build the report page (fab.report_html) and write it atomically at ``out``; returns the summary (images,
    figures, absent parts, ``report`` and ``bytes``).

    Raises
    ------
    FabError
        For unreadable inputs, or an ``out`` that is a folder, a file other than an HTML page, or unwritable.
    """
    from fab.report_file import check_page_target, write_page
    from fab.report_html import build_report

    out = pathlib.Path(out)
    check_page_target(out)
    page, summary = build_report(design_dir, job_dir=job_dir, run_dir=run_dir, hinge_rows=hinge_rows)
    write_page(out, page)
    summary["report"] = str(out)
    summary["bytes"] = len(page.encode("utf-8"))
    return summary


# ---------------------------------------------------------------------------------------------- fab inspect

def inspect_part(scan_path, design_dir, out=None, scan_unit_mm: float = 1.0, samples: int = 20000,
                 force: bool = False) -> dict:
    """Align the scan to the design's folded shape and measure it (fab.inspect_scan); returns the report, and
    writes ``out`` when given (atomically: a new or empty folder, or with ``force`` the output of an earlier
    inspect; nothing else is replaced).

    Raises
    ------
    FabError
        A missing or unreadable scan or bundle, a non-positive unit, an ``out`` that may not be replaced.
    """
    import numpy as np

    from design.atomic import atomic_directory, check_replaceable
    from fab.bundle_io import read_bundle
    from fab.inspect_scan import (OUT_FILES, inspect, is_inspect_dir, load_scan, write_aligned_scan,
                                  write_heatmap_png)

    if not scan_unit_mm > 0:
        raise FabError(f"--scan-unit-mm must be positive, got {scan_unit_mm}")
    if samples < MIN_SAMPLES:
        raise FabError(f"--samples must be at least {MIN_SAMPLES}, got {samples}")
    if out:
        check_replaceable(out, force=force, is_own=is_inspect_dir, what="the output of fab inspect",
                          keep=[scan_path, design_dir], error=FabError)
    bundle = read_bundle(design_dir)
    scan = load_scan(scan_path, scan_unit_mm)
    used = np.unique(bundle.faces)
    remap = np.full(len(bundle.folded_mm), -1)
    remap[used] = np.arange(len(used))
    Vd, Fd = bundle.folded_mm[used], remap[bundle.faces]
    report, reg, d_face = inspect(scan, Vd, Fd, samples=samples)
    report["design_dir"] = str(design_dir)
    if out:
        out = pathlib.Path(out)
        with atomic_directory(out) as tmp:
            report["heatmap_max_mm"] = write_heatmap_png(tmp / OUT_FILES["heatmap"], Vd, Fd, d_face)
            write_aligned_scan(tmp / OUT_FILES["aligned_scan"], scan, reg)
            report["files"] = {k: str(out / name) for k, name in OUT_FILES.items()}
            (tmp / OUT_FILES["report"]).write_text(json.dumps(report, indent=1))
    return report
