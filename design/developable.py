"""Projection of a folded shape onto the developable shapes near it: every interior vertex's angle sum = 2 pi.

The paper's weak form (flatten/fold with E_rgd) leaves edge mismatches of several percent. A pattern and folded
shape that are isometric face by face need the folded shape to be intrinsically flat; then its layout in the plane
(design.layout) is exact. This module finds the nearest such shape by Gauss-Newton steps of least (mass-weighted)
norm on the constraints c_v(X) = theta_v(X) - 2 pi:

    dX = -W^-1 J^T (J W^-1 J^T + mu I)^-1 c

J is sparse (one row per constrained vertex, its one-ring's coordinates), J W^-1 J^T has the two-ring pattern and is
factored at each step. Holes (from interior cuts) add three rows each, the rotation and translation holonomy
around the hole (:class:`HoleHolonomy`), so the pattern's boundary around the hole closes in the plane and the
layout (design.layout) is exact across it.

With ``glue`` (design.flatten: a slit closed in the pattern, open in the fold) the vertices glued together are one
pattern vertex, and the angle sum constrained is theirs together: the corners of both sides of the slit at a
vertex close up to 2 pi, as they do in the pattern. And the two sides of each glued edge keep one length, the
pattern's: a row (|d_1|^2 - |d_2|^2) / (2 L^2) for each pair, L their length at the start. Without those rows the
sides of a slit drift apart in length, and the layout (one pattern edge for both) breaks there: on the face one
slit's layout was 0.78 off, all of it on the slit (commit 3d1d504, 2026-12-14).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from design.angle_sums import corner_angles
from design.cholesky import factor_again
from design.damping import StepDamping, Trial, damped_step
from design.frames import vertex_areas
from design.topology import topology

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ProjectionResult:
    X: np.ndarray
    iterations: int
    max_defect_rad: float
    initial_max_defect_rad: float
    converged: bool


def _corner_gradients(X: np.ndarray, F: np.ndarray):
    """Corner angles (m, 3) and their gradients: G[k, j, r] (m, 3, 3, 3) = d angle(k, j) / d X[F[k, r]]."""
    P = X[F]
    ang = np.empty(F.shape)
    G = np.zeros((len(F), 3, 3, 3))
    for j in range(3):
        a, b = (j + 1) % 3, (j + 2) % 3
        e1 = P[:, a] - P[:, j]
        e2 = P[:, b] - P[:, j]
        cr = np.cross(e1, e2)
        s = np.linalg.norm(cr, axis=1)
        ang[:, j] = np.arctan2(s, (e1 * e2).sum(1))
        nrm = cr / np.maximum(s, 1e-300)[:, None]
        ga = -np.cross(nrm, e1) / (e1 * e1).sum(1)[:, None]
        gb = -np.cross(e2, nrm) / (e2 * e2).sum(1)[:, None]
        G[:, j, a] = ga
        G[:, j, b] = gb
        G[:, j, j] = -(ga + gb)
    return ang, G


class HoleHolonomy:
    """The three conditions for a hole's boundary to close in the plane: rotation and translation holonomy.

    Walking a hole's boundary loop v_0 .. v_{k-1} in the layout, the heading turns by t_j = pi - theta_j at v_j,
    theta_j its surface angle (the same in 2D and 3D for an isometric pair), and edge i has its 3D length l_i.
    The loop closes iff sum_j t_j = T (a whole turn: -2 pi or 2 pi by orientation) and
    sum_i l_i exp(i phi_i) = 0 with phi_i = t_1 + ... + t_i; the second is divided by the loop's starting
    perimeter so all rows are dimensionless. Nothing more is asked of the hole's 3D shape: a slit may stay closed
    in 3D (its sides touching) while it opens into a lens in the pattern, which is how an interior cut absorbs
    an angle excess (paper 4.1). Filling the hole with virtual faces instead would ask one condition per hole
    vertex, and the fan of a closed slit is degenerate.
    """

    def __init__(self, F: np.ndarray, loops: list[np.ndarray], X0: np.ndarray):
        self.F = np.asarray(F, dtype=np.int64)
        self.loops = [np.asarray(lp, dtype=np.int64) for lp in loops]
        flat = self.F.ravel()
        self._order = np.argsort(flat, kind="stable")
        self._sorted = flat[self._order]
        ang = corner_angles(X0, self.F)
        self.target, self.perimeter = [], []
        for lp in self.loops:
            t = np.pi - self._theta(lp, ang)
            self.target.append(2 * np.pi * (1.0 if t.sum() > 0 else -1.0))
            nxt = np.roll(lp, -1)
            self.perimeter.append(float(np.linalg.norm(X0[nxt] - X0[lp], axis=1).sum()))

    def __len__(self):
        return 3 * len(self.loops)

    def _corners(self, v: int) -> np.ndarray:
        a, b = np.searchsorted(self._sorted, [v, v + 1])
        return self._order[a:b]  # flat indices k * 3 + j of the corners at v

    def _theta(self, lp, ang):
        flat = ang.ravel()
        return np.array([flat[self._corners(int(v))].sum() for v in lp])

    def values_and_rows(self, X: np.ndarray, ang: np.ndarray, G: np.ndarray | None, n: int):
        """(3h,) residuals, and with G (corner gradients) the (3h, 3n) Jacobian as COO triples."""
        vals, ri, ci, data = [], [], [], []
        for h, lp in enumerate(self.loops):
            t = np.pi - self._theta(lp, ang)
            nxt = np.roll(lp, -1)
            d = X[nxt] - X[lp]
            ell = np.linalg.norm(d, axis=1)
            phi = np.concatenate([[0.0], np.cumsum(t[1:])])  # heading of edge i (v_i -> v_i+1)
            cphi, sphi = np.cos(phi), np.sin(phi)
            per = self.perimeter[h]
            vals += [t.sum() - self.target[h], float((ell * cphi).sum()) / per, float((ell * sphi).sum()) / per]
            if G is None:
                continue
            # d/d theta_j: rotation -1 for every j; closure through phi_i, i >= j >= 1
            S = np.concatenate([np.cumsum((ell * sphi)[::-1])[::-1], [0.0]])
            C = np.concatenate([np.cumsum((ell * cphi)[::-1])[::-1], [0.0]])
            dth = np.zeros((3, len(lp)))
            dth[0] = -1.0
            dth[1, 1:] = S[1:len(lp)] / per
            dth[2, 1:] = -C[1:len(lp)] / per
            rows = 3 * h + np.arange(3)
            for j, v in enumerate(lp):
                cs = self._corners(int(v))
                k, jj = cs // 3, cs % 3
                g = G[k, jj]  # (c, 3 vertices, 3 coords)
                cols = 3 * self.F[k][:, :, None] + np.arange(3)
                for r in range(3):
                    if dth[r, j] != 0.0:
                        ri.append(np.full(g.size, rows[r]))
                        ci.append(cols.ravel())
                        data.append(dth[r, j] * g.ravel())
            # d/d l_i: closure rows, l_i = |x_{i+1} - x_i|
            u = d / np.maximum(ell, 1e-300)[:, None]
            for r, w in ((1, cphi / per), (2, sphi / per)):
                for sign, verts in ((1.0, nxt), (-1.0, lp)):
                    ri.append(np.full(3 * len(lp), rows[r]))
                    ci.append((3 * verts[:, None] + np.arange(3)).ravel())
                    data.append((sign * w[:, None] * u).ravel())
        if G is None:
            return np.array(vals), None
        return np.array(vals), (np.concatenate(ri), np.concatenate(ci), np.concatenate(data))


class AngleSumConstraints:
    """theta_v(X) - 2 pi for the interior vertices of F, and its sparse Jacobian; with ``holes`` (and X0, which
    fixes their orientation), each hole's holonomy rows (:class:`HoleHolonomy`) follow."""

    def __init__(self, F: np.ndarray, n: int, holes: list[np.ndarray] | None = None, X0: np.ndarray | None = None,
                 glue: np.ndarray | None = None):
        self.F = np.asarray(F, dtype=np.int64)
        self.n = n
        # the corners' vertices as the pattern sees them: glued ones are one vertex (module docstring)
        self.Fg = self.F if glue is None else np.asarray(glue, dtype=np.int64)[self.F]
        self.ng = n if glue is None else int(np.max(glue)) + 1
        topo = topology(self.Fg, self.ng)
        self.vertices = np.flatnonzero(~topo.boundary_vertex & (np.bincount(self.Fg.ravel(), minlength=self.ng) > 0))
        self.row = -np.ones(self.ng, dtype=np.int64)
        self.row[self.vertices] = np.arange(len(self.vertices))
        self.holes = HoleHolonomy(F, holes, X0) if holes else None
        self.pairs = _glued_edge_pairs(self.F, n, glue) if glue is not None else np.zeros((0, 4), dtype=np.int64)
        if len(self.pairs):
            if X0 is None:
                raise ValueError("glued edge pairs need X0, the shape their lengths are taken from")
            Xs = np.asarray(X0, dtype=np.float64)
            self.pair_L2 = ((Xs[self.pairs[:, 0]] - Xs[self.pairs[:, 1]]) ** 2).sum(1)
        self.rows = len(self.vertices) + (len(self.holes) if self.holes else 0) + len(self.pairs)

    def values(self, X: np.ndarray) -> np.ndarray:
        ang = corner_angles(X, self.F)
        theta = np.bincount(self.Fg.ravel(), weights=ang.ravel(), minlength=self.ng)
        c = theta[self.vertices] - 2 * np.pi
        if self.holes:
            c = np.concatenate([c, self.holes.values_and_rows(X, ang, None, self.n)[0]])
        if len(self.pairs):
            c = np.concatenate([c, self._pair_rows(X)[0]])
        return c

    def _pair_rows(self, X: np.ndarray):
        """The glued edge pairs' length rows (module docstring) and their Jacobian entries (rows from 0)."""
        a, b, a2, b2 = self.pairs.T
        d1, d2 = X[a] - X[b], X[a2] - X[b2]
        scale = 1.0 / self.pair_L2
        vals = 0.5 * ((d1 * d1).sum(1) - (d2 * d2).sum(1)) * scale
        k = len(self.pairs)
        rows = np.repeat(np.arange(k), 12)
        cols = (3 * np.column_stack([a, b, a2, b2])[:, :, None] + np.arange(3)).reshape(k, 12).ravel()
        data = (np.stack([d1, -d1, -d2, d2], axis=1) * scale[:, None, None]).ravel()
        return vals, (rows, cols, data)

    def jacobian(self, X: np.ndarray) -> tuple[np.ndarray, sp.csr_matrix]:
        ang, G = _corner_gradients(X, self.F)
        theta = np.bincount(self.Fg.ravel(), weights=ang.ravel(), minlength=self.ng)
        c = theta[self.vertices] - 2 * np.pi
        m = len(self.F)
        r = self.row[self.Fg]  # (m, 3) constraint row of each corner's vertex
        rows = np.broadcast_to(r[:, :, None, None], (m, 3, 3, 3))
        cols = 3 * self.F[:, None, :, None] + np.arange(3)[None, None, None, :]
        cols = np.broadcast_to(cols, (m, 3, 3, 3))
        keep = rows >= 0
        ri, ci, data = rows[keep], cols[keep], G[keep]
        if self.holes:
            hv, (hr, hc, hd) = self.holes.values_and_rows(X, ang, G, self.n)
            c = np.concatenate([c, hv])
            ri, ci, data = (np.concatenate([ri, hr + len(self.vertices)]), np.concatenate([ci, hc]),
                            np.concatenate([data, hd]))
        if len(self.pairs):
            pv, (pr, pc, pd) = self._pair_rows(X)
            c = np.concatenate([c, pv])
            off = self.rows - len(self.pairs)
            ri, ci, data = np.concatenate([ri, pr + off]), np.concatenate([ci, pc]), np.concatenate([data, pd])
        J = sp.csr_matrix((data, (ri, ci)), shape=(self.rows, 3 * self.n))
        return c, J


def _glued_edge_pairs(F: np.ndarray, n: int, glue: np.ndarray) -> np.ndarray:
    """(k, 4) int: (a, b, a2, b2) for every two edges a-b and a2-b2 whose glued ends are the same pattern edge."""
    E = topology(F, n).E
    g = np.asarray(glue, dtype=np.int64)
    ga, gb = g[E[:, 0]], g[E[:, 1]]
    swap = ga > gb
    a = np.where(swap, E[:, 1], E[:, 0])  # each edge from its smaller pattern end
    b = np.where(swap, E[:, 0], E[:, 1])
    key = np.minimum(ga, gb) * (int(g.max()) + 1) + np.maximum(ga, gb)
    order = np.argsort(key, kind="stable")
    ks = key[order]
    dup = np.flatnonzero(ks[1:] == ks[:-1])  # a slit edge has exactly two copies
    e1, e2 = order[dup], order[dup + 1]
    return np.column_stack([a[e1], b[e1], a[e2], b[e2]]).astype(np.int64)


class _ProjectionStep:
    """One Gauss-Newton step of the projection at X: dX = -W^-1 J^T (J W^-1 J^T + mu s I)^-1 c, s the mean
    diagonal of J W^-1 J^T; a try is accepted when it lowers the residual norm."""

    def __init__(self, cons: AngleSumConstraints, X: np.ndarray, c: np.ndarray, J: sp.csr_matrix,
                 winv: np.ndarray):
        self.cons, self.X, self.c = cons, X, c
        self.JW = J.multiply(winv[None, :]).tocsr()
        self.A = (self.JW @ J.T).tocsr()
        self.scale = float(self.A.diagonal().mean()) if self.A.shape[0] else 1.0
        self.norm0 = float(np.linalg.norm(c))
        self.factor = None  # one symbolic analysis for every try of the step

    def attempt(self, mu: float) -> Trial[np.ndarray]:
        H = self.A + sp.identity(self.A.shape[0]) * (mu * self.scale)
        self.factor = factor_again(self.factor, H)
        y = self.factor.solve(self.c)
        Xn = self.X - (self.JW.T @ y).reshape(len(self.X), 3)
        return Trial(Xn, accepted=bool(np.linalg.norm(self.cons.values(Xn)) < self.norm0))


def project_developable(X0: np.ndarray, F: np.ndarray, holes: list[np.ndarray] | None = None,
                        tol_rad: float = 1e-11, max_iterations: int = 40, progress=None,
                        stagnation_steps: int = 3, glue: np.ndarray | None = None) -> ProjectionResult:
    """Nearest (in the mass-weighted norm) shape to X0 whose constrained angle sums are 2 pi, by Gauss-Newton.

    Parameters
    ----------
    X0 : (n, 3) float
    F : (m, 3) int
    holes : list of (k,) int, optional
        The boundary loops of holes (interior cuts), each in order; their holonomy is constrained too.
    tol_rad : float
        Stop when the largest angle defect is below this.
    stagnation_steps : int
        Stop when the largest defect has not dropped by 10 % in this many steps.
    glue : (n,) int, optional
        The pattern vertex of each vertex (module docstring). The holes of glued slits need no holonomy rows:
        their glued angle sums close them; only the other holes get them.
    """
    n = len(X0)
    if glue is not None and holes:
        count = np.bincount(glue)[glue]
        holes = [h for h in holes if (count[h] > 1).sum() < len(h) - 2]  # a glued slit: all but its tips
    cons = AngleSumConstraints(F, n, holes=holes or None, X0=np.asarray(X0, dtype=np.float64), glue=glue)
    X = np.asarray(X0, dtype=np.float64).copy()
    w = vertex_areas(X, F)
    w = np.where(w > 0, w / w[w > 0].mean(), 1.0)
    winv = np.repeat(1.0 / w, 3)
    c, J = cons.jacobian(X)
    first = float(np.abs(c).max()) if len(c) else 0.0
    it = 0
    # the first step's damping (relative to the matrix's mean diagonal): from 1e-8 the first step failed six times
    # on the mediapipe face (each failure a factorization), and from 1e-4 the saddle and the petal strip take
    # their full steps all the same. Levenberg-Marquardt on the constraint residual: the damping is divided by 4
    # after a step that lowers the residual norm, multiplied by 8 after one that does not
    damping = StepDamping(mu=1e-4, shrink=4.0, grow=8.0)
    history = []
    for it in range(1, max_iterations + 1):
        cmax = float(np.abs(c).max()) if len(c) else 0.0
        if cmax <= tol_rad:
            it -= 1
            break
        history.append(cmax)
        k = stagnation_steps
        if len(history) > k and min(history[-k:]) > 0.9 * min(history[:-k]):
            log.info("developable projection stagnates at max defect %.3g rad", cmax)
            break  # a local minimum of the residual: design.isometric_fold finishes from here
        step = _ProjectionStep(cons, X, c, J, winv)
        Xn = damped_step(step.attempt, damping, max_tries=12)
        if Xn is None:
            log.warning("developable projection stalled at max defect %.3g rad", cmax)
            break
        X = Xn
        c, J = cons.jacobian(X)
        if progress:
            progress("isometry", None, f"step {it}: largest angle defect {float(np.abs(c).max()):.2e} rad")
    cmax = float(np.abs(c).max()) if len(c) else 0.0
    return ProjectionResult(X=X, iterations=it, max_defect_rad=cmax, initial_max_defect_rad=first,
                            converged=cmax <= tol_rad * 10)
