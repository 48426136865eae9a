"""What ``fab design`` does: :func:`design_mesh` designs a mesh for :class:`DesignOptions` and writes the bundle.

Steps: the mesh is read and checked (design.intake), simplified past ``max_faces`` (design.simplify), designed
(fab.design_report's choice of design.optimize or design.kirigami; design.printable with ``--printer``), measured
against the mesh given, and written as a design bundle (design.bundle, docs/bundle-format.md). It is one of the
functions of the application layer :mod:`fab.pipeline`, which names it with the others.
"""

from __future__ import annotations

import math
import os
import pathlib
import time
from dataclasses import dataclass, replace

import numpy as np

from design.errors import DesignError

# more faces than this are simplified first (design/simplify.py says why); --max-faces 0 keeps them all. Measured
# on sub_mountain_loop1 (202k faces; benchmarks/results_design.md, 2026-12-15, commit 9d3560b): simplified to 35k
# it designs in 36 s wall (0.174 % against the mesh given), to 50k in 49 s (0.150 %): 35k keeps the whole run
# under a minute with room for this machine's swings in speed (up to 1.8x between runs), and the largest mesh the
# cut benchmarks use (face_mask_bff, 34k) as it is
DEFAULT_MAX_FACES = 35_000
# fewer Hausdorff samples than this measure too little of a surface to compare designs (fab inspect's bound)
MIN_SAMPLES = 100
CUT_MODES = ("none", "interior", "hybrid", "boundary")


def quiet(*args, **kwargs) -> None:
    """A progress callback that shows nothing."""


@dataclass(frozen=True)
class DesignOptions:
    """How ``fab design`` designs a mesh; validated when built (the messages name the command's options).

    Attributes
    ----------
    unit_mm : size of one model unit in millimetres.
    lam : the fold's rigidity weight (the paper's lambda).
    max_rounds : flatten/fold rounds of the inner loop at most.
    samples : Hausdorff samples per surface.
    max_faces : a mesh with more faces is simplified first; 0 keeps every face.
    accept_flat : write a design whose folded shape collapsed to the flat sheet (a warning, not an error).
    cuts : one of :data:`CUT_MODES`.
    tolerance, max_cut_length : lengths in model units, or percentages of the diagonal ("2%").
    xi_deg : the angle-sum band around 360 degrees left uncut.
    constraints : a constraints YAML file (design.constraints), or None.
    printer : a printer profile: design for the folds it makes (design.printable); None: a geometric design.
    calibration : the fold law's file (default: the paper's fit for the printer's film and body layer).
    size_mm : the longest side of the input's bounding box in mm (sets unit_mm; with ``printer``).
    panel_mm : the printable design's coarse triangles are about this long (mm); a tuple of lengths, or "auto"
        (design.printable_search.AUTO_PANEL_MM), are each tried and the best predicted print kept.
    stages : with ``printer``: also design the paper's four stages at the panel size kept
        (design.printable_stages) and report each one's predicted print.

    Raises
    ------
    DesignError
        For a value out of range.
    """

    unit_mm: float = 1.0
    lam: float = 10.0
    max_rounds: int = 20
    samples: int = 20000
    max_faces: int = DEFAULT_MAX_FACES
    accept_flat: bool = False
    cuts: str = "none"
    tolerance: str = "1%"
    max_cut_length: str | None = None
    xi_deg: float = 180.0 / 16
    constraints: str | None = None
    printer: str | os.PathLike | None = None
    calibration: str | os.PathLike | None = None
    size_mm: float | None = None
    panel_mm: float | tuple | str = "auto"
    stages: bool = False

    def __post_init__(self):
        if self.size_mm is not None and not self.size_mm > 0:
            raise DesignError(f"--size-mm must be positive, got {self.size_mm}")
        if not (self.panel_mm == "auto" or all(x > 0 for x in np.atleast_1d(np.asarray(self.panel_mm, float)))):
            raise DesignError(f"--panel-mm must be auto or positive lengths in mm, got {self.panel_mm}")
        if self.calibration and not self.printer:
            raise DesignError("--calibration designs for a printer: give --printer too")
        if self.stages and not self.printer:
            raise DesignError("--stages designs the four stages for a printer: give --printer too")
        if self.unit_mm <= 0:
            raise DesignError(f"--unit-mm must be positive, got {self.unit_mm}")
        if self.max_faces < 0:
            raise DesignError(f"--max-faces must be 0 (keep every face) or a face count, got {self.max_faces}")
        if not self.lam > 0:
            raise DesignError(f"--lambda must be positive (the paper's is 10), got {self.lam}")
        if self.max_rounds < 1:
            raise DesignError(f"--max-rounds must be 1 or more, got {self.max_rounds}")
        if self.samples < MIN_SAMPLES:
            raise DesignError(f"--samples must be at least {MIN_SAMPLES}, got {self.samples}")
        if self.cuts not in CUT_MODES:
            raise DesignError(f"--cuts must be one of {', '.join(CUT_MODES)}, got {self.cuts!r}")

    def cut_parameters(self):
        """The cut options as a design.kirigami.CutParameters, or None for a design without cuts or constraints.

        Raises
        ------
        DesignError
            For a bad tolerance, cut-length budget or xi.
        """
        from design.kirigami import CutParameters, parse_length

        if self.cuts == "none" and not self.constraints:
            return None
        tol, tol_rel = parse_length(self.tolerance)
        if not self.xi_deg >= 0:
            raise DesignError(f"--xi-deg must be zero or positive, got {self.xi_deg}")
        budget, budget_rel = (parse_length(self.max_cut_length, "--max-cut-length")
                              if self.max_cut_length is not None else (None, None))
        return CutParameters(mode=self.cuts, tolerance=tol,
                             tolerance_rel=tol_rel if tol_rel is not None else 0.01,
                             xi_rad=math.radians(self.xi_deg), max_cut_length=budget, max_cut_length_rel=budget_rel)


@dataclass(frozen=True)
class DesignResult:
    """A written design: the design (design.optimize.Design), its report.json, and the bundle's folder."""

    design: object
    report: dict
    out_dir: pathlib.Path


def design_mesh(mesh_path, out_dir, options: DesignOptions = DesignOptions(), *, force: bool = False,
                progress=None) -> DesignResult:
    """Design ``mesh_path`` and write the design bundle at ``out_dir`` (docs/bundle-format.md).

    Steps: the options' cut parameters and the output folder are checked before the work; the mesh is read,
    simplified past ``options.max_faces``, designed (with cuts when asked), checked to fold
    (:func:`fab.design_report.check_folds`), reported (:func:`fab.design_report.design_report`) and written.

    Raises
    ------
    DesignError
        For a bad mesh or option, a design that failed to fold (unless ``options.accept_flat``), or an
        ``out_dir`` that may not be replaced (an earlier bundle is, with ``force``).
    """
    from design.bundle import check_bundle_target, write_bundle
    from fab.design_report import check_folds, design_report, design_surface_of, measure_against_given

    progress = progress or quiet
    cut = options.cut_parameters()  # before the work, too
    inputs = [mesh_path] + ([options.constraints] if options.constraints else [])
    check_bundle_target(out_dir, force=force, keep=inputs)  # before the minutes of work, and again at the end
    t0 = time.perf_counter()
    if options.printer:
        return _design_for_printer(mesh_path, out_dir, options, cut, inputs, force, progress, t0)
    got = _intake(mesh_path, options, progress)
    design = design_surface_of(got.mesh, options, cut, progress, simplified=got.simplified is not None)
    if got.simplified is not None:
        got.simplified["metrics_vs_input"] = measure_against_given(design, got.given, got.given_tree,
                                                                   options.samples)
    check_folds(design, mesh_path, options.accept_flat)
    report = design_report(design, got.report, options.unit_mm, time.perf_counter() - t0, got.simplified)
    progress("writing", None, str(out_dir))
    write_bundle(out_dir, design, report, unit_mm=options.unit_mm, force=force, keep=inputs)
    return DesignResult(design=design, report=report, out_dir=pathlib.Path(out_dir))


def panel_words(panel_mm) -> str:
    """``--panel-mm`` as the command line spells it (``9.0``, ``9.0,12.0``, ``auto``)."""
    if isinstance(panel_mm, str):
        return panel_mm
    return ",".join(repr(float(x)) for x in np.atleast_1d(panel_mm))


def _design_for_printer(mesh_path, out_dir, options: DesignOptions, cut, inputs, force, progress, t0):
    """``fab design --printer``: the design for the folds the printer makes (design.printable), measured against
    the mesh given, with the printer's identity in report.json."""
    from design.bundle import write_bundle
    from design.closest_point import ClosestPoint
    from design.intake import load_mesh
    from design.optimize import DesignParameters
    from design.printable import PrintableParameters, design_printable
    from design.printable_search import AUTO_PANEL_MM, design_printable_search
    from fab.design_report import check_folds, design_report, measure_against_given, printable_report
    from fab.hinge_widths import load_calibration
    from fab.printer_design import printer_folds, printer_identity
    from fab.printer_profile import load_profile

    profile = load_profile(options.printer)
    cal = load_calibration(options.calibration, profile)
    mesh, intake = load_mesh(mesh_path)
    unit_mm = options.unit_mm
    if options.size_mm is not None:
        unit_mm = options.size_mm / float(np.ptp(mesh.V, axis=0).max())
    folds = printer_folds(profile, cal, printer_identity(options.printer, profile, cal, unit_mm))
    tree = ClosestPoint(mesh.V, mesh.F)
    params = DesignParameters(lam=options.lam, max_inner_iterations=options.max_rounds,
                              hausdorff_samples=options.samples)
    cons = None
    if options.constraints:
        from design.constraints import load_constraints
        cons = load_constraints(options.constraints, mesh.V, mesh.F)
    if isinstance(options.panel_mm, (int, float)):
        design = design_printable(mesh, unit_mm, folds, params, PrintableParameters(panel_edge_mm=options.panel_mm),
                                  cut=cut, constraints=cons, given=mesh, given_tree=tree, progress=progress)
    else:
        sizes = AUTO_PANEL_MM if options.panel_mm == "auto" else tuple(options.panel_mm)
        design = design_printable_search(mesh, unit_mm, folds, sizes, params, cut=cut, constraints=cons,
                                         given=mesh, given_tree=tree, progress=progress)
    check_folds(design, mesh_path, options.accept_flat)
    stages = _stages(design, mesh, unit_mm, folds, params, options, tree, progress) if options.stages else None
    simplified = {"from_vertices": int(len(mesh.V)), "from_faces": int(len(mesh.F)),
                  "vertices": int(len(design.input.V)), "faces": int(len(design.input.F)),
                  "method": "design.printable: simplified to the printable panel size",
                  "metrics_vs_input": measure_against_given(design, mesh, tree, options.samples)}
    report = design_report(design, intake, unit_mm, time.perf_counter() - t0, simplified)
    report["printer"] = folds.identity
    report["printable"] = printable_report(design, folds)
    if stages is not None:
        report["printable"]["stages"] = stages
    progress("writing", None, str(out_dir))
    write_bundle(out_dir, design, report, unit_mm=unit_mm, force=force, keep=inputs)
    return DesignResult(design=design, report=report, out_dir=pathlib.Path(out_dir))


def _stages(design, mesh, unit_mm, folds, params, options: DesignOptions, tree, progress) -> list[dict]:
    """``--stages``: the paper's four stages at the panel size ``design`` was made with (design.printable_stages),
    that design standing for its own stage. The stages are the method's, made without the designer's
    constraints."""
    from design.printable import PrintableParameters
    from design.printable_stages import HYBRID, INTERIOR, OPTIMIZED, printable_stages

    made = design.iterations["printable"]["parameters"]
    printable = PrintableParameters(panel_edge_mm=made["panel_edge_mm"], time_budget_s=made["time_budget_s"])
    own = {"none": OPTIMIZED, "interior": INTERIOR, "hybrid": HYBRID}.get(options.cuts)
    kept = (own, design) if own and not options.constraints else None
    cut = options.cut_parameters() or replace(options, cuts="hybrid").cut_parameters()
    return printable_stages(mesh, unit_mm, folds, params, printable, cut, given=mesh,
                            given_tree=tree, kept=kept, progress=progress)


@dataclass(frozen=True)
class _Intake:
    """The mesh as given, the mesh designed (simplified past ``max_faces``), the intake report, and when it was
    simplified the simplification's report and the given mesh's closest-point tree (else None)."""

    given: object
    mesh: object
    report: object
    simplified: dict | None = None
    given_tree: object = None


def _intake(mesh_path, options: DesignOptions, progress) -> _Intake:
    from design.closest_point import ClosestPoint
    from design.intake import load_mesh
    from design.simplify import simplify

    mesh, intake = load_mesh(mesh_path)
    progress("intake", None, f"{len(mesh.V)} vertices, {len(mesh.F)} faces; merged {intake.merged_vertices} "
                             f"duplicate vertices, dropped {intake.dropped_degenerate_faces} degenerate faces")
    if not (options.max_faces and len(mesh.F) > options.max_faces):
        return _Intake(given=mesh, mesh=mesh, report=intake)
    tree = ClosestPoint(mesh.V, mesh.F)  # for the simplification's and the designs' figures
    simpler, simp = simplify(mesh, options.max_faces, source=str(mesh_path), samples=options.samples, tree=tree)
    h = simp.hausdorff
    progress("intake", None, f"simplified to {len(simpler.F)} faces (--max-faces {options.max_faces}): Hausdorff "
                             f"to the input mean {100 * h['hausdorff_mean_rel']:.3f} % max "
                             f"{100 * h['hausdorff_max_rel']:.3f} % of its diagonal")
    return _Intake(given=mesh, mesh=simpler, report=intake, simplified=simp.as_dict(), given_tree=tree)
