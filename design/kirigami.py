"""The outer loop of cut insertion (paper sections 4 and 4.3): cut while the largest vertex error exceeds epsilon.

Routine A cuts interior slits at hyperbolic regions only; routine B cuts the region farthest from flattenable, a
boundary cut where it is elliptic, an interior cut where it is hyperbolic; ``xi`` leaves nearly flattenable regions
alone. ``--cuts hybrid`` runs A, then B (the paper's four stages: M(1), shape optimization, interior cuts, both);
``interior`` runs A only; ``boundary`` (the prior practice, the benchmark's baseline) runs B with boundary cuts
only. When B has cut, hybrid runs A once more (``slits_after_b``): with the elliptic regions relieved by
boundary cuts, slits that overlapped at first can fit.

Cost. Every cut means a new exact design, and the exactification is the expensive part, so:

- each round cuts several regions at once, at well-separated vertices (at least ``separation_rel`` apart), so the
  cuts do not interact and a mesh needs a few rounds, not one round per cut;
- a round warm-starts from the previous exact pair (positions copied onto the duplicated vertices): a short
  flattening of the input geometry with the new cuts, a short inner loop (``round_inner_iterations``), then the
  exactification with fewer local/global iterations per continuation step;
- measuring inside the loop uses fewer Hausdorff samples; the final design is measured in full;
- a round's finisher stops once the largest edge mismatch is below ``round_isometry_tol`` (5e-4, half the
  accepted 1e-3); the design that is kept is polished once at the end with the full tolerance.

Boundary cuts run to the input's own boundary, through vertices clear (``clearance_rel``) of every earlier cut:
one that ends on an earlier cut's side or at its mouth, or runs beside it, leaves slivers where the two meet, and
those overlap. On the face the last rounds of B were undone for overlaps of 2 to 63 face pairs; in the one looked
into, the overlapping faces met at a vertex 0.004 diagonals from an earlier cut's mouth, where the new cut ended.
With the rule, the boundary-only baseline on the face went from 0.327 % (1.27 diagonals of cut) to 0.294 % (1.69).

The designer may give a budget for the total cut length (``max_cut_length``, ``fab design --max-cut-length``):
a cut that would take the total past it is not tried; the benchmark compares the modes at equal length that
way (``boundary@hybrid``, ``hybrid@boundary``).

Slits closed in the pattern. Around a hyperbolic vertex there is more than 2 pi of angle, so a slit through it,
laid flat, has sides that cross over each other: the weak-form pattern opens the slit into a lens that its two
sides both cover (on the face, every round of slits overlapped in 2,000-3,500 face pairs). Closed in the pattern
instead, the slit opens in the fold: the gap adds to the length of every circle around the vertex, which is what
a hyperbolic surface has more of (kirigami's way with saddles). Its two sides are then one set of pattern
vertices (design.flatten's ``glue``): the flattening, the angle-sum projection (the corners of both sides close up
to 2 pi, and each glued edge keeps one length) and the joint finisher all work on the pattern's own vertices,
and pattern.obj gives both sides the same positions. With ``glue_slits`` a round undone for its weak pattern's
overlap is tried again at once with its slits closed; the cut records of those say ``closed_in_pattern``. A slit
is tried open first: where its sides do not cross, an open slit relieves more (on the saddle, glued slits
everywhere ended at 0.40 % with 5.9 diagonals, open ones at 0.29 % with 4.6).

It is off by default, for what it measured (benchmarks/results_cuts.md, session 9, with the continuation of
session 8). On the face the retries kept
four closed slits (0.46 diagonals, 0.712 % -> 0.610 %), no better per length than boundary cuts (four of them,
1.03 diagonals, -> 0.402 %), and hybrid ended at 0.358 % with 1.49 diagonals in 470 s, against 0.315 % with 1.80
in 325 s without them: not half of the uncut 0.712 % any more. The saddle went from 0.293 % (4.65 diagonals) to
0.337 % (6.07). And the exactification of closed slits is fragile on the face: one round of four was made exact
(4.7e-4) or not (4.1e-2) with nothing changed but the BLAS threads' rounding.

Safety. After each round the whole pattern is checked for overlap (design.overlap, an STR tree), flipped faces and
isometry; a round that fails, or makes the Hausdorff mean worse, is undone. A round warm-started from an exact
design is checked for overlap once before its exactification as well, on the inner loop's pattern, and undone at
once when that overlaps (``screen_overlaps``): on the face its verdict matched the exact pattern's in all 20
rounds measured, and it saves the rounds that overlap their exactification (about 60 s each in session 6, about
20 s since; a screened round costs about 5 s). The screen looks at each of the inner loop's patterns and stops
the round at the first whose overlap has not shrunk since the one before (``solve`` gives the figures); a
screened round then costs about 3 s on the face. Each overlapping face is blamed on the cut nearest to it; the
culprits (all of the round's cuts when it cannot tell) are banned and the others are tried again at once, on
their own, before the round counts as a failure. A slit blamed so bans its vertices for slits only: a boundary cut
may still come there (below).

Surfaces that do not fold without cuts (the uncut design is exact only through the isometric flow, nearly flat:
the face, the head). Interior slits relieve hyperbolic excess, not the elliptic deficit that blocks the
exactification there, so:

- routine A stops at its first failed round that could not be made exact either, and B starts;
- while the design is exact only through the flow, routine B cuts from the boundary at every vertex it picks, of
  either sign (the prior practice, which makes such a surface foldable), and mixes in interior cuts afterwards;
- a mixed round of B that could not be made exact is tried again with its boundary cuts alone; its interior cuts
  come back in later rounds, from an exact design. One whose slit was blamed for an overlap is tried again with
  every pick cut from the boundary, the slit's included. Optionally, after ``slit_strikes`` such rounds B stops
  cutting hyperbolic regions with slits (it was 2 when such a round cost about 50 s; since the overlap screen
  they cost a few seconds, and the face keeps slits late: off by default). Regions where a slit was blamed for
  an overlap are cut from the boundary instead, as the prior practice cuts them: where slits cannot work,
  hybrid does what the baseline does rather than leave the region alone (on the face, skipping them left hybrid
  at 0.449 % where the boundary-only baseline reached 0.294 %);
- no round is given the flow: its nearly flat pair would be undone anyway, and the flow is the slowest step.
  Nor, from an exact design, the folds exactify falls back on after the joint finisher: on the five meshes of
  the cut benchmark none ever made a round exact.
  A round the finishers cannot make exact is undone for its isometry.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.spatial import cKDTree

from design.closest_point import ClosestPoint
from design.constraints import CutConstraints
from design.cut_candidates import (boundary_paths, integrated_defect, interior_cut, neighbours, path_to_source,
                                   pick_separated)
from design.cuts import CutMesh, hole_loops, open_edges, path_edges
from design.errors import DesignError
from design.flatten import Flattener
from design.fold_angles import fold_angles
from design.hausdorff import vertex_errors
from design.joint_isometry import joint_isometry
from design.lscm import lscm
from design.mesh import Mesh
from design.overlap import pattern_overlaps
from design.optimize import (FLOW_METHOD, Design, DesignParameters, design_surface, exactify, inner_loop,
                             pair_metrics)
from design.threads import one_blas_thread
from design.topology import topology

log = logging.getLogger(__name__)

MODES = ("none", "interior", "hybrid", "boundary")


@dataclass(frozen=True)
class CutParameters:
    """Parameters of the outer loop. Lengths relative to the input's bounding-box diagonal."""

    mode: str = "hybrid"
    tolerance: float | None = None          # epsilon on the largest vertex error, model units (None: tolerance_rel)
    tolerance_rel: float = 0.01
    xi_rad: float = np.pi / 16              # the paper's fuzzy band around 2 pi
    radius_rel: float = 0.15                # disk over which angle defects are summed (see design.cut_candidates)
    slit_half_rel: float = 0.2              # half-length of an interior slit
    separation_rel: float = 0.15            # between cut vertices of one round
    clearance_rel: float = 0.02             # a new cut's vertex keeps this far from every vertex of earlier cuts
    cuts_per_round: int = 4
    max_rounds: int = 8                     # accepted rounds per routine at most
    # a routine stops after this many rejected rounds in a row. Counted in all (5 before), the face's routine A
    # went on to a fifth round after four rejected ones, passed the screen and was undone for its isometry after
    # a 33 s exactification; in a row, 3 gives the same designs on the five meshes of the cut benchmark but the
    # head's (0.282 % with 5.70 diagonals -> 0.282 % with 5.23), and the face's hybrid takes 27 s less
    max_failures: int = 3
    # mixed rounds of B broken by their slits before B stops cutting slits; None: it never stops. At 2 (the
    # default before session 11, when a screened round cost about 5 s and an exactified one 50 s) the face's
    # hybrid stopped slitting after its third kept round and ended where the baseline's first three rounds
    # had (0.271 % with 1.46 diagonals); going on, it kept a slit and a mixed round (0.2535 % with 1.91,
    # against the baseline's 0.2526 % with 2.06). The four other meshes of the cut benchmark: the same designs
    slit_strikes: int | None = None
    # hybrid runs routine A once more after B, when B kept a cut: where boundary cuts have relieved the elliptic
    # regions, slits that overlapped before can fit. On the face two more slits were kept so (0.2535 % with 1.91
    # diagonals -> 0.244 % with 2.09; within the baseline's 2.06 diagonals 0.240 % with 2.05, against its
    # 0.253 %); the head 0.282 % with 5.23 -> 0.281 % with 5.63; the saddle, cap and hemisphere the same
    slits_after_b: bool = True
    round_inner_iterations: int = 5         # flatten/fold rounds of the inner loop after a cut, at most
    round_samples: int = 5000
    round_isometry_tol: float = 5e-4        # a round's finisher stops below this mismatch; the final pair is polished
    round_joint_iterations: int = 40        # a round's joint finisher steps at most (a round that needs more fails)
    # local/global steps of each fold of a round's inner loop, at most: a cut round's folds keep the 100 the
    # design's rounds had (DesignParameters.round_fold_iterations is 30). With 30, on the face both hybrid and the
    # boundary baseline stopped early, their later rounds' weak patterns overlapping: hybrid 0.290 % with 1.22
    # diagonals (not half of the uncut 0.563 %), the baseline 0.320 % with 1.11; with 100, 0.270 % with 1.41
    # and 0.253 % with 2.06
    round_fold_iterations: int = 100
    time_budget_s: float | None = None      # no new round starts after this long in the cut loop
    # the designer's budget for the total cut length (cuts leave artifacts on the folded part): model units, or
    # relative to the diagonal; a cut that would take the total past it is not tried. None: no budget
    max_cut_length: float | None = None
    max_cut_length_rel: float | None = None
    undo_overlaps: bool = True              # False only to show what unchecked cuts do (the benchmark's baseline)
    screen_overlaps: bool = True            # undo a warm round whose weak-form pattern overlaps, unexactified
    glue_slits: bool = False                # retry a slit whose sides cross in the pattern closed there, open in 3D

    def __post_init__(self):
        if self.mode not in MODES:
            raise DesignError(f"cuts mode must be one of {', '.join(MODES)}, got '{self.mode}'")
        if self.tolerance is not None and not self.tolerance > 0:
            raise DesignError(f"tolerance must be positive, got {self.tolerance}")
        for key in ("max_cut_length", "max_cut_length_rel"):
            v = getattr(self, key)
            if v is not None and not v > 0:
                raise DesignError(f"{key} must be positive, got {v}")

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def parse_length(text: str, option: str = "--tolerance") -> tuple[float | None, float | None]:
    """A length given as '0.5' (model units) or '2%' (of the bounding-box diagonal) -> (absolute, relative):
    ``--tolerance``, ``--max-cut-length``; ``option`` names the setting in the error."""
    s = str(text).strip()
    try:
        if s.endswith("%"):
            v = float(s[:-1]) / 100.0
            if not 0 < v < math.inf:
                raise ValueError
            return None, v
        v = float(s)
        if not 0 < v < math.inf:
            raise ValueError
        return v, None
    except ValueError:
        raise DesignError(f"{option} must be a positive, finite length or a percentage like 2%, got '{text}'") from None


@dataclass
class _State:
    F: np.ndarray
    source: np.ndarray
    P: np.ndarray
    X: np.ndarray
    metrics: dict
    max_error: float
    cuts: list = field(default_factory=list)
    # a pair made exact only by the last-resort isometric flow is exact but far from the input: cut rounds
    # start afresh from the cut mesh's LSCM instead of inheriting it
    warm: bool = True
    # the weak form's pair of a round undone for its overlap before the exactification (CutParameters
    # .screen_overlaps): it says nothing about whether the round could have been made exact
    screened: bool = False
    # how the round's pair was made exact (design.optimize.exactify's info: method, timings), and its solve time
    solve: dict = field(default_factory=dict)
    # the pattern vertex of each vertex where slits are closed in the pattern (design.flatten), else None
    glue: np.ndarray | None = None


class KirigamiSolver:
    """Runs the outer loop on one input mesh; see the module docstring."""

    def __init__(self, mesh: Mesh, params: DesignParameters, cut: CutParameters,
                 constraints: CutConstraints | None = None, progress=None, base: Design | None = None):
        self.mesh, self.params, self.cut = mesh, params, cut
        self.base = base  # the uncut design, when already computed (the benchmark shares it between modes)
        self.cons = constraints or CutConstraints.none(len(mesh.V))
        self.progress = progress
        self.tree = ClosestPoint(mesh.V, mesh.F)
        self.diag = mesh.bbox_diagonal
        self.eps = cut.tolerance if cut.tolerance is not None else cut.tolerance_rel * self.diag
        self.max_length = (cut.max_cut_length if cut.max_cut_length is not None
                           else cut.max_cut_length_rel * self.diag if cut.max_cut_length_rel is not None else np.inf)
        topo = topology(mesh.F, len(mesh.V))
        self.input_boundary = topo.boundary_vertex
        self.round_params = replace(params, max_inner_iterations=min(cut.round_inner_iterations,
                                                                     params.max_inner_iterations),
                                    hausdorff_samples=cut.round_samples,
                                    isometry_tol=max(cut.round_isometry_tol, params.isometry_tol),
                                    # cut rounds leave caps that plain steps flip (design.joint_isometry): on the
                                    # face, shortened steps at once gave 0.338 % in 472 s of rounds; as a retry
                                    # after each plain run that failed, 0.456 % in 746 s
                                    joint_shorten_flips=True,
                                    joint_iterations=min(cut.round_joint_iterations, params.joint_iterations),
                                    round_fold_iterations=cut.round_fold_iterations)
        self.timings = {"cut_search_s": 0.0, "cut_solve_s": 0.0, "cut_check_s": 0.0}
        self.log: list[dict] = []
        self.banned = np.zeros(len(mesh.V), dtype=bool)
        # input vertices where a slit was blamed for an overlap: no slit there again, but a boundary cut may come
        self.banned_slit = np.zeros(len(mesh.V), dtype=bool)
        self.slit_failures = 0  # mixed rounds of routine B that could not be made exact
        self.screened_rounds = 0  # rounds undone for their weak-form overlap, before the exactification
        self._geo = None  # (state, what the candidate search needs of it): see _geometry

    # ---- one exact design on a cut mesh -------------------------------------------------------------------
    def solve(self, F, source, P0, X0, params=None, flow=True, screen=False, fallbacks=True, glue=None):
        """Warm-started exact design of the cut mesh (F, source) from P0, X0: (P, X, info).

        ``flow=False``: no isometric flow as the last resort (see design.optimize.exactify). ``screen``: when
        the inner loop's pattern overlaps, return that weak pair at once, with ``info["screened"]`` the overlap.
        ``fallbacks=False``: nothing after the joint finisher (the round is undone if that fails; exactify's
        ``exact_elsewhere``). ``glue``: the pattern vertex of each vertex, slits closed in the pattern."""
        params = params or self.round_params
        Vc = self.mesh.V[source]
        if P0 is None:  # no trustworthy warm pattern (the previous design was not isometric): start from LSCM
            P0 = lscm(Vc, F)  # glued slits: the flattening reads one side's positions
        P1, _ = Flattener(Vc, F, glue).run(P0, params.flatten_iterations)
        seen = []  # (pattern, its overlap) of each of the inner loop's rounds

        def overlapping(P):
            # a screened round ends at the first of the inner loop's patterns that overlaps in no fewer face
            # pairs than the one before: of 99 screened rounds on the face, the saddle and the head (hybrid and
            # baseline), none whose overlap stopped shrinking was free of it at the end (the face's mostly grew:
            # 528, 956, 1237, 1346 face pairs), while three on the saddle whose overlap shrank were (5, 0; 3, 0;
            # 21, 8, 3, 0). The rounds after the stop cost about 3.5 s each on the face
            ov = pattern_overlaps(P, F)
            before = seen[-1][1] if seen else None
            seen.append((P, ov))
            return len(ov.pairs) > 0 and before is not None and len(ov.pairs) >= len(before.pairs)

        _, Xb, Pb, _ = inner_loop(Vc, F, Vc, P1, params, glue=glue, stop=overlapping if screen else None)
        if screen:
            ov = next((o for p, o in seen if p is Pb), None)
            ov = pattern_overlaps(Pb, F) if ov is None else ov
            if len(ov.pairs):
                return Pb, Xb, dict(method="screened", screened=ov)
        holes = hole_loops(F, len(source), self.input_boundary[source])
        return exactify(Pb, Xb, F, self.tree, params, holes=holes or None, flow=flow,
                        exact_elsewhere=None if fallbacks else (lambda: True), glue=glue)

    def measure(self, P, X, F, source, samples, overlap=None):
        m = pair_metrics(P, X, F, self.mesh, source, self.tree, samples, overlap=overlap)
        return m, float(vertex_errors(X, self.tree).max())

    # ---- candidates ----------------------------------------------------------------------------------------
    def candidates(self, st: _State, routine: str, slits: bool = True) -> list[dict]:
        """The next round's cuts for ``routine``; ``slits=False`` cuts every pick from the boundary (the retry of
        a mixed round of B whose slits failed: what the boundary-only baseline would cut there)."""
        c = self.cut
        src = st.source
        g = self._geometry(st)
        Vc, dev, allowed = g["Vc"], g["dev"], g["allowed"]
        eligible = allowed & ~self.banned[src] & g["clear"]
        if routine == "A":
            eligible &= ~self.banned_slit[src]
            score = np.where(dev > c.xi_rad, dev, -np.inf)
        else:
            score = np.where(np.abs(dev) > c.xi_rad, np.abs(dev), -np.inf)
        score = score * self.cons.preference[src]
        eligible &= np.isfinite(score)
        log.info("routine %s: %d eligible vertices, largest |defect| %.3g rad", routine, int(eligible.sum()),
                 float(np.abs(dev[eligible]).max()) if eligible.any() else 0.0)
        picks = pick_separated(score, eligible, Vc, c.separation_rel * self.diag, 4 * c.cuts_per_round)
        adj = g["adj"]
        out, used = [], np.zeros(len(src), dtype=bool)
        no_path = over_budget = 0
        budget = self.max_length - _length(st.cuts)
        no_slits = routine == "B" and c.slit_strikes is not None and self.slit_failures >= c.slit_strikes
        for v in picks:
            # a design exact only through the flow is cut from the boundary wherever it is cut: interior slits
            # do not make such a surface foldable (module docstring). Nor is a hyperbolic region slit where slits
            # have broken this surface's rounds, or where a slit was blamed for an overlap: it is cut from the
            # boundary instead, as the prior practice would
            slit = routine == "A" or (routine == "B" and slits and dev[v] > 0 and st.warm and not no_slits
                                      and not self.banned_slit[src[v]])
            kind = "interior" if slit else "boundary"
            if kind == "interior":
                path = interior_cut(v, Vc, adj, allowed & ~used, c.slit_half_rel * self.diag)
            else:
                path = path_to_source(v, self._boundary_pred(g, src))
                if path is not None and used[path[1:]].any():
                    path = None
            if path is None or len(path) < 2:
                self.banned[src[v]] = True
                no_path += 1
                continue
            length = float(np.linalg.norm(np.diff(Vc[path], axis=0), axis=1).sum())
            if length > budget:  # past the designer's cut-length budget: not tried (nor banned: a later,
                over_budget += 1  # shorter path from here may fit)
                continue
            budget -= length
            used[path] = True
            out.append(dict(type=kind, path=path, vertex=int(v), length=length, defect_rad=float(dev[v])))
            if len(out) >= c.cuts_per_round:
                break
        if not out:
            log.info("routine %s: no cut left to try (%d picks, %d without a path clear of earlier cuts, %d past "
                     "the cut-length budget)", routine, len(picks), no_path, over_budget)
        return out

    def _geometry(self, st: _State) -> dict:
        """What the candidate search needs of a state alone, computed once per state: a round that is undone
        leaves the state as it was, and the retries and the next round search it again (on the face, 24 searches
        of about a second each for 9 states)."""
        if self._geo is not None and self._geo[0] is st:
            return self._geo[1]
        c = self.cut
        F, src = st.F, st.source
        n = len(src)
        Vc = self.mesh.V[src]
        topo = topology(F, n)
        interior = ~topo.boundary_vertex
        kd = cKDTree(Vc)
        theta = integrated_defect(Vc, F, interior, c.radius_rel * self.diag, kd)
        # the defect must have the same sign closer in: a disk that is hyperbolic only through its rim (an
        # elliptic nose inside a hyperbolic ring, say) is no place for a slit, whose sides would overlap
        inner = integrated_defect(Vc, F, interior, 0.5 * c.radius_rel * self.diag, kd) - 2 * np.pi
        dev = np.nan_to_num(theta - 2 * np.pi, nan=0.0)
        dev = np.where(np.sign(np.nan_to_num(inner, nan=0.0)) == np.sign(dev), dev, 0.0)
        cut_vertex = topo.boundary_vertex & ~self.input_boundary[src]
        g = dict(Vc=Vc, topo=topo, dev=dev, allowed=interior & ~self.cons.forbidden[src],
                 clear=self._clear_of_cuts(Vc, cut_vertex), adj=neighbours(topo.E, n), pred=None)
        self._geo = (st, g)
        return g

    def _boundary_pred(self, g: dict, src: np.ndarray) -> np.ndarray:
        """The Dijkstra predecessors toward the input's own boundary, through vertices clear of earlier cuts
        (module docstring); once per state."""
        if g["pred"] is None:
            topo, clear = g["topo"], g["clear"]
            sources = np.flatnonzero(self.input_boundary[src] & ~self.cons.forbidden[src] & clear)
            _, g["pred"] = boundary_paths(g["Vc"], topo.E, topo.boundary_edge, topo.boundary_vertex, sources,
                                          g["allowed"] & clear, self.cons.edge_weight[src])
        return g["pred"]

    def _candidates(self, st: _State, routine: str, slits: bool = True) -> list[dict]:
        """:meth:`candidates`, timed, each cut with its path in input vertex ids (``input_path``)."""
        t = time.perf_counter()
        cands = self.candidates(st, routine, slits=slits)
        self.timings["cut_search_s"] += time.perf_counter() - t
        for c in cands:
            c["input_path"] = st.source[c["path"]]
        return cands

    def _clear_of_cuts(self, Vc, cut_vertex):
        """(n,) bool: vertices farther than ``clearance_rel`` from every vertex on an earlier cut's sides."""
        if not cut_vertex.any():
            return np.ones(len(Vc), dtype=bool)
        d, _ = cKDTree(Vc[cut_vertex]).query(Vc, distance_upper_bound=self.cut.clearance_rel * self.diag)
        return ~np.isfinite(d)

    # ---- applying a round ----------------------------------------------------------------------------------
    def apply(self, st: _State, cands: list[dict]):
        """The state after opening all of ``cands`` and solving again, or (None, reason)."""
        t = time.perf_counter()
        try:
            cm, glue = self._open(st, cands)
        except DesignError as exc:
            return None, str(exc), None
        src = st.source[cm.parent]
        warm = st.warm and st.metrics["iso_rel_max"] <= 1e-3 and not st.metrics["flipped_faces"]
        try:
            # no isometric flow in a round: its nearly flat pair, far from the input, would be undone anyway
            # (every such round of the face, the head and the saddle so far was), and it is the slowest step. A
            # round the finishers cannot make exact is undone for its isometry instead, sooner
            # Nor, from an exact design, the fallbacks after the joint finisher: on the five meshes of the cut
            # benchmark not one round was made exact by them, and on the face each round they could not save cost
            # about 30 s more
            params = self.round_params
            if glue is not None and all(c["type"] == "interior" for c in cands):
                # glued slits leave no caps (those come with boundary cuts): plain finisher steps. On the face's
                # first slit they reached 2e-4 where shortened ones stalled at 2.8e-2
                params = replace(params, joint_shorten_flips=False)
            P, X, info = self.solve(cm.F, src, st.P[cm.parent] if warm else None, st.X[cm.parent], params,
                                    flow=False, screen=warm and self.cut.undo_overlaps and self.cut.screen_overlaps,
                                    fallbacks=not warm, glue=glue)
        except (ValueError, np.linalg.LinAlgError) as exc:  # a degenerate fold (factorization failed): undo
            log.info("round solve failed: %s", exc)
            self.timings["cut_solve_s"] += time.perf_counter() - t
            return None, f"solver failed ({exc})", None
        t1 = time.perf_counter()
        self.timings["cut_solve_s"] += t1 - t
        solve = dict(method=info.get("method"), solve_s=t1 - t,
                     **{k: v for k, v in info.items() if k.endswith("_s") or k == "joint_max_error"})
        records = [dict(type=c["type"], vertices=st.source[c["path"]].tolist(), length=c["length"],
                        **({"closed_in_pattern": True} if c.get("glued") else {})) for c in cands]
        ov = info.get("screened")
        if ov is not None:
            # the weak form's pattern overlaps: on the face, in each of 20 rounds the exact pattern overlapped
            # exactly when this one did (4-3098 face pairs), so the round is undone without its exactification,
            # the costliest step; the overlapping pairs blame the culprits as an exact pattern's would
            m, emax = self.measure(P, X, cm.F, src, self.cut.round_samples, overlap=ov)
            self.timings["cut_check_s"] += time.perf_counter() - t1
            self.screened_rounds += 1
            trial = _State(F=cm.F, source=src, P=P, X=X, metrics=m, max_error=emax, cuts=st.cuts + records,
                           screened=True, solve=solve, glue=glue)
            return None, f"weak-form pattern overlaps ({len(ov.pairs)} face pairs), not exactified", trial
        m, emax = self.measure(P, X, cm.F, src, self.cut.round_samples)
        self.timings["cut_check_s"] += time.perf_counter() - t1
        new = _State(F=cm.F, source=src, P=P, X=X, metrics=m, max_error=emax, cuts=st.cuts + records,
                     warm=info.get("method") != FLOW_METHOD, solve=solve, glue=glue)
        bad = []
        if m["overlap_area"] > 0 and self.cut.undo_overlaps:
            bad.append(f"pattern overlaps ({len(m['overlapping_face_pairs'])} face pairs)")
        if m["flipped_faces"]:
            bad.append(f"{m['flipped_faces']} flipped faces")
        # from a design that is itself not isometric (the solver could not make the uncut part exact), a round
        # that gets closer to isometric is progress: more cuts may let the exactification succeed
        iso_limit = 1e-3 if st.metrics["iso_rel_max"] <= 1e-3 else st.metrics["iso_rel_max"]
        if m["iso_rel_max"] > iso_limit:
            bad.append(f"isometry {m['iso_rel_max']:.1e}")
        # a round must not make a valid design worse; an uncut design that is not isometric (the weak form's
        # stretch) is no reference: any valid round beats it
        if m["hausdorff_mean"] > st.metrics["hausdorff_mean"] and st.metrics["iso_rel_max"] <= 1e-3:
            bad.append("Hausdorff mean grew")
        return (None, "; ".join(bad), new) if bad else (new, "", new)

    def _open(self, st: _State, cands: list[dict]):
        """The cut mesh with ``cands`` opened, and its glue (design.flatten), or None when nothing is glued.

        The glued slits (``c["glued"]``) are opened first and their copies glued to the vertex they came from,
        then the other cuts, whose copies are new pattern vertices (they open in the pattern).
        The cuts of a round share no vertex and keep clear of earlier cuts, so no glued vertex is split again.
        """
        glued = [path_edges(c["path"]) for c in cands if c.get("glued")]
        free = [path_edges(c["path"]) for c in cands if not c.get("glued")]
        n = len(st.source)
        F, parent = st.F, np.arange(n)
        g = st.glue if st.glue is not None else np.arange(n)
        if glued:
            cm = open_edges(F, n, np.vstack(glued))
            F, parent, g = cm.F, cm.parent, g[cm.parent]
        if free:
            cm = open_edges(F, len(parent), np.vstack(free))
            fresh = np.arange(len(cm.parent)) >= len(parent)  # the copies a boundary cut made
            g = np.where(fresh, g.max() + 1 + np.cumsum(fresh) - 1, g[cm.parent])
            F, parent = cm.F, parent[cm.parent]
        glue = np.unique(g, return_inverse=True)[1].reshape(-1)
        if len(glue) and glue.max() + 1 == len(glue):
            glue = None  # every vertex its own pattern vertex
        return CutMesh(F=F, parent=parent), glue

    def culprits(self, new: _State, cands: list[dict]) -> list[int]:
        """Indices of the round's cuts near its overlapping faces (all of them when none is near)."""
        pairs = np.asarray(new.metrics.get("overlapping_face_pairs", []), dtype=np.int64).reshape(-1, 2)
        if not len(pairs):
            return list(range(len(cands)))
        centres = self.mesh.V[new.source[new.F[np.unique(pairs)]]].mean(axis=1)
        # each overlapping face is blamed on the cut nearest to it (in the input); a cut is a culprit when it
        # is nearest to a tenth of them or more, so one bad cut does not get the good ones of its round banned
        dist = np.column_stack([cKDTree(self.mesh.V[c["input_path"]]).query(centres)[0] for c in cands])
        share = np.bincount(dist.argmin(axis=1), minlength=len(cands)) / len(centres)
        hit = [i for i in range(len(cands)) if share[i] >= 0.1]
        return hit or list(range(len(cands)))

    def _ban(self, cands: list[dict]) -> None:
        """Ban the vertices of cuts blamed for a failed round: a slit's for slits only, a boundary cut's for all."""
        for c in cands:
            (self.banned_slit if c["type"] == "interior" else self.banned)[c["input_path"]] = True

    def routine(self, st: _State, routine: str) -> _State:
        accepted = failures = 0
        while accepted < self.cut.max_rounds and failures < self.cut.max_failures:
            if self.cut.time_budget_s is not None and time.perf_counter() - self.t0 > self.cut.time_budget_s:
                log.info("cut loop time budget of %.0f s spent", self.cut.time_budget_s)
                break
            if st.max_error <= self.eps:
                log.info("largest vertex error %.4g within tolerance %.4g", st.max_error, self.eps)
                break
            cands = self._candidates(st, routine)
            if not cands:
                break
            if self.progress:
                self.progress("cuts", None, f"routine {routine}: trying {len(cands)} cuts "
                              f"({', '.join(c['type'] for c in cands)})")
            new, why, trial = self.apply(st, cands)
            self._log_round(routine, cands, new, why, trial)
            if new is None and self.cut.glue_slits and trial is not None and trial.screened and \
                    any(c["type"] == "interior" and not c.get("glued") for c in cands):
                # the pattern overlaps: the slits' sides cross there. Closed in the pattern, they open in the
                # fold instead (module docstring); the blame below is for this round then
                cands = [dict(c, glued=True) if c["type"] == "interior" else c for c in cands]
                new, why, trial = self.apply(st, cands)
                self._log_round(routine, cands, new, why, trial)
            if new is None:
                unexact = _unexact(trial)
                log.info("round undone: %s", why)
                if routine == "A" and unexact and not st.warm:
                    # the design before the round was exact only through the isometric flow (the surface does
                    # not fold without cuts), and interior cuts did not change that: slits relieve hyperbolic
                    # excess, not the elliptic deficit that blocks the exactification; routine B comes next. No
                    # vertex is banned: a pattern that is not exact overlaps anywhere, which blames no cut in
                    # particular, and B may well cut there from the boundary
                    log.info("interior cuts do not make the design exact; routine A stops")
                    if self.progress:
                        then = "; on to routine B" if self.cut.mode == "hybrid" else ""
                        self.progress("cuts", None, f"routine A: interior cuts alone do not make this surface "
                                      f"foldable{then}")
                    break
                bad = self.culprits(trial, cands) if trial is not None else list(range(len(cands)))
                self._ban([cands[i] for i in bad])
                rest = [c for i, c in enumerate(cands) if i not in bad]
                kinds = {c["type"] for c in cands}
                slit_blamed = trial is not None and trial.screened and any(cands[i]["type"] == "interior"
                                                                           for i in bad)
                if routine == "B" and kinds == {"boundary", "interior"} and (unexact or slit_blamed):
                    # A mixed round that could not be made exact is tried again with its boundary cuts alone: on
                    # a mostly elliptic surface they are what lets the exactification succeed at all; the
                    # interior cuts come back in later rounds, from an exact design. (A pattern that is not exact
                    # overlaps anywhere: the blame says nothing then.) One whose weak pattern overlaps at a slit
                    # (on the face every slit of B did, 160-4603 face pairs) is tried again with every pick cut
                    # from the boundary, the blamed cuts banned first: the slit's own pick is then cut as the
                    # baseline would cut it. With the round's other boundary cuts alone, the face's hybrid
                    # retried one cut where the baseline, at the same point, kept two (0.270 % with 1.41
                    # diagonals in the end; now 0.258 % with 1.55)
                    if unexact:
                        rest = [c for c in cands if c["type"] == "boundary"]
                    else:
                        rest = self._candidates(st, routine, slits=False)
                    self.slit_failures += 1
                    if self.slit_failures == self.cut.slit_strikes:
                        log.info("slits kept %d mixed rounds from being made exact; routine B cuts only elliptic "
                                 "regions from now on", self.slit_failures)
                if rest:  # the cuts not to blame are tried again at once, without the culprits
                    new, why, trial = self.apply(st, rest)
                    self._log_round(routine, rest, new, why, trial)
                if new is None:
                    failures += 1
                    if rest and trial is not None:
                        self._ban([rest[i] for i in self.culprits(trial, rest)])
                    continue
            accepted += 1
            failures = 0  # rejected rounds in a row (CutParameters.max_failures)
            st = new
        return st

    def _log_round(self, routine, cands, new, why, trial) -> None:
        self.log.append(dict(routine=routine, cuts=len(cands), types=[c["type"] for c in cands],
                             length=sum(c["length"] for c in cands), accepted=new is not None, reason=why,
                             hausdorff_mean=trial.metrics["hausdorff_mean"] if trial else None,
                             max_vertex_error=trial.max_error if trial else None,
                             solve=trial.solve if trial else {}))
        if self.progress:
            self.progress("cuts", None, ("kept" if new is not None else f"undone ({why})")
                          + (f": Hausdorff mean {trial.metrics['hausdorff_mean']:.4g}" if trial else ""))

    # ---- the whole run -------------------------------------------------------------------------------------
    def run(self) -> Design:
        with one_blas_thread():  # design.threads
            return self._run()

    def _run(self) -> Design:
        base = self.base or design_surface(self.mesh, self.params, self.progress)
        self.t0 = time.perf_counter()
        stages = [_stage("before optimization (M1)", base.metrics["M1"], 0, 0.0),
                  _stage("shape optimization", base.metrics["final"], 0, 0.0)]
        src = np.arange(len(self.mesh.V))
        # the loop compares rounds with the same (smaller) Hausdorff sample, so measure the uncut design with it
        m0, e0 = self.measure(base.P, base.X, base.F, src, self.cut.round_samples) if self.cut.mode != "none" \
            else (base.metrics["final"], float(vertex_errors(base.X, self.tree).max()))
        st = _State(F=base.F, source=src, P=base.P, X=base.X, metrics=m0, max_error=e0,
                    warm=base.iterations.get("exact_final", {}).get("method") != FLOW_METHOD)
        if self.cons.manual_cuts:
            st = self.apply_manual(st)
            stages.append(_stage("hand-picked cuts", st.metrics, len(st.cuts), _length(st.cuts)))
        if self.cut.mode in ("interior", "hybrid"):
            n0 = len(st.cuts)
            st = self.routine(st, "A")
            stages.append(_stage("interior cuts", self._stage_metrics(st, base, n0), len(st.cuts),
                                 _length(st.cuts)))
        if self.cut.mode == "hybrid":
            n0 = len(st.cuts)
            st = self.routine(st, "B")
            if self.cut.slits_after_b and len(st.cuts) > n0:
                st = self.routine(st, "A")
            stages.append(_stage("interior and boundary cuts", st.metrics, len(st.cuts), _length(st.cuts)))
        if self.cut.mode == "boundary":
            st = self.routine(st, "boundary")
            stages.append(_stage("boundary cuts", st.metrics, len(st.cuts), _length(st.cuts)))
        t = time.perf_counter()
        if st.cuts:
            final, emax = self.polish_and_measure(st)
        else:
            final, emax = base.metrics["final"], st.max_error
        final = dict(final, max_vertex_error=emax)
        stages[-1].update(hausdorff_mean=final["hausdorff_mean"], hausdorff_max=final["hausdorff_max"],
                          hausdorff_mean_rel=final["hausdorff_mean_rel"], hausdorff_max_rel=final["hausdorff_max_rel"],
                          iso_rel_max=final["iso_rel_max"])
        polish_s = self.timings.get("polish_s", 0.0)
        timings = dict(base.timings, **self.timings, final_metrics_s=time.perf_counter() - t - polish_s)
        # the uncut design's solver time, then the whole cut loop with the final polish (its measuring excluded)
        timings["solver_s"] = base.timings.get("solver_s", 0.0) + (t - self.t0) + polish_s
        iterations = dict(base.iterations, cut_rounds=self.log, screened_rounds=self.screened_rounds)
        metrics = dict(base.metrics, final=final)
        return Design(input=self.mesh, P=st.P, X=st.X, F=st.F, vertex_source=st.source,
                      hinges=fold_angles(st.X, st.F), metrics=metrics, iterations=iterations, timings=timings,
                      parameters=self.params, cuts=st.cuts, stages=stages, shapes=base.shapes,
                      cut_parameters=self.cut.as_dict())

    def polish_and_measure(self, st: _State) -> tuple[dict, float]:
        """The final cut design's figures, after its pair has been polished toward exact isometry.

        A round's finisher stops once the largest edge mismatch is below ``round_isometry_tol`` (5e-4, half the
        accepted 1e-3): the last steps are the slow ones, and every round paid for them. The design that is kept
        gets them once, here (the joint finisher with the full tolerance); a polished pair that overlaps or flips a
        face is not taken. Updates ``st`` in place."""
        t = time.perf_counter()
        before = st.metrics["iso_rel_max"]
        # polish_s is the finisher's time only; the measuring after it is the final measuring (final_metrics_s)
        self.timings["polish_s"] = 0.0
        if before > self.params.isometry_tol:
            jt = joint_isometry(st.X, st.P, st.F, tol=self.params.isometry_tol,
                                max_iterations=self.params.joint_iterations, good_enough=self.params.joint_good_enough,
                                glue=st.glue)
            self.timings["polish_s"] = time.perf_counter() - t
            if jt.max_rel_error < before:
                m, emax = self.measure(jt.P, jt.X, st.F, st.source, self.params.hausdorff_samples)
                if not m["flipped_faces"] and not (m["overlap_area"] > 0 and self.cut.undo_overlaps):
                    log.info("final pair polished: largest edge mismatch %.2g -> %.2g", before, m["iso_rel_max"])
                    st.P, st.X, st.metrics, st.max_error = jt.P, jt.X, m, emax
                    return m, emax
        return self.measure(st.P, st.X, st.F, st.source, self.params.hausdorff_samples)

    def _stage_metrics(self, st: _State, base: Design, n_before: int) -> dict:
        """Full-sample figures of a stage (the uncut design's own when the routine cut nothing)."""
        if len(st.cuts) == n_before == 0:
            return base.metrics["final"]
        if len(st.cuts) == n_before:
            return st.metrics
        return self.measure(st.P, st.X, st.F, st.source, self.params.hausdorff_samples)[0]

    def apply_manual(self, st: _State) -> _State:
        """Open the designer's hand-picked cuts (input vertex ids) on the uncut mesh and solve once."""
        edges = np.vstack(self.cons.manual_cuts)
        cm = open_edges(st.F, len(st.source), edges)
        src = st.source[cm.parent]
        P, X, info = self.solve(cm.F, src, st.P[cm.parent] if st.warm else None, st.X[cm.parent], self.params)
        m, emax = self.measure(P, X, cm.F, src, self.cut.round_samples)
        recs = []
        for e in self.cons.manual_cuts:
            L = float(np.linalg.norm(self.mesh.V[e[:, 0]] - self.mesh.V[e[:, 1]], axis=1).sum())
            recs.append(dict(type="manual", vertices=_polyline(e), length=L))
        return _State(F=cm.F, source=src, P=P, X=X, metrics=m, max_error=emax, cuts=st.cuts + recs,
                      warm=info.get("method") != FLOW_METHOD)


def _unexact(trial: _State | None) -> bool:
    """Whether a round's design is exact only through the isometric flow, or not exact at all (a screened round
    was never tried: it is neither)."""
    if trial is not None and trial.screened:
        return False
    return trial is None or not trial.warm or trial.metrics["iso_rel_max"] > 1e-3


def _polyline(e: np.ndarray) -> list[int]:
    """Vertex ids of an edge list given in path order ([a, b], [b, c], ... -> [a, b, c]); else all ends listed."""
    out = [int(e[0, 0]), int(e[0, 1])]
    for a, b in e[1:]:
        if int(a) == out[-1]:
            out.append(int(b))
        elif int(b) == out[-1]:
            out.append(int(a))
        else:
            out += [int(a), int(b)]
    return out


def _length(cuts) -> float:
    return float(sum(c["length"] for c in cuts))


def _stage(name, m, n_cuts, length) -> dict:
    return dict(name=name, hausdorff_mean=m["hausdorff_mean"], hausdorff_max=m["hausdorff_max"],
                hausdorff_mean_rel=m["hausdorff_mean_rel"], hausdorff_max_rel=m["hausdorff_max_rel"],
                iso_rel_max=m["iso_rel_max"], cuts=n_cuts, cut_length=length)


def design_kirigami(mesh: Mesh, params: DesignParameters = DesignParameters(), cut: CutParameters = CutParameters(),
                    constraints: CutConstraints | None = None, progress=None, base: Design | None = None) -> Design:
    """Shape optimization, then cut insertion by ``cut.mode``; see the module docstring.

    ``base``, the uncut design of ``mesh`` with ``params`` (design.optimize.design_surface), is reused if given.
    """
    return KirigamiSolver(mesh, params, cut, constraints, progress, base).run()
