"""A solved design's neighbour: the exact design of a changed mesh, warm-started from the design before, and its
figures. What every round of an outer loop (design.rounds) does after applying its proposal.

:meth:`Resolver.solve` takes the changed mesh (faces F on vertices that map to the input by ``source``: a cut mesh
has copies of the vertices along its cuts) and the previous pair carried onto it, then runs a short flattening of
the input geometry, a short inner loop (design.optimize.inner_loop) and the exactification (design.exactify).
With ``SolveOptions.screen`` the inner loop's patterns are checked for overlap as they come: the solve stops at
the first whose overlap has not shrunk since the one before, and returns that weak pair unexactified when it still
overlaps (the exactification is the costliest step, and an exact pattern overlapped exactly where the weak one
did in every round measured: benchmarks/results_cuts.md, commit 445390d).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from design.closest_point import ClosestPoint
from design.cuts import hole_loops
from design.exactify import ExactifyResult, ExactMethod, SolveOptions, exactify
from design.flatten import Flattener
from design.hausdorff import vertex_errors
from design.lscm import lscm
from design.mesh import Mesh
from design.optimize import DesignParameters, inner_loop
from design.overlap import Overlap, pattern_overlaps
from design.pair_metrics import PairMetrics, pair_metrics
from design.topology import topology


@dataclass(frozen=True, eq=False)
class Resolved:
    """A solve's pair: exactified (``exact``), or screened (``screened``, the weak pattern's overlap)."""

    P: np.ndarray
    X: np.ndarray
    exact: ExactifyResult | None = None
    screened: Overlap | None = None

    @property
    def method(self) -> ExactMethod | None:
        return None if self.exact is None else self.exact.method

    def record(self, solve_s: float) -> dict:
        """The report's ``solve`` entry of a round: how the pair was made, and the steps' seconds."""
        if self.exact is None:
            return dict(method="screened", solve_s=solve_s)
        info = self.exact.info()
        return dict(method=info["method"], solve_s=solve_s,
                    **{k: v for k, v in info.items() if k.endswith("_s") or k == "joint_max_error"})


class _OverlapScreen:
    """inner_loop's ``stop``: True at the first pattern that overlaps in no fewer face pairs than the one before
    (a screened round ends there). Of 99 screened rounds on the face, the saddle and the head, none whose overlap
    stopped shrinking was free of it at the end, while three on the saddle whose overlap shrank were
    (benchmarks/results_cuts.md, commit d23039c)."""

    def __init__(self, F: np.ndarray):
        self.F = F
        self.seen: list[tuple[np.ndarray, Overlap]] = []

    def __call__(self, P: np.ndarray) -> bool:
        ov = pattern_overlaps(P, self.F)
        before = self.seen[-1][1] if self.seen else None
        self.seen.append((P, ov))
        return len(ov.pairs) > 0 and before is not None and len(ov.pairs) >= len(before.pairs)

    def overlap_of(self, P: np.ndarray) -> Overlap:
        ov = next((o for p, o in self.seen if p is P), None)
        return pattern_overlaps(P, self.F) if ov is None else ov


class Resolver:
    """Warm-started exact designs of changed versions of one input mesh, and their figures."""

    def __init__(self, mesh: Mesh, tree: ClosestPoint | None = None):
        self.mesh = mesh
        self.tree = tree or ClosestPoint(mesh.V, mesh.F)
        self.input_boundary = topology(mesh.F, len(mesh.V)).boundary_vertex

    def solve(self, F: np.ndarray, source: np.ndarray, P0: np.ndarray | None, X0: np.ndarray,
              params: DesignParameters, options: SolveOptions = SolveOptions()) -> Resolved:
        """The exact design of the mesh (F, source) from the pattern P0 (None: start from LSCM) and the folded
        shape X0, each (n, 2) and (n, 3) on F's vertices.

        Raises
        ------
        ValueError, numpy.linalg.LinAlgError
            A degenerate fold (a factorization failed).
        """
        Vc = self.mesh.V[source]
        if P0 is None:  # no trustworthy warm pattern (the previous design was not isometric): start from LSCM
            P0 = lscm(Vc, F)  # glued slits: the flattening reads one side's positions
        P1, _ = Flattener(Vc, F, options.glue).run(P0, params.flatten_iterations)
        screen = _OverlapScreen(F) if options.screen else None
        _, Xb, Pb, _ = inner_loop(Vc, F, Vc, P1, params, glue=options.glue, stop=screen)
        if screen is not None:
            ov = screen.overlap_of(Pb)
            if len(ov.pairs):
                return Resolved(P=Pb, X=Xb, screened=ov)
        holes = hole_loops(F, len(source), self.input_boundary[source])
        ex = exactify(Pb, Xb, F, self.tree, params, holes=holes or None, options=options)
        return Resolved(P=ex.P, X=ex.X, exact=ex)

    def measure(self, P: np.ndarray, X: np.ndarray, F: np.ndarray, source: np.ndarray, samples: int,
                overlap: Overlap | None = None) -> tuple[PairMetrics, float]:
        """The pair's figures against the input (``samples`` Hausdorff samples a surface), and its largest
        vertex error (distance to the input surface, model units)."""
        m = pair_metrics(P, X, F, self.mesh, source, self.tree, samples, overlap=overlap)
        return m, float(vertex_errors(X, self.tree).max())
