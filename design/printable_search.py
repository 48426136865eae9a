"""The panel-size search of ``fab design --printer --panel-mm auto``: design.printable at several sizes, side by side.

The hinges' gaps are absolute lengths, and so are the panels that carry them: no one panel size suits every
mesh. :func:`design_printable_search` designs each size with design.printable.design_printable, in forked worker
processes (one per core), and keeps the design whose predicted print is nearest the mesh given.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, replace

from design.background import can_fork
from design.closest_point import ClosestPoint
from design.errors import DesignError
from design.mesh import Mesh
from design.printable import PrinterFolds, PrintableParameters, coarse_face_count, design_printable

# the panel sizes ``fab design --printer --panel-mm auto`` tries (mm): the hinges' gaps are absolute lengths
# (0.25 mm at 31 deg to 6.5 mm at 150 deg with the paper's fit), and so are the panels that carry them; on the
# five benchmark meshes at a 95 mm diagonal the best lies between 9 and 14 mm, and the print is not monotone in
# the size (uncut face_mask_mediapipe, 2026-12-21: 11 mm 1.42 %, 12 mm 1.65 %, 13 mm 1.82 %, 14 mm 1.80 %;
# 13 mm was nowhere the best: benchmarks/results_printable.md)
AUTO_PANEL_MM = (9.0, 10.0, 11.0, 12.0, 14.0)


def design_printable_search(mesh: Mesh, unit_mm: float, folds: PrinterFolds, sizes_mm, params=None,
                            printable: PrintableParameters = PrintableParameters(), cut=None, constraints=None,
                            given: Mesh | None = None, given_tree: ClosestPoint | None = None, progress=None,
                            time_budget_s: float | None = 30.0, workers: int | None = None):
    """:func:`design_printable` at each panel size of ``sizes_mm``; the design kept is the one whose predicted
    print is nearest the mesh given (mean Hausdorff distance), among those that lose the fewest panels. Each
    size's hinge selection gets ``time_budget_s`` (the sizes that succeed took 2-25 s on the benchmark meshes,
    2026-12-21; the ones that stop with dead-band hinges spend it all). ``iterations["printable"]["panel_search"]`` lists every size
    tried and what came of it.

    The sizes are designed side by side in ``workers`` forked processes (default: one per core, two here; each
    size's design is serial there), the smallest panels (the most faces, the longest) first; where fork is
    unavailable or ``FAB_SERIAL`` is set, one after the other here.

    Raises
    ------
    DesignError
        When no size gives a printable design (the message gives each size's reason).
    """
    progress = progress or (lambda *a, **k: None)
    given = given or mesh
    tree = given_tree or ClosestPoint(given.V, given.F)
    job = _SizeJob(mesh, unit_mm, folds, params, printable, cut, constraints, given, tree, time_budget_s)
    sizes = list(dict.fromkeys(float(s) for s in sizes_mm))
    tried: dict[float, dict] = {}
    coarse_of: dict[int, float] = {}
    todo = []
    for size in sizes:
        # sizes that give the same coarse mesh (a mesh with fewer faces is kept as it is) give the same design
        n = min(len(mesh.F), coarse_face_count(mesh, unit_mm, replace(printable, panel_edge_mm=size)))
        if n in coarse_of:
            tried[size] = {"panel_edge_mm": size, "outcome": f"the coarse mesh of {coarse_of[n]:g} mm"}
            continue
        coarse_of[n] = size
        todo.append(size)
    designs: dict[float, object] = {}

    def take(size, outcome):
        design, row = outcome
        tried[size] = row
        if design is not None:
            designs[size] = design
            vanished = row["panels_vanished"]
            progress("printable", None, f"{size:g} mm panels: the print {100 * row['predicted_mean_rel']:.2f} % "
                                        f"from the mesh given" + (f", {vanished} panels vanish" if vanished else ""))
        else:
            progress("printable", None, f"{size:g} mm panels: {row['outcome']}")

    n_workers = min(len(todo), workers or _cores())
    order = sorted(todo)  # the smallest panels take longest: started first, the others fill in beside them
    if n_workers > 1 and can_fork():
        import multiprocessing

        progress("printable", None, f"panel sizes {', '.join(f'{s:g}' for s in order)} mm, {n_workers} at a time")
        global _JOB
        _JOB = job
        try:
            with multiprocessing.get_context("fork").Pool(n_workers, initializer=_serial_worker) as pool:
                for size, outcome in pool.imap_unordered(_design_size, order, chunksize=1):
                    take(size, outcome)
        finally:
            _JOB = None
    else:
        for size in order:
            progress("printable", None, f"panels of about {size:g} mm")
            take(size, job.run(size, progress))
    tried_rows = [tried[s] for s in sizes]
    if not designs:
        raise DesignError("no panel size gave a printable design: " + "; ".join(
            f"{t['panel_edge_mm']:g} mm: {t['outcome']}" for t in tried_rows))
    # the fewest panels lost, then the nearest print; a tie goes to the size given first
    size = min(designs, key=lambda s: (tried[s]["panels_vanished"], tried[s]["predicted_mean"], sizes.index(s)))
    best = designs[size]
    info = dict(best.iterations["printable"], panel_search=[{k: v for k, v in t.items() if k != "predicted_mean"}
                                                            for t in tried_rows])
    return replace(best, iterations=dict(best.iterations, printable=info))


@dataclass(frozen=True)
class _SizeJob:
    """One panel size of :func:`design_printable_search`: its design and its predicted print's figures against
    the mesh given."""

    mesh: Mesh
    unit_mm: float
    folds: PrinterFolds
    params: object
    printable: PrintableParameters
    cut: object
    constraints: object
    given: Mesh
    tree: ClosestPoint
    time_budget_s: float | None

    def run(self, size: float, progress=None) -> tuple[object, dict]:
        """(design, its row of the search) or (None, the row saying why it failed)."""
        try:
            d = design_printable(self.mesh, self.unit_mm, self.folds, self.params,
                                 replace(self.printable, panel_edge_mm=size, time_budget_s=self.time_budget_s),
                                 cut=self.cut, constraints=self.constraints, given=self.given,
                                 given_tree=self.tree, progress=progress)
        except DesignError as exc:
            return None, {"panel_edge_mm": size, "outcome": str(exc)}
        info = d.iterations["printable"]
        h = info["predicted_vs_given"]
        return d, {"panel_edge_mm": size, "outcome": "printable", "panels_vanished": int(info["panels_vanished"] or 0),
                   "predicted_mean_rel": h["mean_rel"], "predicted_max_rel": h["max_rel"], "predicted_mean": h["mean"],
                   "seconds": d.timings.get("printable_s")}


_JOB: _SizeJob | None = None  # the search's job, inherited by its forked workers


def _design_size(size: float) -> tuple[float, tuple]:  # pragma: no cover - runs in a forked worker
    return size, _JOB.run(size)


def _serial_worker() -> None:  # pragma: no cover - runs in a forked worker
    # a pool's worker may not fork children of its own (design.background runs M(1) in the caller then), and
    # the other cores are the other workers'
    os.environ["FAB_SERIAL"] = "1"


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1
