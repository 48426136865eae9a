"""Design for the printer: every hinge rigid or folding by an angle the calibrated law reaches (experimental).

A printed hinge folds by 0 (no gap: the two faces are one flat panel) or by an angle in [alpha_min, alpha_max];
between the two lies a dead band that no width reaches (../shared/docs/printable-design.md). The solver's exact
designs spread the surface's curvature over many small folds, most of them in the band, so a printable design
is made in three steps:

1. a coarse mesh: the surface simplified (design.simplify) to triangles of about ``panel_edge_mm`` (panels must
   carry their hinges; the paper printed models of tens to hundreds of triangles), designed exactly as any other
   (design.optimize, or design.kirigami with cuts);
2. hinge selection (design.hinge_selection), an outer loop on design.rounds' engine that makes the weakest
   dead-band hinges rigid and re-solves the pair exactly with those faces coplanar, pulled toward the surface
   (design.panel_fold), until every free hinge folds by alpha_min to alpha_max;
3. the predicted print: the pattern folded by the angles the printer really makes (each fold's nearest
   whole-pixel width, the calibration's quantized angles) and measured against the surface, as ``fab plan``
   will (design.refold).

With cuts, the uncut design of step 1 goes through steps 2 and 3 as well, and the cuts are kept only where the
print with them is nearer the mesh given. design.printable_search runs all this at several panel sizes, and
design.printable_stages at the paper's four stages.

The printer's side comes in as :class:`PrinterFolds` (fab builds it from the printer profile and the
calibration's reachable set; design imports neither). Lengths there are in millimetres; the mesh's model unit is
``unit_mm`` millimetres.

Where it stands (benchmarks/results_printable.md, 2026-12-21, commit 155c0f2): on the five benchmark meshes at a
95 mm diagonal every design plans with the default policy, with no hinge unreachable and no panel vanished, and
prints as designed; with hybrid cuts the print is 0.94-1.27 % of the diagonal from the mesh. Uncut, the cap
prints about as the geometric design does (1.71 against 1.78 %) and the hemisphere worse (2.20 against
1.76 %). The cut clearance beside a cut is not in the panel check (fab plan checks it).
"""

from __future__ import annotations

import logging
import time
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from design.closest_point import ClosestPoint
from design.errors import DesignError
from design.fold_angles import Hinges
from design.hausdorff import hausdorff
from design.mesh import Mesh
from design.refold import fold_pattern, relax_fold, rigid_align
from design.topology import topology

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PrinterFolds:
    """What the printer folds, in the design's terms.

    Attributes
    ----------
    rigid_below_rad : a fold below this prints rigid (no gap).
    alpha_min_rad, alpha_max_rad : the folds a hinge reaches; alpha_max is the smaller of the law's largest and the
        printer's largest fold (panel thickness).
    quantized_angles_rad : (q,) increasing, the folds whole-pixel widths give (empty: not quantized).
    quantized_widths_mm : (q,) their widths.
    build_area_mm : (width, height) the pattern must fit in.
    panel_margin_mm : solid material every panel keeps beside its hinge gaps.
    identity : what the bundle records of the printer and calibration (names, sha256s).
    """

    rigid_below_rad: float
    alpha_min_rad: float
    alpha_max_rad: float
    quantized_angles_rad: np.ndarray = field(default_factory=lambda: np.zeros(0))
    quantized_widths_mm: np.ndarray = field(default_factory=lambda: np.zeros(0))
    build_area_mm: tuple[float, float] = (np.inf, np.inf)
    panel_margin_mm: float = 0.3
    identity: dict = field(default_factory=dict)

    def __post_init__(self):
        if not 0 <= self.rigid_below_rad <= self.alpha_min_rad < self.alpha_max_rad <= np.pi:
            raise ValueError("PrinterFolds: need 0 <= rigid_below <= alpha_min < alpha_max <= pi")
        q = np.asarray(self.quantized_angles_rad, dtype=np.float64).copy()
        w = np.asarray(self.quantized_widths_mm, dtype=np.float64).copy()
        if len(q) != len(w) or np.any(np.diff(q) <= 0):
            raise ValueError("PrinterFolds: quantized angles must increase, one width each")
        q.flags.writeable = False
        w.flags.writeable = False
        object.__setattr__(self, "quantized_angles_rad", q)
        object.__setattr__(self, "quantized_widths_mm", w)

    def realized(self, angle_rad: np.ndarray) -> np.ndarray:
        """The fold each design angle prints as: 0 below the rigid threshold, else the nearest quantized fold
        (the angle itself when there is no quantization), with its sign."""
        a = np.asarray(angle_rad, dtype=np.float64)
        mag = np.abs(a)
        if len(self.quantized_angles_rad):
            q = self.quantized_angles_rad
            k = np.clip(np.searchsorted(q, mag), 1, len(q) - 1)
            lo, hi = q[k - 1], q[k]
            near = np.where(mag - lo <= hi - mag, lo, hi)
            near = np.where(mag <= q[0], q[0], np.where(mag >= q[-1], q[-1], near))
        else:
            near = mag
        return np.where(mag < self.rigid_below_rad, 0.0, np.sign(a) * near)

    def width_mm(self, angle_rad: np.ndarray) -> np.ndarray:
        """Hinge widths (mm) for folds (0 for rigid), interpolated between the quantized folds."""
        mag = np.abs(np.asarray(angle_rad, dtype=np.float64))
        if not len(self.quantized_angles_rad):
            return np.zeros_like(mag)
        w = np.interp(mag, self.quantized_angles_rad, self.quantized_widths_mm)
        return np.where(mag < self.rigid_below_rad, 0.0, w)

    def as_dict(self) -> dict:
        return {"rigid_below_rad": self.rigid_below_rad, "alpha_min_rad": self.alpha_min_rad,
                "alpha_max_rad": self.alpha_max_rad, "quantized_folds": int(len(self.quantized_angles_rad)),
                "build_area_mm": list(self.build_area_mm), "panel_margin_mm": self.panel_margin_mm,
                **self.identity}


@dataclass(frozen=True)
class PrintableParameters:
    """How the printable design is made (module docstring)."""

    panel_edge_mm: float = 8.0        # the coarse mesh's triangles are about this long
    min_faces: int = 40               # ... but at least this many
    batch_fraction: float = 0.3       # a round makes this share of the dead-band hinges rigid
    pull: float = 0.2                 # the pull toward the surface in each solve (design.panel_fold)
    max_failures: int = 40            # rejected rounds in a row before the loop gives up
    solve_iterations: int = 15        # steps of each solve with the pull on ...
    exact_iterations: int = 60        # ... and without it, until exact
    time_budget_s: float | None = 120.0  # no new round of hinge selection starts after this (None: no limit)
    stall_rounds: int = 12            # stop when this many proposals in a row left as many hinges to fix
    keep_area: float | None = 0.85    # each solve holds every face to this share of its area or more

    def as_dict(self) -> dict:
        return asdict(self)


def coarse_face_count(mesh: Mesh, unit_mm: float, params: PrintableParameters) -> int:
    """Faces of about ``panel_edge_mm`` (equilateral) over the mesh's area, at least ``min_faces``."""
    T = mesh.V[mesh.F] * unit_mm
    area = 0.5 * np.linalg.norm(np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]), axis=1).sum()
    return max(params.min_faces, int(round(area / (np.sqrt(3) / 4 * params.panel_edge_mm ** 2))))


def predicted_print(P: np.ndarray, F: np.ndarray, hinges: Hinges, folds: PrinterFolds) -> tuple[np.ndarray, float]:
    """The pattern folded by the folds the printer makes of ``hinges``' angles (step 3 of the module docstring):
    vertices (n, 3), and how far the tree fold's loops disagreed (model units)."""
    topo = topology(F, len(P))
    key = {tuple(sorted(e)): k for k, e in enumerate(topo.E.tolist())}
    edge_angle = np.zeros(len(topo.E))
    hinge = np.zeros(len(topo.E), dtype=bool)
    for a, b, ang in zip(hinges.v0, hinges.v1, folds.realized(hinges.angle_rad)):
        k = key[tuple(sorted((int(a), int(b))))]
        edge_angle[k] = ang
        hinge[k] = ang != 0.0
    tree = fold_pattern(np.asarray(P)[:, :2], F, edge_angle, topo)
    size = float(np.ptp(np.asarray(P)[:, :2], axis=0).max())
    if tree.closure_error_max <= 1e-9 * size:
        return tree.vertices, tree.closure_error_max
    stiff = (topo.EF[:, 1] >= 0) & ~hinge
    return relax_fold(np.asarray(P)[:, :2], F, edge_angle, topo, tree, iters=60, hinge_weight=0.1,
                      stiff=stiff), tree.closure_error_max


def measure_print(X_design: np.ndarray, X_print: np.ndarray, F: np.ndarray, given: Mesh, tree: ClosestPoint,
                  samples: int) -> dict:
    """The design's folded shape and its predicted print, each against the mesh given (Hausdorff figures)."""
    Xp = rigid_align(X_print, X_design)
    return {"design": hausdorff(X_design, F, given.V, given.F, samples=samples, tree_b=tree).as_dict(),
            "predicted": hausdorff(Xp, F, given.V, given.F, samples=samples, tree_b=tree).as_dict()}


def coarse_mesh(mesh: Mesh, unit_mm: float, printable: PrintableParameters, samples: int,
                given_tree: ClosestPoint | None = None, progress=None) -> Mesh:
    """Step 1's coarse mesh: ``mesh`` simplified to :func:`coarse_face_count` faces (kept when it has fewer)."""
    from design.simplify import simplify

    n_faces = coarse_face_count(mesh, unit_mm, printable)
    if len(mesh.F) <= n_faces:
        return mesh
    coarse, _ = simplify(mesh, n_faces, samples=samples, tree=given_tree)
    if progress:
        progress("printable", None, f"simplified to {len(coarse.F)} faces of about {printable.panel_edge_mm:g} mm")
    return coarse


def design_printable(mesh: Mesh, unit_mm: float, folds: PrinterFolds, params=None,
                     printable: PrintableParameters = PrintableParameters(), cut=None, constraints=None,
                     given: Mesh | None = None, given_tree: ClosestPoint | None = None, progress=None,
                     base=None):
    """A design of ``mesh`` (model units; one is ``unit_mm`` mm) whose every hinge the printer folds.

    Steps 1-3 of the module docstring: ``mesh`` simplified to the coarse face count (kept when it has fewer
    faces), designed exactly, the hinge selection, the predicted print. With ``cut`` (a
    design.kirigami.CutParameters, and ``constraints``) the cut design and the uncut one both go through the
    hinge selection, and the cuts are kept only when their predicted print is nearer the mesh given (cuts picked
    by hand in ``constraints`` are always kept). ``base``, an exact design of the coarse mesh
    (design.optimize.Design), skips step 1 (design.printable_stages hands in each stage's pair). ``given`` is the
    mesh the designer gave (default ``mesh``), which the figures are measured against as well. Each hinge
    selection's time budget (``printable.time_budget_s``) covers both of its passes. Returns a
    design.optimize.Design whose hinges are rigid (angle exactly 0) or fold by alpha_min to alpha_max, with
    ``iterations["printable"]`` saying how it was made and ``figures["predicted"]`` the predicted print's figures
    against the coarse mesh.

    Raises
    ------
    DesignError
        When dead-band hinges are left, or the pattern does not fit the build area.
    """
    from design.optimize import DesignParameters, design_surface

    progress = progress or (lambda *a, **k: None)
    params = params or DesignParameters()
    t0 = time.perf_counter()
    given = given or mesh
    target = ClosestPoint(given.V, given.F) if given_tree is None else given_tree
    bases = [base]
    if base is None:
        coarse = coarse_mesh(mesh, unit_mm, printable, params.hausdorff_samples, given_tree, progress)
        bases = [design_surface(coarse, params, progress=progress)]
        if cut is not None:
            from design.constraints import CutConstraints
            from design.kirigami import design_kirigami

            cons = constraints if constraints is not None else CutConstraints.none(len(coarse.V))
            cutd = design_kirigami(coarse, params, cut, cons, progress=progress, base=bases[0])
            bases = [cutd, bases[0]] if cutd.cuts and not cons.manual_cuts else [cutd]
    t_base = time.perf_counter() - t0
    made, failed = [], []
    for b in bases:
        if len(bases) > 1:
            progress("printable", None, f"the hinge selection {'with' if b.cuts else 'without'} the cuts")
        try:
            d = _select(b, unit_mm, folds, params, printable, target, progress)
        except DesignError as exc:
            failed.append((b, exc))
            continue
        # the predicted print against the mesh given: the cut choice's figure, and the panel search's
        Xp, Fp = d.shapes["predicted"]
        h = hausdorff(Xp, Fp, given.V, given.F, samples=params.hausdorff_samples, tree_b=target)
        info = dict(d.iterations["printable"], predicted_vs_given={"mean": h.mean, "mean_rel": h.mean_rel,
                                                                   "max_rel": h.max_rel})
        made.append(replace(d, iterations=dict(d.iterations, printable=info)))
    if not made:
        raise failed[0][1]
    # the cuts are kept where the print with them is nearer the mesh given (and loses no more panels)
    design = min(made, key=lambda d: (d.iterations["printable"]["panels_vanished"] or 0,
                                      d.iterations["printable"]["predicted_vs_given"]["mean"]))
    info = dict(design.iterations["printable"], base_s=t_base)
    if len(bases) > 1:
        info["cut_choice"] = [
            {"cuts": len(d.cuts), "panels_vanished": d.iterations["printable"]["panels_vanished"],
             "predicted_mean_rel": d.iterations["printable"]["predicted_vs_given"]["mean_rel"],
             "predicted_max_rel": d.iterations["printable"]["predicted_vs_given"]["max_rel"]} for d in made] + [
            {"cuts": len(b.cuts), "outcome": str(exc)} for b, exc in failed]
    return replace(design, iterations=dict(design.iterations, printable=info),
                   timings=dict(design.timings, printable_s=time.perf_counter() - t0))


def _select(base, unit_mm: float, folds: PrinterFolds, params, printable: PrintableParameters,
            target: ClosestPoint, progress):
    """Steps 2 and 3 of the module docstring on ``base``, an exact design of the coarse mesh: the printable
    design (design.optimize.Design), its predicted print among its shapes."""
    from design.hinge_selection import select_hinges
    from design.pair_metrics import pair_metrics

    coarse = base.input
    tree = ClosestPoint(coarse.V, coarse.F)
    sel, failure = None, None
    # the faces held to their areas in every solve first (no sliver for the gaps to consume); where that
    # selection fails or leaves panels vanished, once more with the faces free, and the better kept
    budget = printable.time_budget_s
    t_sel = time.perf_counter()
    for keep in dict.fromkeys((printable.keep_area, None)):
        # the first pass gets a third of the time budget (where the areas cannot be held, it fails early), the
        # second what is left of it
        if budget is None:
            share = None
        elif keep is not None:
            share = budget / 3
        else:
            share = max(budget / 3, budget - (time.perf_counter() - t_sel))
        try:
            trial = select_hinges(base.P, base.X, base.F, folds, target,
                                  replace(printable, keep_area=keep, time_budget_s=share),
                                  progress=progress, unit_mm=unit_mm)
        except DesignError as exc:
            failure = failure or exc
            continue
        if sel is None or (trial.panels_vanished or 0) < (sel.panels_vanished or 0):
            sel = trial
        if not sel.panels_vanished:
            break
    if sel is None:
        raise failure
    hinges = sel.hinges()
    _check_fits(sel.P, unit_mm, folds)
    Xp, closure = predicted_print(sel.P, sel.F, hinges, folds)
    Xp = rigid_align(Xp, sel.X)
    final = pair_metrics(sel.P, sel.X, sel.F, coarse, base.vertex_source, tree, params.hausdorff_samples)
    predicted = pair_metrics(sel.P, Xp, sel.F, coarse, base.vertex_source, tree, params.hausdorff_samples,
                             overlaps=False)
    a = np.abs(hinges.angle_rad)
    free = a > 0
    info = {"folds": folds.as_dict(), "parameters": printable.as_dict(), "coarse_faces": int(len(coarse.F)),
            "rigid_hinges": int((~free).sum()), "folding_hinges": int(free.sum()),
            "fold_min_rad": float(a[free].min()) if free.any() else 0.0, "fold_max_rad": float(a.max(initial=0.0)),
            "stop": sel.stop, "rounds": sel.rounds, "panels_vanished": sel.panels_vanished,
            "selection_s": time.perf_counter() - t_sel, "predicted_closure_error_max": closure,
            "base_metrics": base.figures["final"].as_dict()}
    figures = dict(base.figures, final=final, predicted=predicted)
    return replace(base, input=coarse, P=sel.P, X=sel.X, F=sel.F, hinges=hinges, figures=figures,
                   iterations=dict(base.iterations, printable=info),
                   shapes=dict(base.shapes, predicted=(Xp, sel.F)))


def _check_fits(P: np.ndarray, unit_mm: float, folds: PrinterFolds) -> None:
    """The pattern (model units) fits the build area, turned as it fits best (its box or the box turned 90
    degrees; fab.placement turns it finely)."""
    size = np.sort(np.ptp(np.asarray(P)[:, :2], axis=0) * unit_mm)[::-1]
    area = np.sort(np.asarray(folds.build_area_mm, dtype=float))[::-1]
    if np.any(size > area):
        raise DesignError(f"the pattern is {size[0]:.1f} x {size[1]:.1f} mm, larger than the build area "
                          f"{area[0]:g} x {area[1]:g} mm; give a smaller --size-mm or --unit-mm")
