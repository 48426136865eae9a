"""A pattern and folded shape made of flat panels whose hinges fold only by angles the printer can make.

The printer folds a hinge by 0 (no gap: a rigid hinge) or by an angle in [alpha_min, alpha_max] (the calibrated
law's range); between the two lies a dead band no width reaches (../shared/docs/printable-design.md). Given an
isometric pair (pattern P, folded shape X) on faces F, a set of *rigid* hinges and the band, this module finds
the isometric pair nearest the target surface in which

- every edge has the same length in P and X (the pair stays exactly isometric),
- the two faces at a rigid hinge are coplanar: one flat panel,
- every other hinge folds by at least ``alpha_min_rad`` and at most ``alpha_max_rad``.

The unknowns are X (n, 3) and P (n, 2) together, as in design.joint_isometry. The residual rows are:

- edge rows ``(|x_i - x_j|^2 - |p_i - p_j|^2) / L_e^2``;
- a coplanarity row per rigid hinge, the volume of the tetrahedron of its four vertices (a, b on the hinge, c
  and d across it) over ``|b - a| h_c h_d`` (the heights of c and d over the hinge in the pattern), which is
  sin(theta) to first order. The far diagonal's length would also fix theta = 0, but only to second order
  (|cd|^2 changes as theta^2), so Levenberg-Marquardt crawls on it as on the angle sums of nearly flat vertices;
- a band row per hinge folding by less than ``alpha_min_rad`` (or more than ``alpha_max_rad``), ``w_band (|theta|
  - target)``: the target is the nearer end of the band, ``alpha_min_rad`` or 0 (a hinge pushed to 0 is made rigid
  by the caller, design.printable);
- pull rows toward the target surface, point to plane at every vertex (its closest point on the target, refreshed
  every step), and a tenth of that point to point, weighted by ``w_pull``; they fade to zero for the last steps
  so that the pair ends exact.

The step is Levenberg-Marquardt with Marquardt's diagonal scaling on the normal equations (unknowns 5n: this is
for the coarse meshes a printable design is made of, hundreds to a few thousand faces); a step that flips a
pattern face is refused.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from design.cholesky import factor_again
from design.closest_point import ClosestPoint
from design.damping import StepDamping, Trial, damped_step, per_vertex_scaling
from design.joint_isometry import JointResult
from design.metrics import signed_areas_2d
from design.topology import Topology, topology

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class HingeFrame:
    """The interior edges of a mesh as hinges: for hinge k, vertices a, b on it (as it runs in face f1), c across
    it in f1 and d in f2."""

    edge: np.ndarray   # (h,) edge index into Topology.E
    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray
    f1: np.ndarray
    f2: np.ndarray

    @classmethod
    def of(cls, F: np.ndarray, topo: Topology) -> "HingeFrame":
        inner = np.flatnonzero(topo.EF[:, 1] >= 0)
        f1, s1 = topo.EF[inner, 0], topo.EF_side[inner, 0]
        f2, s2 = topo.EF[inner, 1], topo.EF_side[inner, 1]
        return cls(edge=inner, a=F[f1, s1], b=F[f1, (s1 + 1) % 3], c=F[f1, (s1 + 2) % 3], d=F[f2, (s2 + 2) % 3],
                   f1=f1, f2=f2)

    def angles(self, X: np.ndarray) -> np.ndarray:
        """Signed fold angle of every hinge (docs/bundle-format.md: positive is a valley seen from the front)."""
        return dihedral(X[self.a], X[self.b], X[self.c], X[self.d])


def cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (k, 3) arrays: np.cross's result without its axis handling, which cost more than
    the products on the hinge selection's small arrays (a third of panel_fold's row building)."""
    out = np.empty(np.broadcast_shapes(u.shape, v.shape))
    out[..., 0] = u[..., 1] * v[..., 2] - u[..., 2] * v[..., 1]
    out[..., 1] = u[..., 2] * v[..., 0] - u[..., 0] * v[..., 2]
    out[..., 2] = u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]
    return out


def dihedral(xa, xb, xc, xd) -> np.ndarray:
    """Signed angle between the normals of (a, b, c) and (b, a, d), about the edge a -> b (bundle convention)."""
    e = xb - xa
    n1 = cross(e, xc - xa)
    n2 = cross(xd - xa, e)
    n1 /= np.maximum(np.linalg.norm(n1, axis=-1, keepdims=True), 1e-300)
    n2 /= np.maximum(np.linalg.norm(n2, axis=-1, keepdims=True), 1e-300)
    e = e / np.maximum(np.linalg.norm(e, axis=-1, keepdims=True), 1e-300)
    return np.arctan2((cross(n2, n1) * e).sum(-1), (n1 * n2).sum(-1))


def dihedral_gradient(xa, xb, xc, xd) -> np.ndarray:
    """(h, 4, 3) gradient of :func:`dihedral` with respect to a, b, c, d (the usual closed form: c and d move
    along their face normals over their heights; a and b carry the rest by the projections along the edge)."""
    e = xb - xa
    le = np.linalg.norm(e, axis=-1)
    eu = e / le[:, None]
    n1 = cross(e, xc - xa)
    n2 = cross(xd - xa, e)
    A1 = np.linalg.norm(n1, axis=-1)   # twice the areas
    A2 = np.linalg.norm(n2, axis=-1)
    n1 = n1 / A1[:, None]
    n2 = n2 / A2[:, None]
    # heights of c and d over the edge: A / le; d theta / d c = n1 / h_c (the valley sign of the convention)
    gc = n1 * (le / A1)[:, None]
    gd = n2 * (le / A2)[:, None]
    # projections of c, d along the edge (fractions from a)
    tc = ((xc - xa) * eu).sum(-1) / le
    td = ((xd - xa) * eu).sum(-1) / le
    ga = -(1 - tc)[:, None] * gc - (1 - td)[:, None] * gd
    gb = -tc[:, None] * gc - td[:, None] * gd
    return np.stack([ga, gb, gc, gd], axis=1)


@dataclass(frozen=True)
class PanelFoldResult(JointResult):
    """The isometric pair (a :class:`design.joint_isometry.JointResult`) and how well it folds as printed."""

    rigid_angle_max: float     # largest |theta| over the rigid hinges (rad)
    band_violations: int       # non-rigid hinges left outside [alpha_min, alpha_max]


def panel_fold(X0: np.ndarray, P0: np.ndarray, F: np.ndarray, rigid: np.ndarray, alpha_min_rad: float,
               alpha_max_rad: float, target: ClosestPoint | None = None, w_pull: float = 1.0,
               w_band: float = 1.0, iterations: int = 60, exact_iterations: int = 40, tol: float = 1e-10,
               frame: HingeFrame | None = None, debug: bool = False, sign: np.ndarray | None = None,
               zero_ok: bool = True, push: np.ndarray | None = None,
               keep_area: float | None = None) -> PanelFoldResult:
    """The printable isometric pair nearest ``(X0, P0)`` and the ``target`` surface (module docstring).

    Parameters
    ----------
    X0 : (n, 3) folded shape, P0 : (n, 2) pattern, F : (m, 3) faces; a near-isometric pair.
    rigid : (h,) bool over ``frame``'s hinges (the mesh's interior edges in Topology order).
    alpha_min_rad, alpha_max_rad : the fold range of a printed hinge.
    target : closest points on the surface to approximate (None: no pull).
    w_pull, w_band : weights of the pull rows (per vertex) and the band rows, against edge rows of weight 1.
    iterations : steps with the pull on; exact_iterations : steps without it, until ``tol``.
    keep_area : with a value k in (0, 1), a face whose pattern area falls below k times its area in ``P0`` gets a
        row that pushes it back (a panel squeezed to a sliver cannot carry its hinges' gaps).

    Returns
    -------
    PanelFoldResult
    """
    n = len(X0)
    F = np.asarray(F, dtype=np.int64)
    topo = topology(F, n)
    fr = frame or HingeFrame.of(F, topo)
    rigid = np.asarray(rigid, dtype=bool)
    # the far diagonal of every rigid hinge is held as an edge: with the coplanarity row (zero at 0 and at pi)
    # it tells a flat panel from one folded shut
    E = np.vstack([topo.E, np.column_stack([fr.c[rigid], fr.d[rigid]])])
    X = np.asarray(X0, dtype=np.float64).copy()
    P = np.asarray(P0, dtype=np.float64)[:, :2].copy()
    L2 = ((P[E[:, 0]] - P[E[:, 1]]) ** 2).sum(1)
    ra, rb, rc, rd = fr.a[rigid], fr.b[rigid], fr.c[rigid], fr.d[rigid]
    # the coplanarity rows' scale, from the start's pattern: |e| h_c h_d
    P3 = np.column_stack([P, np.zeros(n)])
    le = np.linalg.norm(P3[rb] - P3[ra], axis=1)
    hc = np.abs(cross(P3[rb] - P3[ra], P3[rc] - P3[ra])[:, 2]) / np.maximum(le, 1e-300)
    hd = np.abs(cross(P3[rb] - P3[ra], P3[rd] - P3[ra])[:, 2]) / np.maximum(le, 1e-300)
    vscale = np.maximum(le * hc * hd, 1e-300)
    free = ~rigid
    banded = free if push is None else free & np.asarray(push, dtype=bool)
    size = 5 * n
    ok0 = signed_areas_2d(P, F) > 0
    area_floor = None if keep_area is None else keep_area * np.abs(signed_areas_2d(P, F))
    diag_len = float(np.linalg.norm(np.ptp(X, axis=0))) or 1.0

    def rows(X, P, pull, jacobian=True):
        """The residual r and the Jacobian J (sparse; None without ``jacobian``) at (X, P); ``pull`` scales the
        pull rows (0: none)."""
        blocks_r, blocks_J = [], []
        # edges
        dx = X[E[:, 0]] - X[E[:, 1]]
        dp = P[E[:, 0]] - P[E[:, 1]]
        r_e = ((dx * dx).sum(1) - (dp * dp).sum(1)) / L2
        k = len(E)
        ri = np.repeat(np.arange(k), 10)
        ci = np.column_stack([3 * E[:, 0], 3 * E[:, 0] + 1, 3 * E[:, 0] + 2, 3 * E[:, 1], 3 * E[:, 1] + 1,
                              3 * E[:, 1] + 2, 3 * n + 2 * E[:, 0], 3 * n + 2 * E[:, 0] + 1,
                              3 * n + 2 * E[:, 1], 3 * n + 2 * E[:, 1] + 1]).ravel()
        vi = (np.column_stack([2 * dx, -2 * dx, -2 * dp, 2 * dp]) / L2[:, None]).ravel()
        blocks_r.append(r_e)
        blocks_J.append((ri, ci, vi, k))
        # coplanarity of the rigid hinges
        if len(ra):
            u, v, w = X[rb] - X[ra], X[rc] - X[ra], X[rd] - X[ra]
            vol = (cross(u, v) * w).sum(1)
            gd = cross(u, v)
            gc = cross(w, u)
            gb = cross(v, w)
            ga = -(gb + gc + gd)
            kk = len(ra)
            ri = np.repeat(np.arange(kk), 12)
            ci = np.column_stack([3 * q[:, None] + np.arange(3) for q in (ra, rb, rc, rd)]).ravel()
            vi = (np.column_stack([ga, gb, gc, gd]) / vscale[:, None]).ravel()
            blocks_r.append(vol / vscale)
            blocks_J.append((ri, ci, vi, kk))
        # the band
        th = dihedral(X[fr.a], X[fr.b], X[fr.c], X[fr.d])
        sg = np.where(th >= 0, 1.0, -1.0) if sign is None else np.where(sign == 0, np.where(th >= 0, 1.0, -1.0), sign)
        mag = sg * th
        low = banded & (mag < alpha_min_rad)
        high = banded & (mag > alpha_max_rad)
        tgt = np.where(high, alpha_max_rad,
                       np.where((mag >= 0.5 * alpha_min_rad) | (not zero_ok), alpha_min_rad, 0.0))
        act = np.flatnonzero(low | high)
        if len(act):
            G = dihedral_gradient(X[fr.a[act]], X[fr.b[act]], X[fr.c[act]], X[fr.d[act]])
            sgn = sg[act]
            kk = len(act)
            ri = np.repeat(np.arange(kk), 12)
            ci = np.column_stack([3 * q[act][:, None] + np.arange(3) for q in (fr.a, fr.b, fr.c, fr.d)]).ravel()
            vi = (w_band * sgn[:, None, None] * G).reshape(kk, 12).ravel()
            blocks_r.append(w_band * (mag[act] - tgt[act]))
            blocks_J.append((ri, ci, vi, kk))
        # the faces' areas
        if area_floor is not None:
            A = signed_areas_2d(P, F)
            thin = np.flatnonzero(np.abs(A) < area_floor)
            if len(thin):
                i, j, k3 = F[thin, 0], F[thin, 1], F[thin, 2]
                sgn = np.sign(A[thin])
                s0 = sgn / area_floor[thin]
                # dA/dp for A = ((pj - pi) x (pk - pi)) / 2, cyclic in (i, j, k)
                gi = 0.5 * np.column_stack([P[j, 1] - P[k3, 1], P[k3, 0] - P[j, 0]])
                gj = 0.5 * np.column_stack([P[k3, 1] - P[i, 1], P[i, 0] - P[k3, 0]])
                gk = 0.5 * np.column_stack([P[i, 1] - P[j, 1], P[j, 0] - P[i, 0]])
                kk = len(thin)
                ri = np.repeat(np.arange(kk), 6)
                ci = np.column_stack([3 * n + 2 * q[:, None] + np.arange(2) for q in (i, j, k3)]).ravel()
                vi = (np.column_stack([gi, gj, gk]) * s0[:, None]).ravel()
                blocks_r.append(np.abs(A[thin]) / area_floor[thin] - 1.0)
                blocks_J.append((ri, ci, vi, kk))
        # the pull
        if pull > 0 and target is not None:
            _, C, face = target.query(X)
            nrm = target.face_normal[face]
            wp = pull / diag_len
            ri = np.repeat(np.arange(n), 3)
            ci = (3 * np.arange(n)[:, None] + np.arange(3)).ravel()
            blocks_r.append(wp * ((X - C) * nrm).sum(1))
            blocks_J.append((ri, ci, (wp * nrm).ravel(), n))
            ri = np.arange(3 * n)
            blocks_r.append(0.1 * wp * (X - C).ravel())
            blocks_J.append((ri, ri.copy(), np.full(3 * n, 0.1 * wp), 3 * n))
        r = np.concatenate(blocks_r)
        if not jacobian:
            return r, None
        off = 0
        R, Cc, Vv = [], [], []
        for ri, ci, vi, kk in blocks_J:
            R.append(ri + off)
            Cc.append(ci)
            Vv.append(vi)
            off += kk
        J = sp.csr_matrix((np.concatenate(Vv), (np.concatenate(R), np.concatenate(Cc))), shape=(off, size))
        return r, J

    def cost(X, P, pull):
        r, _ = rows(X, P, pull, jacobian=False)
        return float(r @ r)

    def run(X, P, steps, pull_of):
        """Levenberg-Marquardt steps (Marquardt's scaling per vertex and side, design.damping's schedule);
        ``pull_of(step)`` is the pull weight at each. Stops once exact (edges and coplanarity) with the pull off,
        or when a step is refused at every damping."""
        damping = StepDamping(mu=1e-4, shrink=3.0, grow=4.0)
        it = 0
        factor = [None]  # one factorization, refactored while the normal matrix keeps its pattern
        for it in range(1, steps + 1):
            pull = pull_of(it)
            r, J = rows(X, P, pull)
            f0 = float(r @ r)
            JT = J.T.tocsr()
            A = JT @ J
            g = JT @ r
            dg = A.diagonal()
            dv = per_vertex_scaling(dg, n, n)
            floor = 1e-12 * float(dv.mean() or 1.0)
            # the upper triangle once per step, every diagonal entry stored (the floor): each damping's trial
            # writes its diagonal in place and refactors
            U = sp.triu(A + sp.diags(np.full(size, floor)), format="csc")
            U.sum_duplicates()
            U.sort_indices()
            diag_at = U.indptr[1:] - 1  # a sorted upper-triangular column ends at its diagonal
            base = U.data[diag_at].copy()

            def attempt(mu, X=X, P=P, U=U, diag_at=diag_at, base=base, g=g, dv=dv, f0=f0, pull=pull):
                U.data[diag_at] = base + mu * dv
                factor[0] = factor_again(factor[0], U, upper_csc=True)
                s = -factor[0].solve(g)
                Xn = X + s[:3 * n].reshape(n, 3)
                Pn = P + s[3 * n:].reshape(n, 2)
                good = (np.isfinite(s).all() and not (ok0 & (signed_areas_2d(Pn, F) <= 0)).any()
                        and cost(Xn, Pn, pull) < f0)
                return Trial((Xn, Pn), good)

            step = damped_step(attempt, damping, max_tries=12)
            if step is not None:
                X, P = step
            if debug:
                log.debug("panel fold step %d: pull %.3f cost %.3e accepted %s mu %.1e err %.2e", it, pull, f0,
                          step is not None, damping.mu, _edge_error(X, P, E))
            if pull == 0 and (_edge_error(X, P, E) <= tol
                              and (not len(ra) or _rigid_max(X, ra, rb, rc, rd) <= 1e-9)):
                break
            if step is None:
                break
        return X, P, it

    # exact first (the constraints of this call from the start given), then the pull with the constraints
    # kept, fading, then exact again; where the pulled pair cannot be made exact, the unpulled exact one stands
    X, P, it0 = run(X, P, exact_iterations, lambda k: 0.0)
    X1, P1 = X, P
    it = it0
    if target is not None and w_pull > 0 and iterations > 0:
        X, P, it1 = run(X, P, iterations, lambda k: w_pull * (1.0 - (k - 1) / iterations))
        X, P, it2 = run(X, P, exact_iterations, lambda k: 0.0)
        it += it1 + it2
        if _edge_error(X, P, E) > max(tol, _edge_error(X1, P1, E)) * 10:
            X, P = X1, P1
    err = _edge_error(X, P, E)
    tha = fr.angles(X)
    th = np.abs(tha) if sign is None else np.where(sign == 0, np.abs(tha), sign * tha)
    rig = float(np.abs(tha)[rigid].max(initial=0.0))
    viol = int((free & ((th < alpha_min_rad * (1 - 1e-6)) | (th > alpha_max_rad * (1 + 1e-6)))).sum())
    return PanelFoldResult(X=X, P=P, iterations=it, max_rel_error=err, rigid_angle_max=rig, band_violations=viol,
                           converged=err <= 1e3 * tol and rig <= 1e-6 and viol == 0)


def _edge_error(X, P, E) -> float:
    dx = np.linalg.norm(X[E[:, 0]] - X[E[:, 1]], axis=1)
    dp = np.linalg.norm(P[E[:, 0]] - P[E[:, 1]], axis=1)
    return float(np.abs(dx / np.maximum(dp, 1e-300) - 1).max(initial=0.0))


def _rigid_max(X, a, b, c, d) -> float:
    return float(np.abs(dihedral(X[a], X[b], X[c], X[d])).max(initial=0.0))
