"""`fab report`: the page is self-contained, its sections come in order, its pictures agree with the files they
picture, and a person opening it in a browser sees every picture and figure.

The browser test drives headless Chromium with Playwright (tests/e2e/conftest.py): the page as written, its CSP
in force (it forbids scripts and any fetch), every request the page makes recorded, the DOM read after load.
"""

import csv
import html as _html
import json
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import yaml
from PIL import Image

from design.obj import read_obj
from fab.cli import main
from fab.pipeline import write_report
from fab.report_html import SECTIONS, build_report
from fab.report_inputs import job_hinge_rows, masks_in_print_order, read_journal_summary
from tests.conftest import svg_line_ends as ends

SVG = "{http://www.w3.org/2000/svg}"


@pytest.fixture(scope="module")
def page(cube_run, tmp_path_factory):
    d, j, r = cube_run
    out = tmp_path_factory.mktemp("report") / "report.html"
    summary = write_report(d, out, job_dir=j, run_dir=r)
    return out, summary, json.loads((d / "report.json").read_text()), json.loads((j / "report.json").read_text())


def section_html(text: str, title: str) -> str:
    m = re.search(r"<section><h2>" + re.escape(_html.escape(title)) + r"</h2>(.*?)</section>", text, re.S)
    assert m, title
    return m.group(1)


def table_rows(fragment: str) -> list[list[str]]:
    rows = re.findall(r"<tr>(.*?)</tr>", fragment, re.S)
    return [[_html.unescape(c) for c in re.findall(r"<td[^>]*>(.*?)</td>", r, re.S)] for r in rows[1:]]


def test_page_is_self_contained(page):
    out, summary, _, _ = page
    text = out.read_text()
    # nothing to fetch: every src is a data URI, no script, no link, no url() in the style
    assert re.findall(r'src="(?!data:)', text) == []
    assert "<script" not in text and "<link" not in text and "url(" not in text and "href=" not in text
    assert "default-src 'none'" in text
    # pair, design heat map, predicted print, 4 masks
    assert len(re.findall(r"<img ", text)) == len(summary["images"]) == 3 + 4
    assert text.count("<svg") == 1 and summary["absent"] == []


def test_sections_present_and_in_order(page):
    out, summary, _, _ = page
    assert summary["sections"] == list(SECTIONS)
    assert [_html.unescape(h) for h in re.findall(r"<h2>(.*?)</h2>", out.read_text())] == list(SECTIONS)


def test_journal_summary_of_the_dry_run(cube_run):
    js = read_journal_summary(cube_run[2])
    assert js["outcome"] == "completed" and js["layers_done"] == js["layers_planned"] == 16
    assert js["simulated"] is True and js["unreadable_lines"] == 0


def test_absent_parts_are_said_absent(cube_run, tmp_path, capsys):
    d, _, _ = cube_run
    (tmp_path / "empty-run").mkdir()
    rc = main(["report", str(d), "--run", str(tmp_path / "empty-run"), "-o", str(tmp_path / "r.html"), "--json"])
    assert rc == 0
    s = json.loads(capsys.readouterr().out)
    assert set(s["absent"]) == {"masks", "predicted", "run"} and s["images"] == ["pair", "heat"]
    assert s["sections"] == list(SECTIONS)  # every section, absent parts said to be absent
    text = (tmp_path / "r.html").read_text()
    assert "no job given" in text and "no journal.jsonl in" in text


def test_torn_journal_line_is_counted(cube_run, tmp_path):
    import shutil

    r = tmp_path / "run"
    shutil.copytree(cube_run[2], r)
    lines = (r / "journal.jsonl").read_text().splitlines()
    (r / "journal.jsonl").write_text("\n".join(lines[:20]) + '\n{"event": "layer_be')
    js = read_journal_summary(r)
    assert js["unreadable_lines"] == 1 and js["outcome"].startswith("unfinished")


def test_missing_bundle_is_a_user_error(tmp_path, capsys):
    assert main(["report", str(tmp_path / "nope"), "-o", str(tmp_path / "r.html")]) == 1
    assert "is not a directory" in capsys.readouterr().err


# ---------------------------------------------------------------------------------------------- the predicted print

def point_triangle_distance(Q: np.ndarray, T: np.ndarray) -> np.ndarray:
    """(k, t) exact distance of points Q (k, 3) to triangles T (t, 3, 3), by brute force: the projection onto the
    plane where it falls inside, else the nearest of the three edges."""
    A, B, C = T[:, 0], T[:, 1], T[:, 2]
    n = np.cross(B - A, C - A)
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    d_plane = np.einsum("ktj,tj->kt", Q[:, None, :] - A[None], n)
    proj = Q[:, None, :] - d_plane[..., None] * n[None]
    inside = np.ones(d_plane.shape, bool)
    for P0, P1 in ((A, B), (B, C), (C, A)):
        inside &= np.einsum("ktj,tj->kt", np.cross(P1 - P0, proj - P0[None]), n) >= 0
    best = np.where(inside, np.abs(d_plane), np.inf)
    for P0, P1 in ((A, B), (B, C), (C, A)):
        e = P1 - P0
        s = np.clip(np.einsum("ktj,tj->kt", Q[:, None, :] - P0[None], e) / np.einsum("tj,tj->t", e, e), 0, 1)
        best = np.minimum(best, np.linalg.norm(Q[:, None, :] - (P0[None] + s[..., None] * e[None]), axis=2))
    return best


def grid_samples(V, F, n=12):
    """The centres of the n * n equal sub-triangles of every triangle (midpoint quadrature), with the area each
    stands for."""
    i, j = np.meshgrid(np.arange(n), np.arange(n))
    up = i + j <= n - 1          # sub-triangle (i, j), (i + 1, j), (i, j + 1)
    down = i + j <= n - 2        # sub-triangle (i + 1, j), (i + 1, j + 1), (i, j + 1)
    b = np.vstack([np.column_stack([i[up] + 1 / 3, j[up] + 1 / 3]),
                   np.column_stack([i[down] + 2 / 3, j[down] + 2 / 3])])
    b = np.column_stack([b, n - b.sum(axis=1)]) / n
    T = V[F]
    area = 0.5 * np.linalg.norm(np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]), axis=1)
    pts = np.einsum("sb,fbj->fsj", b, T).reshape(-1, 3)
    return pts, np.repeat(area / len(b), len(b))


def test_predicted_heat_map_agrees_with_brute_force(page, cube_run):
    """The figures under the predicted print's heat map, against an exact brute-force distance (numpy, no tree)."""
    out, summary, drep, _ = page
    d, j, _ = cube_run
    Vm, Fm = read_obj(d / "input.obj")
    Vm = Vm * drep["units"]["model_unit_mm"]
    Vp, Fp = read_obj(j / "predicted.obj")
    s = summary["predicted_vs_mesh"]
    # the heat map's colours: each face centre's distance to the mesh; the page quotes the largest
    centre = point_triangle_distance(Vp[Fp].mean(axis=1), Vm[Fm]).min(axis=1)
    assert s["face_distance_max_mm"] == pytest.approx(centre.max(), abs=1e-9)
    assert s["face_distance_mean_mm"] == pytest.approx(centre.mean(), abs=1e-9)
    assert s["bar_ticks_mm"][0] == 0 and s["bar_ticks_mm"][-1] >= centre.max() > s["bar_ticks_mm"][-2]
    text = section_html(out.read_text(), "Predicted print against the mesh")
    assert f"<b>{centre.max():.4g} mm</b>" in text
    # the two-sided Hausdorff figures, against a dense grid both ways: within the grid's spacing (max) and 2 %
    # (mean: two samplings of the same integral)
    Sp, wp = grid_samples(Vp, Fp)
    Sm, wm = grid_samples(Vm, Fm)
    dpm = point_triangle_distance(Sp, Vm[Fm]).min(axis=1)
    dmp = point_triangle_distance(Sm, Vp[Fp]).min(axis=1)
    spacing = max(np.linalg.norm(V[F] - V[F[:, [1, 2, 0]]], axis=2).max() for V, F in ((Vp, Fp), (Vm, Fm))) / 12
    vmax = max(point_triangle_distance(Vp[np.unique(Fp)], Vm[Fm]).min(axis=1).max(),
               point_triangle_distance(Vm, Vp[Fp]).min(axis=1).max())
    assert abs(s["hausdorff_max_mm"] - max(dpm.max(), dmp.max(), vmax)) <= spacing
    mean = 0.5 * ((dpm * wp).sum() / wp.sum() + (dmp * wm).sum() / wm.sum())
    assert s["hausdorff_mean_mm"] == pytest.approx(mean, rel=0.02)
    assert f"<b>{s['hausdorff_max_mm']:.4g} mm</b>" in text and f"<b>{s['hausdorff_mean_mm']:.4g} mm</b>" in text


def test_brute_force_distance_hand_case():
    """The test's own reference: a unit right triangle in z = 0."""
    T = np.array([[[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]])
    Q = np.array([[0.2, 0.2, 3.0], [2.0, 0.0, 0.0], [-1.0, -1.0, 0.0], [1.0, 1.0, 0.0]])
    np.testing.assert_allclose(point_triangle_distance(Q, T)[:, 0], [3.0, 1.0, np.sqrt(2), np.sqrt(0.5)])


# ---------------------------------------------------------------------------------------------- hinges and pattern

def test_hinge_status_column_problems_first(cube_run, tmp_path):
    d, j, _ = cube_run
    page_text, _ = build_report(d, job_dir=j, hinge_rows=10_000)
    jr = json.loads((j / "report.json").read_text())
    job = yaml.safe_load((j / "job.yaml").read_text())
    rows = table_rows(section_html(page_text, "Hinges"))
    assert len(rows) == len(job["hinges"]) == jr["hinges"]["count"]
    ids = [int(r[0]) for r in rows]
    status = [r[1] for r in rows]
    fold = [r[2] for r in rows]
    err = [abs(float(r[5])) for r in rows]
    unreachable = {u["id"] for u in jr["hinges"]["unreachable"]}
    assert sorted(ids) == list(range(len(rows))) and unreachable
    # problems first: every unreachable hinge before every other, each group by its angle error, largest first
    flags = [i in unreachable for i in ids]
    assert flags == sorted(flags, reverse=True)
    for g in (True, False):
        e = [x for x, f in zip(err, flags) if f == g]
        assert e == sorted(e, reverse=True)
    assert all(r[8].startswith("unreachable") == (int(r[0]) in unreachable) for r in rows)
    # the statuses are the job's: its counts, and rigid exactly where the job prints no gap
    for k in ("rigid", "ok", "snapped", "clamped"):
        assert status.count(k) == jr["hinges"][k], k
    by_id = {h["id"]: h for h in job["hinges"]}
    for i, s, f, r in zip(ids, status, fold, rows):
        h = by_id[i]
        assert (s == "rigid") == (h["realized_width_mm"] == 0)
        # a rigid hinge is not a valley or a mountain; the others fold by their printed angle's sign
        assert f == ("rigid" if s == "rigid" else "valley" if h["realized_angle_rad"] > 0 else "mountain")
    assert fold.count("valley") == jr["hinges"]["valley"] and fold.count("mountain") == jr["hinges"]["mountain"]


def test_job_hinge_rows_order_hand_case():
    hinges = [{"id": 0, "angle_rad": 0.60, "realized_angle_rad": 0.58, "width_mm": 1.0, "realized_width_mm": 1.0},
              {"id": 1, "angle_rad": 3.00, "realized_angle_rad": 2.80, "width_mm": 5.0, "realized_width_mm": 5.0},
              {"id": 2, "angle_rad": 0.02, "realized_angle_rad": 0.00, "width_mm": 0.0, "realized_width_mm": 0.0},
              {"id": 3, "angle_rad": -0.30, "realized_angle_rad": -0.50, "width_mm": 0.5, "realized_width_mm": 0.5},
              {"id": 4, "angle_rad": 0.25, "realized_angle_rad": 0.00, "width_mm": 0.0, "realized_width_mm": 0.0},
              {"id": 5, "angle_rad": -0.70, "realized_angle_rad": -0.60, "width_mm": 1.2, "realized_width_mm": 1.2}]
    rep = {"hinges": {"unreachable": [{"id": 1, "status": "clamped"}, {"id": 3, "status": "snapped"},
                                      {"id": 4, "status": "rigid"}]}}
    rows = job_hinge_rows(hinges, rep)
    # unreachable by |error| (4: 0.25, 3: 0.20, 1: 0.20; a tie goes by id), then the rest (5: 0.1, 2: 0.02, 0: 0.02)
    assert [r.id for r in rows] == [4, 1, 3, 5, 0, 2]
    assert [r.status for r in rows] == ["rigid", "clamped", "snapped", "ok", "ok", "rigid"]
    assert [r.fold for r in rows] == ["rigid", "valley", "mountain", "mountain", "valley", "rigid"]
    assert [r.note for r in rows] == ["unreachable: made rigid", "unreachable: clamped", "unreachable: snapped",
                                      "", "", ""]
    # a job that writes each hinge's status is read as it is
    assert job_hinge_rows([dict(hinges[0], status="snapped")], {})[0].status == "snapped"


def test_report_pattern_is_the_job_as_printed(page, cube_run):
    """The inline pattern: hinge hN is hinges.csv row N and job.yaml hinge N, drawn rigid where the job prints
    no gap; to scale in mm."""
    out, _, drep, _ = page
    d, j, _ = cube_run
    unit = drep["units"]["model_unit_mm"]
    svg = ET.fromstring(re.search(r"<svg.*?</svg>", out.read_text(), re.S).group(0))
    job = yaml.safe_load((j / "job.yaml").read_text())
    with open(d / "hinges.csv") as fh:
        csv_rows = list(csv.DictReader(fh))
    P, _ = read_obj(d / "pattern.obj")
    P = P[:, :2] * unit
    lines = {e.get("id"): e for e in svg.iter(SVG + "line") if (e.get("id") or "").startswith("h")}
    assert len(lines) == len(csv_rows) == len(job["hinges"])
    shift = ends(lines["h0"])[0] - P[int(csv_rows[0]["v0"])] * [1, -1]
    for h in job["hinges"]:
        row = csv_rows[h["id"]]
        assert (h["v0"], h["v1"]) == (int(row["v0"]), int(row["v1"]))
        np.testing.assert_allclose(ends(lines[f"h{h['id']}"]), P[[h["v0"], h["v1"]]] * [1, -1] + shift, atol=1e-3)
    groups = {g.get("class"): g for g in svg.findall(SVG + "g")}
    drawn_rigid = sorted(int(e.get("id")[1:]) for e in groups["hinge rigid"])
    assert drawn_rigid == sorted(h["id"] for h in job["hinges"] if h["realized_width_mm"] == 0)
    for kind, sign in (("hinge valley", 1), ("hinge mountain", -1)):
        for e in groups.get(kind, []):
            h = job["hinges"][int(e.get("id")[1:])]
            assert h["realized_width_mm"] > 0 and np.sign(h["realized_angle_rad"]) == sign
    assert svg.find(f".//{SVG}g[@id='legend']") is not None and svg.find(f".//{SVG}g[@id='scale-bar']") is not None


def test_masks_in_print_order(page, cube_run):
    out, summary, _, _ = page
    job = yaml.safe_load((cube_run[1] / "job.yaml").read_text())
    first_use = list(dict.fromkeys(lay["mask"] for lay in job["layers"]))
    assert summary["masks"] == first_use == [m["mask"] for m in masks_in_print_order(job["layers"])]
    # the printer profile prints the front first, body before constraining: not the files' alphabetical order
    assert first_use == ["masks/body_front.png", "masks/constraining_front.png", "masks/body_back.png",
                         "masks/constraining_back.png"]
    caps = re.findall(r"<figcaption>(.*?)</figcaption>", section_html(out.read_text(), "Masks in print order"))
    assert [c.split(" ", 1)[0] for c in caps] == ["1.", "2.", "3.", "4."]
    for m, cap in zip(masks_in_print_order(job["layers"]), caps):
        assert m["mask"].split("/")[-1] in cap and f"layers {m['layers'][0]}-{m['layers'][-1]}" in cap


def test_four_stages_from_report_stages(cube_run, tmp_path):
    """A bundle whose report.json has the paper's four stages shows them, in order, instead of the metrics."""
    import shutil

    d = tmp_path / "design"
    shutil.copytree(cube_run[0], d)
    rep = json.loads((d / "report.json").read_text())
    rep["stages"] = [{"name": n, "hausdorff_mean": 0.01 * (i + 1), "hausdorff_max": 0.1 * (i + 1),
                      "hausdorff_max_rel": 0.001 * (i + 1), "iso_rel_max": 1e-3 / (i + 1)}
                     for i, n in enumerate(["M(1) weak", "M(1) exact", "M(k)", "final"])]
    (d / "report.json").write_text(json.dumps(rep))
    s = write_report(d, tmp_path / "r.html")
    assert s["stages"] == ["M(1) weak", "M(1) exact", "M(k)", "final"]
    text = (tmp_path / "r.html").read_text()
    assert "from report.json stages" in text and "0.4</td>" in text and "0.400 %" in text


@pytest.mark.parametrize("change", ["one hinge fewer", "other vertices"])
def test_job_of_another_design_is_refused(cube_run, tmp_path, capsys, change):
    import shutil

    d, j, _ = cube_run
    j2 = tmp_path / "job"
    shutil.copytree(j, j2)
    doc = yaml.safe_load((j2 / "job.yaml").read_text())
    if change == "one hinge fewer":
        doc["hinges"] = doc["hinges"][:-1]
    else:
        doc["hinges"][3]["v0"], doc["hinges"][3]["v1"] = doc["hinges"][3]["v1"], doc["hinges"][3]["v0"]
    (j2 / "job.yaml").write_text(yaml.safe_dump(doc))
    rc = main(["report", str(d), "--job", str(j2), "-o", str(tmp_path / "r.html")])
    err = capsys.readouterr().err
    assert rc == 1 and "hinges.csv" in err and "Traceback" not in err and not (tmp_path / "r.html").exists()


# ---------------------------------------------------------------------------------------------- in a browser

def test_page_in_headless_chromium(page, browser, tmp_path):
    out, summary, drep, jrep = page
    context = browser.new_context(viewport={"width": 1200, "height": 900})
    try:
        tab = context.new_page()
        requests = []
        tab.on("request", lambda r: requests.append(r.url))
        tab.goto(out.resolve().as_uri(), wait_until="load")
        # the page fetches nothing but itself: pictures are data: URIs (not requests), no network at all
        assert requests == [out.resolve().as_uri()]
        # every image decoded and laid out
        seen = tab.evaluate("Array.from(document.images).map(i => [i.alt, i.complete, i.naturalWidth, "
                            "i.naturalHeight, i.getBoundingClientRect().width])")
        assert len(seen) == len(summary["images"]) == 7
        for alt, complete, nw, nh, shown_w in seen:
            assert complete and nw > 100 and nh > 100 and shown_w > 50, (alt, nw, nh, shown_w)
        # the headings in order; the pattern laid out wide, every hinge in it with its tooltip
        assert tab.eval_on_selector_all("h2", "els => els.map(e => e.textContent)") == list(SECTIONS)
        assert tab.evaluate("document.querySelector('svg').getBoundingClientRect().width") > 500
        n = drep["hinges"]["count"]
        assert tab.evaluate("document.querySelectorAll('svg line[id^=h] > title').length") == n
        assert tab.locator("#h0 > title").text_content().startswith("hinge 0: ")
        text = tab.inner_text("body")
        unit = drep["units"]["model_unit_mm"]
        final = drep["metrics"]["final"]
        assert f"{final['hausdorff_max'] * unit:.4g} mm" in text
        assert f"{final['hausdorff_max']:.4g}" in text and f"{drep['metrics']['M1_weak']['hausdorff_max']:.4g}" in text
        assert f"{summary['predicted_vs_mesh']['hausdorff_max_mm']:.4g} mm" in text
        assert f"{jrep['predicted']['hausdorff_max_mm']:.4g} mm" in text
        assert "completed" in text and "16 of 16" in text
        assert f"first 40 of {n} rows" in text
        # what the page shows: the heat maps' colours, shaded renders, masks and text
        shot = tmp_path / "shot.png"
        tab.screenshot(path=str(shot), full_page=True)
        px = np.asarray(Image.open(shot).convert("RGB")).astype(int)
        colourful = (px.max(axis=2) - px.min(axis=2)) > 60
        assert colourful.mean() > 0.005
        assert (px.sum(axis=2) < 600).mean() > 0.05
    finally:
        context.close()
