"""The cut loop's candidate search: where the next round cuts, and along which edges (paper sections 4.1, 4.2).

Each vertex is scored by its integrated angle defect (design.cut_candidates): routine A (:class:`Routine`) takes
hyperbolic regions only (interior slits), routine B the region farthest from flattenable, a boundary cut where it
is elliptic and an interior slit where it is hyperbolic; ``boundary`` (the prior practice) cuts every pick from the
boundary. ``xi`` leaves nearly flattenable regions alone; the designer's constraints forbid or prefer regions and
weight the Dijkstra edges (design.constraints).

A round's cuts are well separated (``separation_rel``), share no vertex, fit the cut-length budget, and keep clear
(``clearance_rel``) of every earlier cut: a boundary cut that ends on an earlier cut's side or at its mouth, or runs
beside it, leaves slivers where the two meet, and those overlap. Boundary cuts run to the input's own boundary.

Where slits do not work, the region is cut from the boundary instead, as the prior practice would:

- a design exact only through the isometric flow (nearly flat, far from the input) is cut from the boundary
  wherever it is cut: slits relieve hyperbolic excess, not the elliptic deficit that blocks the exactification;
- a vertex where a slit was blamed for an overlap is banned for slits only (:meth:`CutSearch.ban`);
- after ``slit_strikes`` mixed rounds of B broken by their slits (:attr:`CutSearch.slit_failures`), B cuts no more
  slits (off by default).

The search measures a state's defects once (:meth:`CutSearch._geometry`): a round that is undone leaves the state
as it was, and its retries and the next round search it again.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, replace
from enum import Enum
from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial import cKDTree

from design.constraints import CutConstraints
from design.cut_candidates import (boundary_paths, integrated_defect, interior_cut, neighbours, path_to_source,
                                   pick_separated)
from design.mesh import Mesh
from design.topology import topology

if TYPE_CHECKING:
    from design.cut_round import CutState
    from design.kirigami import CutParameters

log = logging.getLogger(__name__)


class CutKind(Enum):
    """A cut's kind (the value is the report's ``type``)."""

    INTERIOR = "interior"  # a slit through a hyperbolic vertex, clear of the boundary
    BOUNDARY = "boundary"  # a path from a vertex to the input's boundary
    MANUAL = "manual"      # picked by the designer (design.constraints)


class Routine(Enum):
    """The paper's routines (section 4.3); the value is the report's ``routine``."""

    A = "A"                # interior slits at hyperbolic regions only
    B = "B"                # the worst regions, each cut by its sign
    BOUNDARY = "boundary"  # every pick cut from the boundary (the prior practice)


def _read_only(a) -> np.ndarray:
    a = np.array(a, dtype=np.int64)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class CutCandidate:
    """One cut a round may open.

    Attributes
    ----------
    kind : CutKind
    path : (k,) int64, read-only
        The cut's vertex polyline on the state's (cut) mesh.
    input_path : (k,) int64, read-only
        The same vertices as input vertex ids.
    vertex : int
        The picked vertex (state mesh id); -1 when there is none (hand-made candidates).
    length : float
        Model units.
    defect_rad : float
        The integrated angle defect at the pick: positive hyperbolic, negative elliptic.
    glued : bool
        A slit closed in the pattern, open in the fold (design.flatten's glue).
    """

    kind: CutKind
    path: np.ndarray
    input_path: np.ndarray
    length: float
    vertex: int = -1
    defect_rad: float = 0.0
    glued: bool = False

    def __post_init__(self):
        object.__setattr__(self, "path", _read_only(self.path))
        object.__setattr__(self, "input_path", _read_only(self.input_path))

    @property
    def is_slit(self) -> bool:
        return self.kind is CutKind.INTERIOR

    def closed_in_pattern(self) -> CutCandidate:
        """The same cut with a slit's sides glued in the pattern (a boundary cut is returned as it is)."""
        return replace(self, glued=True) if self.is_slit else self

    def record(self) -> CutRecord:
        return CutRecord(kind=self.kind, vertices=tuple(int(v) for v in self.input_path), length=self.length,
                         closed_in_pattern=self.glued)


@dataclass(frozen=True)
class CutRecord:
    """A cut made: its kind, its input vertex ids in order, its length (the report's ``cuts`` entry)."""

    kind: CutKind
    vertices: tuple[int, ...]
    length: float
    closed_in_pattern: bool = False

    def as_dict(self) -> dict:
        out = dict(type=self.kind.value, vertices=list(self.vertices), length=self.length)
        if self.closed_in_pattern:
            out["closed_in_pattern"] = True
        return out


def total_length(cuts) -> float:
    """Sum of the cuts' lengths (CutCandidate or CutRecord)."""
    return float(sum(c.length for c in cuts))


@dataclass
class _Geometry:
    """What the search needs of one state (computed once per state)."""

    Vc: np.ndarray
    topo: object
    dev: np.ndarray
    allowed: np.ndarray
    clear: np.ndarray
    adj: object
    pred: np.ndarray | None = None


class CutSearch:
    """The candidate search of one cut loop, with what the loop has learnt: banned vertices and slit strikes.

    Attributes
    ----------
    banned : (n,) bool
        Input vertices no cut goes through again.
    banned_slit : (n,) bool
        Input vertices where a slit was blamed for an overlap (a boundary cut may still come there).
    slit_failures : int
        Mixed rounds of routine B broken by their slits.
    seconds : float
        Time spent searching.
    """

    def __init__(self, mesh: Mesh, cut: CutParameters, constraints: CutConstraints, max_length: float):
        self.mesh, self.cut, self.constraints, self.max_length = mesh, cut, constraints, max_length
        n = len(mesh.V)
        self.diag = mesh.bbox_diagonal
        self.input_boundary = topology(mesh.F, n).boundary_vertex
        self.banned = np.zeros(n, dtype=bool)
        self.banned_slit = np.zeros(n, dtype=bool)
        self.slit_failures = 0
        self.seconds = 0.0
        self._geo = None  # (state, its _Geometry)

    def ban(self, cands) -> None:
        """Ban the vertices of cuts blamed for a failed round: a slit's for slits only, a boundary cut's for all."""
        for c in cands:
            (self.banned_slit if c.is_slit else self.banned)[c.input_path] = True

    def candidates(self, st: CutState, routine: Routine, slits: bool = True) -> list[CutCandidate]:
        """The next round's cuts for ``routine`` from state ``st``; ``slits=False`` cuts every pick from the
        boundary (the retry of a mixed round of B whose slits failed: what the boundary-only baseline would cut
        there)."""
        t = time.perf_counter()
        try:
            return self._candidates(st, routine, slits)
        finally:
            self.seconds += time.perf_counter() - t

    def _candidates(self, st: CutState, routine: Routine, slits: bool) -> list[CutCandidate]:
        c = self.cut
        src = st.source
        g = self._geometry(st)
        Vc, dev, allowed = g.Vc, g.dev, g.allowed
        eligible = allowed & ~self.banned[src] & g.clear
        if routine is Routine.A:
            eligible &= ~self.banned_slit[src]
            score = np.where(dev > c.xi_rad, dev, -np.inf)
        else:
            score = np.where(np.abs(dev) > c.xi_rad, np.abs(dev), -np.inf)
        score = score * self.constraints.preference[src]
        eligible &= np.isfinite(score)
        log.info("routine %s: %d eligible vertices, largest |defect| %.3g rad", routine.value, int(eligible.sum()),
                 float(np.abs(dev[eligible]).max()) if eligible.any() else 0.0)
        picks = pick_separated(score, eligible, Vc, c.separation_rel * self.diag, 4 * c.cuts_per_round)
        out, used = [], np.zeros(len(src), dtype=bool)
        no_path = over_budget = 0
        budget = self.max_length - total_length(st.cuts)
        no_slits = routine is Routine.B and c.slit_strikes is not None and self.slit_failures >= c.slit_strikes
        for v in picks:
            # a design exact only through the flow is cut from the boundary wherever it is cut, and so is a
            # hyperbolic region where slits have broken this surface's rounds or a slit was blamed for an overlap
            # (module docstring)
            slit = routine is Routine.A or (routine is Routine.B and slits and dev[v] > 0 and st.warm
                                            and not no_slits and not self.banned_slit[src[v]])
            if slit:
                path = interior_cut(v, Vc, g.adj, allowed & ~used, c.slit_half_rel * self.diag)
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
            out.append(CutCandidate(kind=CutKind.INTERIOR if slit else CutKind.BOUNDARY, path=path,
                                    input_path=src[path], vertex=int(v), length=length, defect_rad=float(dev[v])))
            if len(out) >= c.cuts_per_round:
                break
        if not out:
            log.info("routine %s: no cut left to try (%d picks, %d without a path clear of earlier cuts, %d past "
                     "the cut-length budget)", routine.value, len(picks), no_path, over_budget)
        return out

    def _geometry(self, st: CutState) -> _Geometry:
        """What the candidate search needs of a state alone, computed once per state."""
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
        g = _Geometry(Vc=Vc, topo=topo, dev=dev, allowed=interior & ~self.constraints.forbidden[src],
                      clear=self._clear_of_cuts(Vc, cut_vertex), adj=neighbours(topo.E, n))
        self._geo = (st, g)
        return g

    def _boundary_pred(self, g: _Geometry, src: np.ndarray) -> np.ndarray:
        """The Dijkstra predecessors toward the input's own boundary, through vertices clear of earlier cuts;
        once per state."""
        if g.pred is None:
            sources = np.flatnonzero(self.input_boundary[src] & ~self.constraints.forbidden[src] & g.clear)
            _, g.pred = boundary_paths(g.Vc, g.topo.E, g.topo.boundary_edge, g.topo.boundary_vertex, sources,
                                       g.allowed & g.clear, self.constraints.edge_weight[src])
        return g.pred

    def _clear_of_cuts(self, Vc: np.ndarray, cut_vertex: np.ndarray) -> np.ndarray:
        """(n,) bool: vertices farther than ``clearance_rel`` from every vertex on an earlier cut's sides."""
        if not cut_vertex.any():
            return np.ones(len(Vc), dtype=bool)
        d, _ = cKDTree(Vc[cut_vertex]).query(Vc, distance_upper_bound=self.cut.clearance_rel * self.diag)
        return ~np.isfinite(d)
