"""The design bundle's files as text: OBJ read and written back, hinges.csv, a bundle from arrays."""

import json

import numpy as np
import pytest

from design.bundle import parse_hinges, write_bundle_arrays
from design.errors import DesignError
from design.obj import parse_obj, read_obj, write_obj
from tests.conftest import grid_mesh


def test_obj_round_trip_keeps_every_float_and_the_vertex_order(tmp_path):
    rng = np.random.default_rng(0)
    V, F = rng.normal(size=(20, 3)), rng.integers(0, 20, size=(15, 3))
    write_obj(tmp_path / "m.obj", V, F, header="a header\nof two lines")
    V2, F2 = read_obj(tmp_path / "m.obj")
    assert np.array_equal(V2, V) and np.array_equal(F2, F)
    write_obj(tmp_path / "short.obj", V, F, digits=9)
    assert (tmp_path / "short.obj").read_text().splitlines()[0] == "v " + " ".join(f"{x:.9g}" for x in V[0])


def test_obj_polygons_fan_negative_indices_and_refusals():
    V, F = parse_obj("v 0 0 0\nv 1 0 0\nv 1 1\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1 -1//1\n")
    assert F.tolist() == [[0, 1, 2], [0, 2, 3]] and V[2].tolist() == [1, 1, 0]
    with pytest.raises(DesignError, match=r"m.obj:2: malformed line 'v 1 x 0'"):
        parse_obj("v 0 0 0\nv 1 x 0\n", "m.obj")
    with pytest.raises(DesignError, match="vertex 1 has a non-finite coordinate"):
        parse_obj("v nan 0 0\n")
    with pytest.raises(DesignError, match="a face refers to a vertex that does not exist"):
        parse_obj("v 0 0 0\nf 1 2 3\n")


def test_hinges_csv_reads_its_columns_and_names_the_others():
    t = parse_hinges("v0,v1,angle_rad,length,width_mm\n0,1,0.5,1.0,2\n2,1,-0.25,1.0,2\n", "h.csv", 3)
    assert t.hinge_v.tolist() == [[0, 1], [2, 1]] and t.angle_rad.tolist() == [0.5, -0.25]
    assert t.unread_columns == ("width_mm",)
    for text, needle in (("v0,v1\n", "header lacks angle_rad"), ("v0,v1,angle_rad\n0,x,1\n", "h.csv:2: malformed"),
                         ("v0,v1,angle_rad\n0,3,1\n", "vertex that pattern.obj does not have"),
                         ("v0,v1,angle_rad\n0,1,3.2\n", "below pi")):
        with pytest.raises(DesignError, match=needle):
            parse_hinges(text, "h.csv", 3)


def test_a_bundle_from_arrays_reads_back(tmp_path):
    V, F = grid_mesh(3, 3, size=2.0)
    hv = np.array([[1, 4], [3, 4]])
    write_bundle_arrays(tmp_path / "b", V[:, :2], F, V, hv, [0.1, -0.2], model_unit_mm=2.5)
    P, F2 = read_obj(tmp_path / "b" / "pattern.obj")
    assert np.array_equal(P, V) and np.array_equal(F2, F)
    rows = parse_hinges((tmp_path / "b" / "hinges.csv").read_text(), "h", len(V))
    assert rows.hinge_v.tolist() == hv.tolist() and rows.angle_rad.tolist() == [0.1, -0.2]
    lengths = [float(r.split(",")[3]) for r in (tmp_path / "b" / "hinges.csv").read_text().splitlines()[1:]]
    assert lengths == pytest.approx(np.linalg.norm(V[hv[:, 0]] - V[hv[:, 1]], axis=1))
    report = json.loads((tmp_path / "b" / "report.json").read_text())
    assert report["units"] == {"model_unit_mm": 2.5} and report["vertex_source"] == list(range(len(V)))
