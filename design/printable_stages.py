"""The paper's four stages (its Table 2) at printable scale: what shape optimization and each kind of cut earn in
the part the printer makes.

The paper reports a design after four stages: before optimization (M(1): the LSCM start folded and made exact),
after shape optimization, with interior cuts (routine A), and with interior and boundary cuts (hybrid). For a
printable design each stage's exact pair of the coarse mesh goes through the same hinge selection
(design.printable.design_printable with that pair as its base) at the same panel size, and both its printable
design and its predicted print are measured against the mesh given. A stage earns its place when its print is
nearer the mesh than the stage before.

A stage that changes nothing (its cut routine kept no cut, or the optimum was not better than M(1) and
design.optimize kept M(1)) is not designed again: its row says which earlier stage it repeats.
"""

from __future__ import annotations

import time
from dataclasses import replace

from design.closest_point import ClosestPoint
from design.errors import DesignError
from design.fold_angles import fold_angles
from design.hausdorff import hausdorff
from design.mesh import Mesh
from design.printable import PrinterFolds, PrintableParameters, coarse_mesh, design_printable

M1, OPTIMIZED, INTERIOR, HYBRID = ("before optimization (M1)", "shape optimization", "interior cuts",
                                   "interior and boundary cuts")
STAGES = (M1, OPTIMIZED, INTERIOR, HYBRID)


def printable_stages(mesh: Mesh, unit_mm: float, folds: PrinterFolds, params, printable: PrintableParameters,
                     cut, constraints=None, given: Mesh | None = None, given_tree: ClosestPoint | None = None,
                     kept=None, progress=None) -> list[dict]:
    """The four stages of the module docstring for ``mesh`` (model units of ``unit_mm`` mm) at
    ``printable.panel_edge_mm``.

    Parameters
    ----------
    params : design.optimize.DesignParameters of every stage.
    cut : design.kirigami.CutParameters of the two cut stages (their ``mode`` is set here).
    kept : (stage name, design) already made by design_printable with these settings (the design ``fab design``
        keeps): that stage's printable design is taken from it, not made again (a cut stage's design without
        cuts stands for shape optimization: design_printable kept the uncut design).

    Returns
    -------
    One dict per stage: ``name``; ``cuts``; ``exact``, the stage's exact pair against the mesh given (mean and
    max, relative to its diagonal); ``outcome`` ("printable" or why the hinge selection failed), and when
    printable ``printable`` and ``predicted`` (figures as ``exact``), ``folding_hinges``, ``rigid_hinges``,
    ``panels_vanished`` and ``seconds``; ``same_as``, the stage whose pair it repeats.
    """
    from design.constraints import CutConstraints
    from design.kirigami import design_kirigami
    from design.optimize import design_surface

    progress = progress or (lambda *a, **k: None)
    given = given or mesh
    tree = given_tree or ClosestPoint(given.V, given.F)
    samples = params.hausdorff_samples

    def against_given(X, F) -> dict:
        h = hausdorff(X, F, given.V, given.F, samples=samples, tree_b=tree)
        return {"mean_rel": h.mean_rel, "max_rel": h.max_rel}

    coarse = coarse_mesh(mesh, unit_mm, printable, samples, tree)
    progress("stages", None, f"{M1} and {OPTIMIZED}: {len(coarse.F)} faces")
    uncut = design_surface(coarse, params)
    P1, _ = uncut.patterns["M1"]
    X1, _ = uncut.shapes["M1"]
    m1 = replace(uncut, P=P1, X=X1, hinges=fold_angles(X1, uncut.F),
                 figures=dict(uncut.figures, final=uncut.figures["M1"]))
    bases = {M1: m1, OPTIMIZED: uncut}
    same = {OPTIMIZED: M1} if uncut.iterations.get("final_from") == "one step" else {}
    cons = constraints if constraints is not None else CutConstraints.none(len(coarse.V))
    for name, mode in ((INTERIOR, "interior"), (HYBRID, "hybrid")):
        progress("stages", None, f"{name}: the cut loop")
        bases[name] = design_kirigami(coarse, params, replace(cut, mode=mode), cons, base=uncut)
    if not bases[INTERIOR].cuts:
        same[INTERIOR] = same.get(OPTIMIZED, OPTIMIZED)
    if bases[HYBRID].cuts == bases[INTERIOR].cuts:  # routine B kept no cut
        same[HYBRID] = same.get(INTERIOR, INTERIOR)
    kept_name, kept_design = kept if kept is not None else (None, None)
    if kept_design is not None and not kept_design.cuts and kept_name in (INTERIOR, HYBRID):
        kept_name = OPTIMIZED  # design_printable kept the uncut design: the cuts did not bring the print nearer
    kept_name = same.get(kept_name, kept_name)  # the kept design stands for the stage it repeats
    rows: dict[str, dict] = {}
    for name in STAGES:
        base = bases[name]
        row = {"name": name, "cuts": len(base.cuts), "exact": against_given(base.X, base.F)}
        if name in same:
            rows[name] = dict(rows[same[name]], name=name, cuts=row["cuts"], same_as=same[name])
            continue
        t = time.perf_counter()
        if name == kept_name:
            d = kept_design
        else:
            progress("stages", None, f"{name}: the hinge selection")
            try:
                d = design_printable(mesh, unit_mm, folds, params, printable, given=given, given_tree=tree,
                                     base=base)
            except DesignError as exc:
                rows[name] = dict(row, outcome=str(exc))
                continue
        info = d.iterations["printable"]
        pred = info["predicted_vs_given"]
        rows[name] = dict(row, outcome="printable", printable=against_given(d.X, d.F),
                          predicted={"mean_rel": pred["mean_rel"], "max_rel": pred["max_rel"]},
                          folding_hinges=info["folding_hinges"],
                          rigid_hinges=info["rigid_hinges"], panels_vanished=info.get("panels_vanished"),
                          seconds=d.timings.get("printable_s", time.perf_counter() - t))
    return [rows[name] for name in STAGES]
