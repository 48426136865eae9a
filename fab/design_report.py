"""The steps of ``fab design`` between the mesh and the bundle: the design (with cuts or without), its figures
against the mesh given when that was simplified, the check that it folds, and the bundle's report.json.
"""

from __future__ import annotations

import logging
import math
import platform

from fab import __version__

log = logging.getLogger(__name__)


def design_surface_of(mesh, options, cut, progress, simplified: bool = False):
    """The design of ``mesh`` (design.mesh.Mesh) for fab.pipeline.DesignOptions ``options``: with cuts
    (design.kirigami) when ``cut`` (design.kirigami.CutParameters) is given, else the uncut design.

    Raises
    ------
    DesignError
        For a bad constraints file, or when the solver cannot design the surface.
    """
    from design.optimize import DesignParameters, design_surface

    params = DesignParameters(lam=options.lam, max_inner_iterations=options.max_rounds,
                              hausdorff_samples=options.samples)
    if cut is None:
        return design_surface(mesh, params, progress=progress)
    from design.constraints import CutConstraints, load_constraints
    from design.kirigami import design_kirigami

    no_ids = f"--max-faces {options.max_faces} simplified away" if simplified else None
    cons = (load_constraints(options.constraints, mesh.V, mesh.F, no_ids=no_ids) if options.constraints
            else CutConstraints.none(len(mesh.V)))
    return design_kirigami(mesh, params, cut, cons, progress=progress)


def measure_against_given(design, given, tree, samples: int) -> dict:
    """The folded shapes of ``design`` (each of ``design.shapes`` and the final one) against the mesh the
    designer gave (``given``, before simplification; ``tree`` its design.closest_point.ClosestPoint): the figures
    that matter to the designer."""
    from design.hausdorff import hausdorff

    shapes = dict(design.shapes, final=(design.X, design.F))
    return {key: hausdorff(X, F, given.V, given.F, samples=samples, tree_b=tree).as_dict()
            for key, (X, F) in shapes.items()}


def check_folds(design, mesh_path, accept_flat: bool) -> None:
    """A design whose folded shape collapsed to the flat sheet (design.flatness) is an error, unless the user
    accepts it (``accept_flat``: a warning then).

    Raises
    ------
    DesignError
        For a collapsed design without ``accept_flat``.
    """
    from design.errors import DesignError
    from design.flatness import flatness

    flat = flatness(design.X, design.input.V, design.hinges.angle_rad)
    if not flat.collapsed:
        return
    f = design.figures["final"]
    what = (f"the design failed to fold: its folded shape is flat (depth {100 * flat.depth_rel:.2f} % of the "
            f"diagonal against the surface's {100 * flat.input_depth_rel:.2f} %, largest fold "
            f"{math.degrees(flat.max_fold_rad):.1f} deg), {100 * f.hausdorff_mean_rel:.1f} % from the surface")
    hint = "cut the surface (--cuts hybrid or --cuts boundary; with cuts, a smaller --tolerance cuts more)"
    if not accept_flat:
        raise DesignError(f"{mesh_path}: {what}; {hint}; --accept-flat writes it anyway")
    log.warning("%s: %s (written anyway: --accept-flat)", mesh_path, what)


def design_report(design, intake, unit_mm: float, elapsed_s: float, simplified: dict | None = None) -> dict:
    """The bundle's report.json (docs/bundle-format.md): versions, units, the input and its intake, the vertex
    source, metrics, iterations, timings, parameters, cuts and stages, and how much the hinges fold."""
    from design.fold_angles import angle_summary, fold_angles

    return {
        "software_version": __version__,
        "python": platform.python_version(),
        "units": {"model_unit_mm": unit_mm},
        "input": {"vertices": int(len(design.input.V)), "faces": int(len(design.input.F)),
                  "bbox_diagonal": design.input.bbox_diagonal, "intake": intake.as_dict(),
                  "simplified": simplified},
        "vertex_source": design.vertex_source.tolist(),
        "metrics": design.metrics,
        "iterations": design.iterations,
        "timings": dict(design.timings, total_s=elapsed_s),
        "parameters": design.parameters.as_dict(),
        "cut_parameters": design.cut_parameters or None,
        "cuts": design.cuts,
        "stages": design.stages,
        "hinges": {"count": int(len(design.hinges.angle_rad)),
                   "sign": "positive = valley seen from the front (+z of the pattern), negative = mountain",
                   # how much the design folds, against the input surface's own dihedral angles
                   # (design.fold_angles.angle_summary says why both)
                   "fold": angle_summary(design.hinges.angle_rad),
                   "input_dihedral": angle_summary(fold_angles(design.input.V, design.input.F).angle_rad)},
    }


def printable_report(design, folds) -> dict:
    """report.json's ``printable``: how the design was made for the printer (design.printable) and what the
    printer will make of it: the predicted print's figures against the mesh designed and against the mesh given."""
    info = dict(design.iterations.get("printable", {}))
    info["predicted"] = design.figures["predicted"].as_dict()
    return info


def stage_figure(f: dict | None) -> str | None:
    """A printable stage's figure (design.printable_stages: ``mean_rel``, ``max_rel``) as "mean / max %"."""
    return None if not f else f"{100 * f['mean_rel']:.2f} / {100 * f['max_rel']:.1f} %"


def printable_stage_table(report: dict) -> tuple[list[str], list[tuple], str] | None:
    """report.json's ``printable.stages`` (``fab design --stages``, design.printable_stages) as a table: header,
    one row per stage (mean / max in % of the diagonal of the mesh given) and where it comes from; None without
    stages."""
    stages = (report.get("printable") or {}).get("stages") or []
    if not stages:
        return None
    pct = stage_figure
    header = ["stage", "cuts", "exact pair (mean / max, % of diagonal)", "printable design", "predicted print",
              "folding hinges", "note"]
    return header, [(s["name"], s["cuts"], pct(s["exact"]), pct(s.get("printable")), pct(s.get("predicted")),
                     s.get("folding_hinges"),
                     f"as {s['same_as']}" if s.get("same_as") else "" if s["outcome"] == "printable" else s["outcome"])
                    for s in stages], ("from report.json printable.stages (fab design --stages): each stage's exact "
                                       "pair of the coarse mesh through the hinge selection, against the mesh given")
