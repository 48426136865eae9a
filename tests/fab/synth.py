"""Small synthetic design bundles written in the bundle format (tests only)."""

import numpy as np

from design.bundle import write_bundle_arrays
from design.topology import edge_runs, topology
from design.refold import fold_pattern


def grid(nx, ny, size_mm=10.0):
    """A planar (nx x ny) grid of squares, each split into two counter-clockwise triangles."""
    xs, ys = np.meshgrid(np.arange(nx + 1) * size_mm, np.arange(ny + 1) * size_mm)
    P = np.stack([xs.ravel(), ys.ravel()], 1)
    idx = np.arange((nx + 1) * (ny + 1)).reshape(ny + 1, nx + 1)
    F = []
    for j in range(ny):
        for i in range(nx):
            a, b, c, d = idx[j, i], idx[j, i + 1], idx[j + 1, i + 1], idx[j + 1, i]
            F += [[a, b, c], [a, c, d]]
    return P, np.array(F)


def strip(n=4, size_mm=10.0):
    """A strip of 2n triangles; the vertical edges are the hinges that fold, the diagonals are flat."""
    return grid(n, 1, size_mm)


def hexagon_fan(r=15.0):
    t = np.linspace(0, 2 * np.pi, 7)[:-1]
    P = np.vstack([[0, 0], r * np.stack([np.cos(t), np.sin(t)], 1)])
    F = np.array([[0, 1 + i, 1 + (i + 1) % 6] for i in range(6)])
    return P, F


def interior(topo):
    """(E,) bool: the edges of a design.topology.Topology that two faces share."""
    return topo.EF[:, 1] >= 0


def make_bundle(path, P, F, angle_of_edge, unit_mm=1.0):
    """Fold (P, F) with ``angle_of_edge(topo) -> (E,)`` angles (``topo`` the design.topology.Topology of F), write
    a bundle; return the hinges (each edge as it runs in its first face) and their angles."""
    topo = topology(F, len(P))
    ang = angle_of_edge(topo)
    folded = fold_pattern(P, F, ang, topo).vertices
    inner = np.flatnonzero(interior(topo))
    hv = edge_runs(F, topo)[inner]
    write_bundle_arrays(path, np.asarray(P) / unit_mm, F, folded / unit_mm, hv, ang[inner], model_unit_mm=unit_mm)
    return hv, ang[inner]


def strip_angles(P, sign_pattern=(1, -1, 1)):
    """Angles for :func:`strip`: vertical interior edges fold by +-50..70 deg, diagonals are flat."""
    def f(topo):
        ang = np.zeros(len(topo.E))
        k = 0
        for e in np.flatnonzero(interior(topo)):
            a, b = topo.E[e]
            if abs(P[a, 0] - P[b, 0]) < 1e-9:
                ang[e] = np.radians(50 + 10 * k) * sign_pattern[k % len(sign_pattern)]
                k += 1
        return ang
    return f


def vertical_angles(P, angle_deg):
    """Angles for :func:`strip`: every vertical interior edge folds by ``angle_deg``, the others are flat."""
    def f(topo):
        dx = np.abs(P[topo.E[:, 0], 0] - P[topo.E[:, 1], 0])
        return np.where(interior(topo) & (dx < 1e-9), np.radians(angle_deg), 0.0)
    return f
