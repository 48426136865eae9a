import pathlib

import numpy as np
import pytest

DATA = pathlib.Path(__file__).parent / "data"
SHARED_MESHES = pathlib.Path(__file__).resolve().parents[2] / "shared" / "meshes"


@pytest.fixture
def data_dir():
    return DATA


def grid_mesh(nx=6, ny=5, size=1.0):
    """A planar triangulated rectangle (V (n,3), F (m,3)), counter-clockwise seen from +z."""
    xs, ys = np.meshgrid(np.linspace(0, size, nx), np.linspace(0, size * (ny - 1) / (nx - 1), ny))
    V = np.column_stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)])
    F = []
    for j in range(ny - 1):
        for i in range(nx - 1):
            a = j * nx + i
            F += [[a, a + 1, a + nx + 1], [a, a + nx + 1, a + nx]]
    return V, np.array(F)


def saddle_grid(n=9):
    """An n x n grid over [-1, 1]^2 lifted onto z = 0.4 (x^2 - y^2): hyperbolic at every interior vertex."""
    V, F = grid_mesh(n, n, size=2.0)
    V = V - [1.0, 1.0, 0.0]
    V[:, 2] = 0.4 * (V[:, 0] ** 2 - V[:, 1] ** 2)
    return V, F


def dome_grid(n=9):
    """An n x n grid over [-1, 1]^2 lifted onto the sphere of radius 1.5: elliptic at every interior vertex."""
    V, F = grid_mesh(n, n, size=2.0)
    V = V - [1.0, 1.0, 0.0]
    V[:, 2] = np.sqrt(2.25 - (V[:, :2] ** 2).sum(1))
    return V, F


def figures(**values):
    """design.pair_metrics.PairMetrics of an isometric, unflipped, overlap-free pair with Hausdorff mean 1,
    with ``values`` in place of those (for tests of the cut loop's rules, which read a few figures only)."""
    from design.pair_metrics import PairMetrics

    base = dict(mean_a_to_b=1.0, mean_b_to_a=1.0, max_a_to_b=1.0, max_b_to_a=1.0, diagonal=1.0, hausdorff_mean=1.0,
                hausdorff_max=1.0, hausdorff_mean_rel=1.0, hausdorff_max_rel=1.0, iso_rel_mean=0.0, iso_rel_max=0.0,
                E_flt=0.0, E_iso=0.0, E_rgd=0.0, E_apx=0.0, flipped_faces=0, overlap_area=0.0, overlap_ratio=0.0,
                overlapping_face_pairs=np.zeros((0, 2), dtype=np.int64))
    return PairMetrics(**dict(base, **values))


def svg_line_ends(e) -> np.ndarray:
    """(2, 2) the ends of an SVG ``<line>`` element (xml.etree)."""
    return np.array([[float(e.get("x1")), float(e.get("y1"))], [float(e.get("x2")), float(e.get("y2"))]])
