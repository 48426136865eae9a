"""design.overlap against the plain definition: every pair of faces not sharing an edge, intersected exactly."""

import numpy as np
import pytest
import shapely

from design.overlap import pattern_overlaps
from tests.conftest import grid_mesh


def _all_pairs(P, F, rel_tol=1e-9):
    """Overlapping pairs by brute force: (k, 2) pairs and their areas."""
    T = P[F]
    polys = shapely.polygons(np.concatenate([T, T[:, :1]], axis=1))
    area = np.abs(shapely.area(polys))
    a, b = np.triu_indices(len(F), 1)
    shared = (F[a][:, :, None] == F[b][:, None, :]).any(axis=2).sum(axis=1)
    a, b = a[shared < 2], b[shared < 2]
    inter = shapely.area(shapely.intersection(polys[a], polys[b]))
    hit = inter > np.maximum(rel_tol * np.minimum(area[a], area[b]), 1e-300)
    return np.column_stack([a[hit], b[hit]]), inter[hit]


def _fan(k, total_rad):
    """k triangles around a centre vertex 0, together spanning total_rad (more than 2 pi: a local overlap)."""
    ang = np.linspace(0.0, total_rad, k + 1)
    P = np.vstack([[0.0, 0.0], np.column_stack([np.cos(ang), np.sin(ang)])])
    F = np.array([[0, i + 1, i + 2] for i in range(k)])
    return P, F


def _check(P, F):
    ov = pattern_overlaps(P, F)
    pairs, areas = _all_pairs(P, F)
    assert sorted(map(tuple, ov.pairs.tolist())) == sorted(map(tuple, pairs.tolist()))
    order = np.lexsort(ov.pairs.T[::-1])
    assert np.allclose(ov.areas[order], areas[np.lexsort(pairs.T[::-1])])
    return ov


def test_a_flat_grid_has_no_overlap_and_a_folded_one_does():
    V, F = grid_mesh(6, 6)
    assert len(_check(V[:, :2], F).pairs) == 0
    P = V[:, :2].copy()
    right = P[:, 0] > 0.5 + 1e-9
    P[right, 0] = 1.0 - P[right, 0]  # the right half folded back over the left
    assert len(_check(P, F).pairs) > 0


@pytest.mark.parametrize("total_deg", [300.0, 360.0, 400.0, 700.0])
def test_faces_sharing_only_a_vertex_overlap_exactly_when_their_corners_do(total_deg):
    P, F = _fan(8, np.radians(total_deg))
    ov = _check(P, F)
    # the last faces wrap past the first by total - 360 degrees: overlapping only when that is positive
    assert (len(ov.pairs) > 0) == (total_deg > 360.0 + 1e-9)


@pytest.mark.parametrize("seed", range(6))
def test_messy_patterns_agree_with_all_pairs(seed):
    """Jittered grids (some faces flipped, some far-reaching overlaps), also with a slit and flipped orientation."""
    rng = np.random.default_rng(seed)
    V, F = grid_mesh(9, 8)
    P = V[:, :2] + rng.normal(scale=0.04 + 0.03 * seed, size=(len(V), 2))
    _check(P, F)
    _check(P, F[:, ::-1])  # clockwise faces: the sector of each corner is still the triangle's
    # duplicated vertices along a slit: the two sides coincide (touching, not overlapping) or are pushed across
    Fs = F.copy()
    P2 = np.vstack([V[:, :2], V[:, :2]])
    top = F.mean(axis=1) > len(V) / 2  # crude: re-index the upper faces' vertices of one column onto copies
    col = np.flatnonzero(np.isclose(V[:, 0], V[4, 0]))
    for v in col:
        Fs[top & (Fs == v).any(axis=1)] = np.where(Fs[top & (Fs == v).any(axis=1)] == v, v + len(V),
                                                   Fs[top & (Fs == v).any(axis=1)])
    _check(P2, Fs)
    P2[len(V) + col, 0] -= 0.03 * (1 + seed)
    _check(P2, Fs)
