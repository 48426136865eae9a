"""fab's reading of a design bundle: hinges mapped onto the pattern's edges, and the refusals that name the file."""

import re

import numpy as np
import pytest

from design.topology import edge_runs
from fab.bundle_io import hinge_edge_ids, pattern_topology, read_bundle
from fab.cutfile import cut_loops
from fab.errors import FabError
from synth import grid, interior, make_bundle


def test_every_hinge_is_its_interior_edge(tmp_path):
    P, F = grid(2, 2, 1.0)
    hv, _ = make_bundle(tmp_path / "b", P, F, lambda topo: np.where(interior(topo), 0.5, 0.0))
    b = read_bundle(tmp_path / "b")
    topo = pattern_topology(b)
    ids = hinge_edge_ids(b, topo)
    np.testing.assert_array_equal(edge_runs(F, topo)[ids], hv)
    assert np.all(interior(topo)[ids]) and len(ids) == interior(topo).sum()


@pytest.mark.parametrize("rows,needle", [
    ("v0,v1,angle_rad,length\n0,1,0.5,1\n", "hinge 0 (0, 1) is not an interior edge of pattern.obj"),
    ("v0,v1,angle_rad,length\n0,4,0.5,1\n0,4,0.5,1\n", "a hinge is listed twice"),
    ("v0,v1,angle_rad,length\n0,8,0.5,1\n", "hinge 0 (0, 8) is not an interior edge"),
])
def test_a_hinge_that_is_no_hinge_is_refused_naming_the_file(tmp_path, rows, needle):
    P, F = grid(2, 2, 1.0)  # 3 x 3 vertices: 0-4 is a diagonal inside, 0-1 on the boundary, 0-8 no edge
    make_bundle(tmp_path / "b", P, F, lambda topo: np.zeros(len(topo.E)))
    (tmp_path / "b" / "hinges.csv").write_text(rows)
    b = read_bundle(tmp_path / "b")
    with pytest.raises(FabError, match=re.escape(needle)) as e:
        hinge_edge_ids(b, pattern_topology(b))
    assert str(tmp_path / "b" / "hinges.csv") in str(e.value)


def test_a_malformed_pattern_is_refused_as_fab_refuses(tmp_path):
    P, F = grid(2, 2, 1.0)
    make_bundle(tmp_path / "b", P, F, lambda topo: np.zeros(len(topo.E)))
    (tmp_path / "b" / "pattern.obj").write_text("v 0 0 0\nv 1 y 0\n")
    with pytest.raises(FabError, match=r"pattern.obj:2: malformed line 'v 1 y 0'"):
        read_bundle(tmp_path / "b")


def test_cut_loops_start_at_their_lowest_edge_in_its_order():
    """Two squares apart: each loop starts at the edge of lowest id (the pair of lowest vertex ids), the loop
    holding the lower one first, whatever order the faces come in."""
    P, F = grid(1, 1, 1.0)  # vertices 0..3
    F2 = np.vstack([F + 4, F])[:, [1, 2, 0]]  # the second square's faces first, each face's corners rotated
    from design.topology import topology

    loops = cut_loops(F2, topology(F2, 8))
    assert [L.tolist() for L in loops] == [[0, 1, 3, 2], [4, 5, 7, 6]]
