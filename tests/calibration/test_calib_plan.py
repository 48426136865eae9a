"""plan: the run file, and a coupon bundle that honours docs/bundle-format.md."""

import csv
import json
import math

import cv2
import numpy as np
import pytest
from PIL import Image

from calibration import Calibration
from calibration.coupon import fold_angle_rad
from calibration.run_file import load_run


def read_obj(path):
    V, F = [], []
    for line in path.read_text().splitlines():
        if line.startswith("v "):
            V.append([float(x) for x in line.split()[1:]])
        elif line.startswith("f "):
            F.append([int(x) - 1 for x in line.split()[1:]])
    return np.array(V), np.array(F)


@pytest.fixture
def planned(tmp_path, fab_main, capsys):
    run = tmp_path / "RUN.yaml"
    assert fab_main(["calibrate", "plan", "--widths-mm", "0.5,1,2,3", "--replicates", "3", "--film-mm", "0.3",
                     "--resin-mm", "0.3", "-o", str(run), "--json", "--seed", "4", "--operator", "kim",
                     "--d-measures", "constraining layer, one side"]) == 0
    return run, json.loads(capsys.readouterr().out)


def test_plan_json_lists_every_hinge(planned):
    run, out = planned
    assert len(out["hinges"]) == 4 * 2 * 3
    assert {(h["width_mm"], h["direction"]) for h in out["hinges"]} == {
        (w, d) for w in (0.5, 1.0, 2.0, 3.0) for d in ("valley", "mountain")}
    assert all(h["markers"] == [2 * h["id"], 2 * h["id"] + 1] for h in out["hinges"])
    assert sorted(h["slot"] for h in out["hinges"]) == list(range(24))
    assert [h["slot"] for h in out["hinges"]] != list(range(24))  # shuffled
    assert out["bundle"].endswith("RUN.coupon")
    r = load_run(run)
    assert r.meta["operator"] == "kim" and r.meta["d_measures"] == "constraining layer, one side"
    assert r.marker_side_mm == 20.0 and r.h_mm == 0.3 and r.d_mm == 0.3 and len(r.hinges) == 24


def test_bundle_contract(planned):
    run, out = planned
    b = run.parent / "RUN.coupon"
    V, F = read_obj(b / "pattern.obj")
    Vf, Ff = read_obj(b / "folded.obj")
    assert np.all(V[:, 2] == 0) and np.array_equal(F, Ff)
    # counter-clockwise seen from +z
    a, bb, c = V[F[:, 0], :2], V[F[:, 1], :2], V[F[:, 2], :2]
    cross = (bb - a)[:, 0] * (c - a)[:, 1] - (bb - a)[:, 1] * (c - a)[:, 0]
    assert np.all(cross > 0)
    # folding is an isometry of every edge
    for f in F:
        for i in range(3):
            p, q = f[i], f[(i + 1) % 3]
            assert np.linalg.norm(Vf[p] - Vf[q]) == pytest.approx(np.linalg.norm(V[p] - V[q]))
    rows = list(csv.DictReader((b / "hinges.csv").open()))
    assert list(rows[0]) == ["v0", "v1", "angle_rad", "length"]
    # every interior edge is a row; the angle in the row is the bundle's signed fold angle of folded.obj
    edge_faces = {}
    for fi, f in enumerate(F):
        for i in range(3):
            edge_faces.setdefault(frozenset((f[i], f[(i + 1) % 3])), []).append((fi, f[i], f[(i + 1) % 3]))
    interior = {e for e, fs in edge_faces.items() if len(fs) == 2}
    assert {frozenset((int(r["v0"]), int(r["v1"]))) for r in rows} == interior
    report = json.loads((b / "report.json").read_text())
    law = Calibration.paper_default()
    for r in rows:
        v0, v1 = int(r["v0"]), int(r["v1"])
        (f1, s, _), (f2, _, _) = sorted(edge_faces[frozenset((v0, v1))], key=lambda t: t[1] != v0)
        assert s == v0  # v0 -> v1 runs in f1
        assert fold_angle_rad(Vf, F[f1], F[f2], v0, v1) == pytest.approx(float(r["angle_rad"]), abs=1e-9)
        assert float(r["length"]) == pytest.approx(np.linalg.norm(V[v0] - V[v1]))
    for k, h in enumerate(report["coupon"]["hinges"]):
        ang = float(rows[k]["angle_rad"])
        assert h["hinges_csv_row"] == k and h["width_mm"] == out["hinges"][k]["width_mm"]
        assert math.copysign(1, ang) == (1 if h["direction"] == "valley" else -1)  # + valley
        assert abs(ang) == pytest.approx(law.angle_rad(h["width_mm"]))
    assert all(float(r["angle_rad"]) == 0.0 for r in rows[24:])  # panel diagonals: rigid
    assert report["vertex_source"] == list(range(len(V)))
    assert report["units"] == {"model_unit_mm": 1.0} and report["cuts"] == []


def test_marker_sheets_are_at_scale_on_a4_and_detectable(planned):
    run, out = planned
    pngs = [p for p in out["marker_sheets"] if p.endswith(".png")]
    assert [p.rsplit("/", 1)[1] for p in pngs] == ["markers.png", "markers-p2.png"]  # 48 markers: two pages
    det = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50),
                                  cv2.aruco.DetectorParameters())
    seen = []
    for png in pngs:
        img = Image.open(png)
        dpi = img.info["dpi"][0]
        assert round(dpi) == 600
        assert img.size[0] / dpi * 25.4 <= 210 and img.size[1] / dpi * 25.4 <= 297  # fits A4
        corners, ids, _ = det.detectMarkers(np.array(img.convert("L")))
        seen += ids.ravel().tolist()
        side_px = np.mean([np.linalg.norm(c[0][1] - c[0][0]) for c in corners])
        assert side_px / dpi * 25.4 == pytest.approx(20.0, rel=0.01)
    assert sorted(seen) == list(range(48))
    svg = (run.parent / "RUN.coupon" / "markers.svg").read_text()
    assert svg.splitlines()[0].startswith('<svg xmlns="http://www.w3.org/2000/svg" width="190.000mm"')
    # module squares of 20/6 mm
    assert 'width="3.3333" height="3.3333" fill="black"' in svg


def test_plan_errors(tmp_path, fab_main, capsys):
    base = ["calibrate", "plan", "--film-mm", "0.3", "--resin-mm", "0.3", "-o", str(tmp_path / "R.yaml")]
    assert fab_main(base + ["--widths-mm", "1,-2", "--replicates", "1"]) == 1
    assert "expected a hinge width in mm > 0, found -2" in capsys.readouterr().err
    assert fab_main(base + ["--widths-mm", "1,2,3,4,5", "--replicates", "3"]) == 1
    assert "30 hinges" in capsys.readouterr().err
    assert fab_main(base + ["--widths-mm", "1,2", "--replicates", "1", "--panel-mm", "15"]) == 1
    assert "needs panels of at least" in capsys.readouterr().err
    assert fab_main(base + ["--widths-mm", "1,2", "--replicates", "1"]) == 0
    assert fab_main(base + ["--widths-mm", "1,2", "--replicates", "1"]) == 1
    assert "refusing to overwrite" in capsys.readouterr().err
