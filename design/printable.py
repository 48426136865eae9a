"""Design for the printer: every hinge rigid or folding by an angle the calibrated law reaches.

A printed hinge folds by 0 (no gap: the two faces are one flat panel) or by an angle in [alpha_min, alpha_max];
between the two lies a dead band that no width reaches (../shared/docs/printable-design.md). The solver's exact
designs spread the surface's curvature over many small folds, most of them in the band, so a printable design
is made in three steps:

1. a coarse mesh: the surface simplified (design.simplify) to triangles of about ``panel_edge_mm`` (panels must
   carry their hinges; the paper printed models of tens to hundreds of triangles), designed exactly as any other
   (design.optimize, or design.kirigami with cuts);
2. hinge selection, an outer loop on design.rounds' engine: each round makes the weakest dead-band hinges rigid
   (the smallest folds first, a fraction ``batch_fraction`` of them) and re-solves the pair exactly with those
   faces coplanar, pulled toward the surface (design.panel_fold). A round whose solve is not exact is retried
   with the first half of its hinges; a single hinge that cannot be made rigid is banned. When no dead-band
   hinge is left, the last solve also holds every fold at least ``alpha_min`` (design.panel_fold's band rows);
3. the predicted print: the pattern folded by the angles the printer really makes (each fold's nearest
   whole-pixel width, the calibration's quantized angles) and measured against the surface, as ``fab plan``
   will (design.refold).

The printer's side comes in as :class:`PrinterFolds` (fab builds it from the printer profile and the
calibration's reachable set; design imports neither). Lengths there are in millimetres; the mesh's model unit is
``unit_mm`` millimetres.
"""

from __future__ import annotations

import logging
import time
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from design.closest_point import ClosestPoint
from design.errors import DesignError
from design.fold_angles import Hinges, fold_angles
from design.hausdorff import hausdorff
from design.mesh import Mesh
from design.panel_fold import HingeFrame, panel_fold
from design.refold import fold_pattern, relax_fold
from design.rounds import Decision, Reject, RoundOutcome, StopRules, run_rounds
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

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class SelectionState:
    """A printable design in progress: an exact pair and its rigid hinges (over ``frame``'s hinges)."""

    P: np.ndarray
    X: np.ndarray
    rigid: np.ndarray


@dataclass(frozen=True)
class RigidProposal:
    """Hinges to change in one round (indices into the frame's hinges, smallest fold first): made rigid, or
    (``push``) held at alpha_min or more."""

    hinges: tuple[int, ...]
    push: bool = False
    absorbed: bool = False    # a refused single hinge with the dead-band hinges beside it


class HingeSelection:
    """The hinge-selection loop as a client of design.rounds (module docstring, step 2)."""

    def __init__(self, F: np.ndarray, frame: HingeFrame, folds: PrinterFolds, target: ClosestPoint,
                 params: PrintableParameters, progress=None):
        self.F = F
        self.frame = frame
        self.folds = folds
        self.target = target
        self.params = params
        self.progress = progress or (lambda *a, **k: None)
        self.rounds: list[dict] = []
        self.banned: set[int] = set()       # hinges that could not be made rigid
        self.unpushable: set[int] = set()   # ... nor held at alpha_min
        self._left: list[int] = []          # hinges left to fix at each proposal (the stall rule)

    def band(self, state: SelectionState) -> np.ndarray:
        """(h,) the free hinges folding by less than alpha_min (the dead band)."""
        th = np.abs(self.frame.angles(state.X))
        return ~state.rigid & (th < self.folds.alpha_min_rad * (1 - 1e-6))

    def over(self, state: SelectionState) -> np.ndarray:
        """(h,) the free hinges folding by more than alpha_max."""
        th = np.abs(self.frame.angles(state.X))
        return ~state.rigid & (th > self.folds.alpha_max_rad * (1 + 1e-6))

    def target_met(self, state: SelectionState) -> bool:
        return not (self.band(state).any() or self.over(state).any())

    def propose(self, state: SelectionState) -> RigidProposal | None:
        th = np.abs(self.frame.angles(state.X))
        band = self.band(state)
        self._left.append(int(band.sum() + self.over(state).sum()))
        n = self.params.stall_rounds
        if len(self._left) > n and self._left[-1] >= self._left[-1 - n]:
            return None   # no progress over the last rounds: the last resorts of select_hinges take over
        k = max(1, int(self.params.batch_fraction * band.sum()))
        cand = np.array([h for h in np.flatnonzero(band) if h not in self.banned], dtype=np.int64)
        if len(cand):
            cand = cand[np.argsort(th[cand], kind="stable")]
            return RigidProposal(tuple(int(h) for h in cand[:k]))
        # every dead-band hinge left was refused as rigid: hold the largest ones at alpha_min instead (and the
        # folds beyond alpha_max at alpha_max)
        out = band | self.over(state)
        cand = np.array([h for h in np.flatnonzero(out) if h not in self.unpushable], dtype=np.int64)
        if not len(cand):
            return None
        cand = cand[np.argsort(-np.where(th[cand] > self.folds.alpha_max_rad, 10.0, th[cand]), kind="stable")]
        return RigidProposal(tuple(int(h) for h in cand[:max(1, int(self.params.batch_fraction * out.sum()))]),
                             push=True)

    def absorb(self, state: SelectionState, h: int) -> tuple[int, ...]:
        """h with the dead-band hinges that share a vertex with it, smallest fold first (a vertex left with
        three free hinges cannot fold: a developable degree-3 vertex is flat)."""
        fr = self.frame
        ends = {int(fr.a[h]), int(fr.b[h])}
        band = self.band(state)
        th = np.abs(fr.angles(state.X))
        near = [int(k) for k in np.flatnonzero(band) if k != h and ({int(fr.a[k]), int(fr.b[k])} & ends)]
        return (h,) + tuple(sorted(near, key=lambda k: th[k]))

    def attempt(self, state: SelectionState, proposal: RigidProposal) -> RoundOutcome[SelectionState]:
        rigid = state.rigid.copy()
        th = np.abs(self.frame.angles(state.X))
        push = np.zeros(len(rigid), dtype=bool)
        if proposal.push:
            push[list(proposal.hinges)] = True
            push |= ~rigid & (th >= self.folds.alpha_min_rad)     # and keep the reachable ones there
        else:
            rigid[list(proposal.hinges)] = True
            if not (~rigid & (th < self.folds.alpha_min_rad)).any():
                push = ~rigid
        r = panel_fold(state.X, state.P, self.F, rigid, self.folds.alpha_min_rad, self.folds.alpha_max_rad,
                       target=self.target, w_pull=self.params.pull, w_band=1.0,
                       iterations=self.params.solve_iterations, exact_iterations=self.params.exact_iterations,
                       frame=self.frame, push=push, zero_ok=False)
        trial = SelectionState(P=r.P, X=r.X, rigid=rigid)
        thn = np.abs(self.frame.angles(r.X))
        exact = r.max_rel_error <= 1e-8 and r.rigid_angle_max <= 1e-6
        lo, hi = self.folds.alpha_min_rad * (1 - 1e-6), self.folds.alpha_max_rad * (1 + 1e-6)
        if proposal.push:
            sel = thn[list(proposal.hinges)]
            exact = exact and bool(((sel >= lo) & (sel <= hi)).all())
        if push.any() and not proposal.push:   # the last rigid round: every free hinge within the range
            exact = exact and bool(((thn[~rigid] >= lo) & (thn[~rigid] <= hi)).all())
        reasons = () if exact else (Reject.NOT_ISOMETRIC,)
        why = "" if exact else (f"not exact: edge error {r.max_rel_error:.1e}, rigid hinges folded up to "
                                f"{np.degrees(r.rigid_angle_max):.2g} deg")
        self.rounds.append({"hinges": len(proposal.hinges), "kept": exact, "why": why,
                            "rigid": int(rigid.sum()), "iterations": r.iterations})
        self.progress("printable", None, f"{int(rigid.sum())} hinges rigid, "
                                         f"{int(self.band(trial).sum()) if exact else '?'} in the dead band"
                                         + ("" if exact else f" (round of {len(proposal.hinges)} undone)"))
        return RoundOutcome(trial=trial, reasons=reasons, why=why, exact=exact,
                            blamed=tuple(range(len(proposal.hinges))))

    def decide(self, state: SelectionState, tries) -> Decision[str]:
        """Halve a refused proposal; a single hinge refused as rigid is tried once with the dead-band hinges
        beside it (``absorb``), then banned; a single hinge that cannot be held out of the band is banned."""
        proposal, _ = tries[-1]
        if proposal.absorbed:
            return Decision(ban=(0,))
        if len(proposal.hinges) > 1:
            return Decision(retry="half")
        return Decision(ban=(0,)) if proposal.push else Decision(retry="absorb")

    def follow(self, state: SelectionState, tries, decision: Decision[str]) -> RigidProposal | None:
        proposal, _ = tries[-1]
        if decision.ban:
            (self.unpushable if proposal.push else self.banned).add(proposal.hinges[0])
            return None
        if decision.retry == "half":
            return replace(proposal, hinges=proposal.hinges[:max(1, len(proposal.hinges) // 2)])
        if decision.retry == "absorb":
            group = self.absorb(state, proposal.hinges[0])
            if len(group) > 1:
                return RigidProposal(group, absorbed=True)
            self.banned.add(proposal.hinges[0])
        return None


def coarse_face_count(mesh: Mesh, unit_mm: float, params: PrintableParameters) -> int:
    """Faces of about ``panel_edge_mm`` (equilateral) over the mesh's area, at least ``min_faces``."""
    T = mesh.V[mesh.F] * unit_mm
    area = 0.5 * np.linalg.norm(np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]), axis=1).sum()
    return max(params.min_faces, int(round(area / (np.sqrt(3) / 4 * params.panel_edge_mm ** 2))))


@dataclass(frozen=True)
class PrintableResult:
    """A printable pair: pattern P, folded X, faces F, the rigid hinges, and what the loop did."""

    P: np.ndarray
    X: np.ndarray
    F: np.ndarray
    frame: HingeFrame
    rigid: np.ndarray
    stop: str
    rounds: list
    elapsed_s: float

    def hinges(self) -> Hinges:
        """Every interior edge as a hinge, rigid ones at exactly 0 (they print without a gap)."""
        h = fold_angles(self.X, self.F)
        edge_of = topology(self.F, len(self.P)).E
        key = {tuple(sorted(e)): k for k, e in enumerate(edge_of[self.frame.edge].tolist())}
        rows = np.array([key[tuple(sorted((int(a), int(b))))] for a, b in zip(h.v0, h.v1)], dtype=np.int64)
        angle = np.where(self.rigid[rows], 0.0, h.angle_rad)
        return replace(h, angle_rad=angle)


def select_hinges(P: np.ndarray, X: np.ndarray, F: np.ndarray, folds: PrinterFolds, target: ClosestPoint,
                  params: PrintableParameters = PrintableParameters(), progress=None) -> PrintableResult:
    """Step 2 of the module docstring on an exact pair (P, X, F).

    Raises
    ------
    DesignError
        When the loop ends with dead-band hinges it could neither make rigid nor push out of the band.
    """
    t0 = time.perf_counter()
    F = np.asarray(F, dtype=np.int64)
    frame = HingeFrame.of(F, topology(F, len(P)))
    client = HingeSelection(F, frame, folds, target, params, progress)
    start = SelectionState(P=np.asarray(P, float)[:, :2].copy(), X=np.asarray(X, float).copy(),
                           rigid=np.zeros(len(frame.edge), dtype=bool))
    rules = StopRules(max_rounds=10 * len(frame.edge) + 10, max_failures=params.max_failures,
                      time_budget_s=params.time_budget_s)
    res = run_rounds(start, client, rules)
    state = res.state
    band = client.band(state) | client.over(state)
    if band.any():
        # the last resorts: every remaining dead-band hinge rigid at once; then every free hinge held at
        # alpha_min or more
        rigid = state.rigid | client.band(state)
        r = panel_fold(state.X, state.P, F, rigid, folds.alpha_min_rad, folds.alpha_max_rad, target=target,
                       w_pull=params.pull, w_band=1.0, iterations=params.solve_iterations,
                       exact_iterations=params.exact_iterations, frame=frame, push=~rigid, zero_ok=False)
        if r.converged:
            state = SelectionState(P=r.P, X=r.X, rigid=rigid)
            band = client.band(state) | client.over(state)
    if band.any():
        r = panel_fold(state.X, state.P, F, state.rigid, folds.alpha_min_rad, folds.alpha_max_rad, target=target,
                       w_pull=params.pull, w_band=1.0, iterations=params.solve_iterations,
                       exact_iterations=params.exact_iterations, frame=frame)
        if r.converged:
            state = replace(state, P=r.P, X=r.X)
            band = client.band(state) | client.over(state)
    if band.any():
        th = np.degrees(np.abs(frame.angles(state.X))[band])
        raise DesignError(f"{int(band.sum())} hinge(s) stay outside the printer's folds "
                          f"({th.min():.1f}-{th.max():.1f} deg, printable 0 or "
                          f"{np.degrees(folds.alpha_min_rad):.1f}-{np.degrees(folds.alpha_max_rad):.1f} deg) after "
                          f"{res.tally.kept} rounds ({res.stop.value}); try a larger panel size or cuts")
    return PrintableResult(P=state.P, X=state.X, F=F, frame=frame, rigid=state.rigid, stop=res.stop.value,
                           rounds=client.rounds, elapsed_s=time.perf_counter() - t0)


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


def align_to(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """A moved by the rotation and translation that fit it best onto B (Kabsch, corresponding rows)."""
    ca, cb = A.mean(0), B.mean(0)
    U, _, Vt = np.linalg.svd((A - ca).T @ (B - cb))
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    return (A - ca) @ (U @ D @ Vt) + cb


def measure_print(X_design: np.ndarray, X_print: np.ndarray, F: np.ndarray, given: Mesh, tree: ClosestPoint,
                  samples: int) -> dict:
    """The design's folded shape and its predicted print, each against the mesh given (Hausdorff figures)."""
    Xp = align_to(X_print, X_design)
    return {"design": hausdorff(X_design, F, given.V, given.F, samples=samples, tree_b=tree).as_dict(),
            "predicted": hausdorff(Xp, F, given.V, given.F, samples=samples, tree_b=tree).as_dict()}


def design_printable(mesh: Mesh, unit_mm: float, folds: PrinterFolds, params=None,
                     printable: PrintableParameters = PrintableParameters(), cut=None, constraints=None,
                     given: Mesh | None = None, given_tree: ClosestPoint | None = None, progress=None):
    """A design of ``mesh`` (model units; one is ``unit_mm`` mm) whose every hinge the printer folds.

    Steps 1-3 of the module docstring: ``mesh`` simplified to the coarse face count (kept when it has fewer
    faces), designed exactly (with ``cut``, a design.kirigami.CutParameters, and ``constraints``: cuts), the hinge
    selection, the predicted print. ``given`` is the mesh the designer gave (default ``mesh``), which the figures
    are measured against as well. Returns a design.optimize.Design whose hinges are rigid (angle exactly 0) or
    fold by alpha_min to alpha_max, with ``iterations["printable"]`` saying how it was made and
    ``figures["predicted"]`` the predicted print's figures against ``mesh``.

    Raises
    ------
    DesignError
        When dead-band hinges are left, or the pattern does not fit the build area.
    """
    from design.optimize import DesignParameters, design_surface
    from design.pair_metrics import pair_metrics
    from design.simplify import simplify

    progress = progress or (lambda *a, **k: None)
    params = params or DesignParameters()
    t0 = time.perf_counter()
    given = given or mesh
    n_faces = coarse_face_count(mesh, unit_mm, printable)
    coarse = mesh
    if len(mesh.F) > n_faces:
        coarse, _ = simplify(mesh, n_faces, samples=params.hausdorff_samples, tree=given_tree)
        progress("printable", None, f"simplified to {len(coarse.F)} faces of about {printable.panel_edge_mm:g} mm")
    if cut is not None:
        from design.constraints import CutConstraints
        from design.kirigami import design_kirigami

        cons = constraints if constraints is not None else CutConstraints.none(len(coarse.V))
        base = design_kirigami(coarse, params, cut, cons, progress=progress)
    else:
        base = design_surface(coarse, params, progress=progress)
    t_base = time.perf_counter() - t0
    tree = ClosestPoint(coarse.V, coarse.F)
    sel = select_hinges(base.P, base.X, base.F, folds, ClosestPoint(given.V, given.F) if given_tree is None
                        else given_tree, printable, progress=progress)
    hinges = sel.hinges()
    _check_fits(sel.P, unit_mm, folds)
    Xp, closure = predicted_print(sel.P, sel.F, hinges, folds)
    Xp = align_to(Xp, sel.X)
    final = pair_metrics(sel.P, sel.X, sel.F, coarse, base.vertex_source, tree, params.hausdorff_samples)
    predicted = pair_metrics(sel.P, Xp, sel.F, coarse, base.vertex_source, tree, params.hausdorff_samples,
                             overlaps=False)
    a = np.abs(hinges.angle_rad)
    free = a > 0
    info = {"folds": folds.as_dict(), "parameters": printable.as_dict(), "coarse_faces": int(len(coarse.F)),
            "rigid_hinges": int((~free).sum()), "folding_hinges": int(free.sum()),
            "fold_min_rad": float(a[free].min()) if free.any() else 0.0, "fold_max_rad": float(a.max(initial=0.0)),
            "stop": sel.stop, "rounds": sel.rounds, "selection_s": sel.elapsed_s, "base_s": t_base,
            "predicted_closure_error_max": closure,
            "base_metrics": base.figures["final"].as_dict()}
    figures = dict(base.figures, final=final, predicted=predicted)
    design = replace(base, input=coarse, P=sel.P, X=sel.X, F=sel.F, hinges=hinges, figures=figures,
                     iterations=dict(base.iterations, printable=info),
                     timings=dict(base.timings, printable_s=time.perf_counter() - t0),
                     shapes=dict(base.shapes, predicted=(Xp, sel.F)))
    return design


def _check_fits(P: np.ndarray, unit_mm: float, folds: PrinterFolds) -> None:
    """The pattern (model units) fits the build area, turned as it fits best (its box or the box turned 90
    degrees; fab.placement turns it finely)."""
    size = np.sort(np.ptp(np.asarray(P)[:, :2], axis=0) * unit_mm)[::-1]
    area = np.sort(np.asarray(folds.build_area_mm, dtype=float))[::-1]
    if np.any(size > area):
        raise DesignError(f"the pattern is {size[0]:.1f} x {size[1]:.1f} mm, larger than the build area "
                          f"{area[0]:g} x {area[1]:g} mm; give a smaller --size-mm or --unit-mm")
