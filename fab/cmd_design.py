"""`fab design MESH -o DIR`: optimize a surface into a truly foldable pattern and write the design bundle."""

from __future__ import annotations

import json
import logging
import math
import platform
import sys
import time

from fab.arg_types import finite_float
from fab import __version__
from fab.progress import Progress

log = logging.getLogger(__name__)

# more faces than this are simplified first (design/simplify.py says why); --max-faces 0 keeps them all. Measured
# on sub_mountain_loop1 (202k faces; benchmarks/results_design.md, 2026-12-15, commit 9d3560b): simplified to 35k
# it designs in 36 s wall (0.174 % against the mesh given), to 50k in 49 s (0.150 %): 35k keeps the whole run
# under a minute with room for this machine's swings in speed (up to 1.8x between runs), and the largest mesh the
# cut benchmarks use (face_mask_bff, 34k) as it is
DEFAULT_MAX_FACES = 35_000
# fewer Hausdorff samples than this measure too little of a surface to compare designs (fab inspect's bound)
MIN_SAMPLES = 100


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
    p.add_argument("--cuts", choices=("none", "interior", "hybrid", "boundary"), default="none",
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
    p.add_argument("--constraints", metavar="FILE", help="YAML file of forbidden/preferred regions, edge weights "
                                                          "and hand-picked cuts (see design.constraints)")
    p.set_defaults(run=run)


def build_report(design, intake, unit_mm: float, elapsed_s: float, simplified: dict | None = None) -> dict:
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
    return out


def run(args) -> int:
    from design.bundle import check_bundle_target, write_bundle
    from design.intake import load_mesh
    from design.optimize import DesignParameters, design_surface
    from design.errors import DesignError
    from design.closest_point import ClosestPoint
    from design.hausdorff import hausdorff
    from design.simplify import simplify

    if args.unit_mm <= 0:
        raise DesignError(f"--unit-mm must be positive, got {args.unit_mm}")
    if args.max_faces < 0:
        raise DesignError(f"--max-faces must be 0 (keep every face) or a face count, got {args.max_faces}")
    if not args.lam > 0:
        raise DesignError(f"--lambda must be positive (the paper's is 10), got {args.lam}")
    if args.max_rounds < 1:
        raise DesignError(f"--max-rounds must be 1 or more, got {args.max_rounds}")
    if args.samples < MIN_SAMPLES:
        raise DesignError(f"--samples must be at least {MIN_SAMPLES}, got {args.samples}")
    cut = _cut_parameters(args) if args.cuts != "none" or args.constraints else None  # before the work, too
    inputs = [args.mesh] + ([args.constraints] if args.constraints else [])
    check_bundle_target(args.out, force=args.force, keep=inputs)  # before the minutes of work, and again at the end
    t0 = time.perf_counter()
    progress = Progress(enabled=not args.quiet)
    mesh, intake = load_mesh(args.mesh)
    progress("intake", None, f"{len(mesh.V)} vertices, {len(mesh.F)} faces; merged {intake.merged_vertices} "
                             f"duplicate vertices, dropped {intake.dropped_degenerate_faces} degenerate faces")
    original, simplified = mesh, None
    if args.max_faces and len(mesh.F) > args.max_faces:
        given_tree = ClosestPoint(original.V, original.F)  # for the simplification's and the designs' figures
        mesh, simp = simplify(mesh, args.max_faces, source=str(args.mesh), samples=args.samples, tree=given_tree)
        h = simp.hausdorff
        progress("intake", None, f"simplified to {len(mesh.F)} faces (--max-faces {args.max_faces}): Hausdorff to "
                                 f"the input mean {100 * h['hausdorff_mean_rel']:.3f} % max "
                                 f"{100 * h['hausdorff_max_rel']:.3f} % of its diagonal")
        simplified = simp.as_dict()
    params = DesignParameters(lam=args.lam, max_inner_iterations=args.max_rounds, hausdorff_samples=args.samples)
    if cut is not None:
        design = _design_with_cuts(mesh, params, cut, args, progress, simplified=simplified is not None)
    else:
        design = design_surface(mesh, params, progress=progress)
    if simplified is not None:
        # the figures that matter to the designer: the folded shapes against the mesh they gave
        shapes = dict(design.shapes, final=(design.X, design.F))
        simplified["metrics_vs_input"] = {
            key: hausdorff(X, F, original.V, original.F, samples=args.samples, tree_b=given_tree).as_dict()
            for key, (X, F) in shapes.items()}
    _check_folds(design, args)
    report = build_report(design, intake, args.unit_mm, time.perf_counter() - t0, simplified)
    progress("writing", None, str(args.out))
    write_bundle(args.out, design, report, unit_mm=args.unit_mm, force=args.force, keep=inputs)
    progress.done()
    if args.json:
        print(json.dumps({k: {kk: vv for kk, vv in v.items() if kk != "overlapping_face_pairs"}
                          for k, v in report["metrics"].items()}))
    else:
        for line in summary_lines(report):
            print(line)
        for line in stage_lines(report):
            print(line)
        print(f"bundle written to {args.out}")
    return 0


def _check_folds(design, args) -> None:
    """A design whose folded shape collapsed to the flat sheet (design.flatness) is an error, unless the user
    accepts it (``--accept-flat``: a warning then)."""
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
    if not args.accept_flat:
        raise DesignError(f"{args.mesh}: {what}; {hint}; --accept-flat writes it anyway")
    log.warning("%s: %s (written anyway: --accept-flat)", args.mesh, what)


def _cut_parameters(args):
    """The cut options as design.kirigami.CutParameters (DesignError for a bad one)."""
    from design.errors import DesignError
    from design.kirigami import CutParameters, parse_length

    tol, tol_rel = parse_length(args.tolerance)
    if not args.xi_deg >= 0:
        raise DesignError(f"--xi-deg must be zero or positive, got {args.xi_deg}")
    budget, budget_rel = (parse_length(args.max_cut_length, "--max-cut-length")
                          if args.max_cut_length is not None else (None, None))
    return CutParameters(mode=args.cuts, tolerance=tol,
                         tolerance_rel=tol_rel if tol_rel is not None else 0.01, xi_rad=math.radians(args.xi_deg),
                         max_cut_length=budget, max_cut_length_rel=budget_rel)


def _design_with_cuts(mesh, params, cut, args, progress, simplified: bool = False):
    from design.constraints import CutConstraints, load_constraints
    from design.kirigami import design_kirigami

    no_ids = f"--max-faces {args.max_faces} simplified away" if simplified else None
    cons = (load_constraints(args.constraints, mesh.V, mesh.F, no_ids=no_ids) if args.constraints
            else CutConstraints.none(len(mesh.V)))
    return design_kirigami(mesh, params, cut, cons, progress=progress)


def stage_lines(report: dict) -> list[str]:
    """The paper's four stages (Table 2): Hausdorff mean and max, cuts and their length."""
    out = []
    for s in report.get("stages") or []:
        out.append(f"stage {s['name']:34s} Hausdorff mean {s['hausdorff_mean']:.4g} "
                   f"({100 * s['hausdorff_mean_rel']:.3f} %)  max {s['hausdorff_max']:.4g} "
                   f"({100 * s['hausdorff_max_rel']:.3f} %)  cuts {s['cuts']}  length {s['cut_length']:.4g}")
    return out
