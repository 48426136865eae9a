import numpy as np
import pytest

from design.errors import DesignError
from design.intake import clean, load_mesh
from tests.conftest import DATA, grid_mesh


def write_obj(path, V, F):
    with open(path, "w") as fh:
        for v in V:
            fh.write("v %.17g %.17g %.17g\n" % tuple(v))
        for f in F:
            fh.write("f %d %d %d\n" % tuple(np.asarray(f) + 1))
    return path


def test_open_mesh_loads_with_vertex_order_kept():
    mesh, rep = load_mesh(DATA / "cut_torus_inner_saddle.obj")
    raw = np.array([[float(x) for x in ln.split()[1:4]] for ln in open(DATA / "cut_torus_inner_saddle.obj")
                    if ln.startswith("v ")])
    assert mesh.V.shape == raw.shape and np.array_equal(mesh.V, raw)
    assert rep.boundary_loops == 1 and rep.merged_vertices == 0


def test_duplicates_merged_and_degenerate_faces_dropped(tmp_path):
    V, F = grid_mesh(4, 4)
    # split the grid's faces into a soup (as STL does) and add a degenerate face
    soup_V = V[F].reshape(-1, 3)
    soup_F = np.arange(len(soup_V)).reshape(-1, 3)
    soup_F = np.vstack([soup_F, [[0, 0, 1]]])
    mesh, rep = clean(soup_V, soup_F)
    assert len(mesh.V) == len(V)
    assert rep.merged_vertices == len(soup_V) - len(V)
    assert rep.dropped_degenerate_faces == 1
    assert len(mesh.F) == len(F)


def test_closed_surface_refused_with_hint():
    with pytest.raises(DesignError, match="closed.*cut it open"):
        load_mesh(DATA / "hemisphere_tiny_closed.obj")


def test_non_manifold_edge_refused(tmp_path):
    V, F = grid_mesh(3, 3)
    V = np.vstack([V, [[0.5, 0.25, 1.0]]])
    F = np.vstack([F, [[0, 1, len(V) - 1]]])  # a third face on edge (0, 1)... plus the grid's
    F = np.vstack([F, [[1, 0, len(V) - 1]]])
    with pytest.raises(DesignError, match="non-manifold edge"):
        load_mesh(write_obj(tmp_path / "m.obj", V, F))


def test_several_components_refused(tmp_path):
    V, F = grid_mesh(3, 3)
    V2 = np.vstack([V, V + [5, 0, 0]])
    F2 = np.vstack([F, F + len(V)])
    with pytest.raises(DesignError, match="2 separate components"):
        load_mesh(write_obj(tmp_path / "m.obj", V2, F2))


def test_nan_refused(tmp_path):
    V, F = grid_mesh(3, 3)
    V[4, 2] = np.nan
    p = tmp_path / "m.obj"
    write_obj(p, V, F)
    with pytest.raises(DesignError, match="non-finite"):
        load_mesh(p)


def test_empty_and_unreadable_and_polygons(tmp_path):
    (tmp_path / "e.obj").write_text("")
    with pytest.raises(DesignError, match="empty"):
        load_mesh(tmp_path / "e.obj")
    (tmp_path / "b.obj").write_bytes(b"bplist00\x01\x02\x03")
    with pytest.raises(DesignError, match="not an OBJ text file"):
        load_mesh(tmp_path / "b.obj")
    (tmp_path / "q.obj").write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n")
    with pytest.raises(DesignError, match="1 faces are not triangles"):
        load_mesh(tmp_path / "q.obj")
    with pytest.raises(DesignError, match="no such file"):
        load_mesh(tmp_path / "missing.obj")
    with pytest.raises(DesignError, match="unsupported format"):
        load_mesh(tmp_path / "x.dae")


def test_inconsistent_orientation_refused(tmp_path):
    V, F = grid_mesh(3, 3)
    F = F.copy()
    F[0] = F[0][::-1]
    with pytest.raises(DesignError, match="inconsistent face orientation"):
        load_mesh(write_obj(tmp_path / "m.obj", V, F))


def test_other_formats_read(tmp_path):
    import trimesh

    V, F = grid_mesh(4, 3)
    V[:, 2] = 0.1 * V[:, 0] ** 2
    for ext in ("stl", "ply", "off"):
        p = tmp_path / f"m.{ext}"
        trimesh.Trimesh(V, F, process=False).export(p)
        mesh, _ = load_mesh(p)
        assert len(mesh.F) == len(F)
        np.testing.assert_allclose(np.sort(mesh.V, axis=0), np.sort(V, axis=0), atol=1e-6)


def pinched_c(split: bool):
    """A 3 x 3 grid of cells without its centre and its top-right cell: a C whose two ends touch at one point,
    grid vertex (2, 2) (index 10). With ``split`` the cells on either side have their own copy of it (index 16)."""
    V, F = grid_mesh(4, 4)
    cells = [(ci, cj) for cj in range(3) for ci in range(3) if (ci, cj) not in ((1, 1), (2, 2))]
    rows = []
    for ci, cj in cells:
        a = cj * 4 + ci
        rows += [[a, a + 1, a + 5], [a, a + 5, a + 4]]
    F = np.array(rows)
    if split:
        V = np.vstack([V, V[10]])
        right = np.isin(np.arange(len(F)), [i for i, r in enumerate(rows) if 6 in r])  # cell (2, 1)
        F[right] = np.where(F[right] == 10, 16, F[right])
    return V, F


def test_a_boundary_that_touches_itself_at_a_point_is_accepted(tmp_path):
    from design.topology import boundary_loops, vertex_fans

    V, F = pinched_c(split=True)
    from_file, rep = load_mesh(write_obj(tmp_path / "c.obj", V, F))
    assert rep.kept_apart_vertices == 1 and len(from_file.F) == len(F)
    mesh, rep = clean(V, F)
    # the two coincident vertices stay two: merging them would join the surface at a single point
    assert rep.kept_apart_vertices == 1 and rep.merged_vertices == 0 and rep.removed_unreferenced_vertices == 1
    keep = [i for i in range(len(V)) if i != 15]  # (3, 3) belonged to the cell left out
    np.testing.assert_array_equal(mesh.V, V[keep])  # first-occurrence order kept
    assert (vertex_fans(mesh.F, len(mesh.V)) == 1).all() and len(boundary_loops(mesh.F, len(mesh.V))) == 1
    np.testing.assert_array_equal(mesh.V[10], mesh.V[15])


def test_the_same_surface_as_a_triangle_soup_merges_everywhere_else():
    V, F = pinched_c(split=True)
    soup_V = V[F].reshape(-1, 3)
    soup_F = np.arange(len(soup_V)).reshape(-1, 3)
    mesh, rep = clean(soup_V, soup_F)
    # 15 distinct positions are used; the pinch is two vertices, every other position one
    assert len(mesh.V) == 16 and rep.kept_apart_vertices == 1
    assert rep.merged_vertices == len(soup_V) - len(mesh.V)
    pos, count = np.unique(mesh.V, axis=0, return_counts=True)
    assert count.max() == 2 and np.array_equal(pos[count == 2][0], V[10])


def test_a_vertex_the_file_itself_shares_between_two_fans_is_refused(tmp_path):
    V, F = pinched_c(split=False)
    with pytest.raises(DesignError, match="1 non-manifold vertices .* first vertex 10"):
        load_mesh(write_obj(tmp_path / "c.obj", V, F))
