"""Simplification of a mesh that has more faces than the design is made of (``fab design --max-faces``).

A scan or subdivision mesh of 10^5 - 10^6 faces is not a pattern anyone can print: panels far smaller than the
hinges (1-3 mm wide, calibration-notes.md) leave no panel to print, and the fold angles of so many hinges fall
below the fold law's intercept (0.46 rad), the smallest fold a hinge makes. It is also where the exactification
stops working: on sub_mountain_loop1 (202k faces, one Loop subdivision, nearly flat at most vertices) the
angle-sum projection stagnates at 5e-3 rad and no finisher reaches 1e-3 (benchmarks/results_design.md), while the
same surface simplified to 25k or 35k faces is made exact (isometry below 1e-9) in 61 or 89 s (commit
b082fc7, 2026-12-14).

libigl's ``decimate`` (libigl is already a dependency for closest points) collapses the shortest edge to its
midpoint until the face budget is met. Its triangles stay well shaped (on the mountain at 25k faces: smallest
corner 0.8 degrees, 1st percentile 27 degrees), where quadric error collapse (``igl.qslim``) leaves slivers
(1st percentile 9 degrees) that the finishers of design.exactify pay for. The result goes through the same checks
as any input (design.intake.clean), and its Hausdorff distance to the original is measured, so the report says
what the simplification cost.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from design.closest_point import ClosestPoint
from design.errors import DesignError
from design.hausdorff import hausdorff
from design.intake import clean
from design.mesh import Mesh
from design.topology import boundary_loops

log = logging.getLogger(__name__)

METHOD = "shortest edge collapse to the midpoint (libigl decimate)"


@dataclass(frozen=True)
class SimplifyReport:
    from_vertices: int
    from_faces: int
    vertices: int
    faces: int
    method: str
    hausdorff: dict          # the simplified mesh against the original (design.hausdorff figures)

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def simplify(mesh: Mesh, max_faces: int, source: str = "mesh", samples: int = 20000,
             tree: ClosestPoint | None = None) -> tuple[Mesh, SimplifyReport]:
    """``mesh`` with at most ``max_faces`` faces, still one open two-manifold with as many boundary loops.

    ``tree``: closest points on ``mesh``, when the caller measures against it too (built here otherwise).

    Raises
    ------
    DesignError
        When ``max_faces`` is too small to keep a surface, or the simplified mesh fails the intake checks.
    """
    import igl

    if max_faces < 4:
        raise DesignError(f"--max-faces must be at least 4 (or 0 to keep every face), got {max_faces}")
    if len(mesh.F) <= max_faces:
        raise ValueError("simplify() called on a mesh within its face budget")
    loops = len(boundary_loops(mesh.F, len(mesh.V)))
    U, G, _, _ = igl.decimate(np.asarray(mesh.V, dtype=np.float64), np.asarray(mesh.F, dtype=np.int32), max_faces)
    G = np.asarray(G, dtype=np.int64)
    if len(G) > max_faces:
        raise DesignError(f"{source}: cannot simplify to {max_faces} faces (stopped at {len(G)}); "
                          f"give a larger --max-faces")
    try:
        out, _ = clean(np.asarray(U), G, source=f"{source} simplified to {max_faces} faces")
    except DesignError as exc:
        raise DesignError(f"{exc}; give a larger --max-faces, or 0 to keep every face") from None
    got = len(boundary_loops(out.F, len(out.V)))
    if got != loops:
        raise DesignError(f"{source}: simplified to {max_faces} faces it has {got} boundary loops instead of {loops}; "
                          f"give a larger --max-faces, or 0 to keep every face")
    h = hausdorff(out.V, out.F, mesh.V, mesh.F, samples=samples, tree_b=tree)
    log.info("simplified %d -> %d faces, Hausdorff to the original mean %.3g %% max %.3g %% of the diagonal",
             len(mesh.F), len(out.F), 100 * h.mean_rel, 100 * h.max_rel)
    return out, SimplifyReport(int(len(mesh.V)), int(len(mesh.F)), int(len(out.V)), int(len(out.F)), METHOD,
                               h.as_dict())
