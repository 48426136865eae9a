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


def svg_line_ends(e) -> np.ndarray:
    """(2, 2) the ends of an SVG ``<line>`` element (xml.etree)."""
    return np.array([[float(e.get("x1")), float(e.get("y1"))], [float(e.get("x2")), float(e.get("y2"))]])
