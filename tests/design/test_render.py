"""design/render.py: the pattern SVG's line styles, contrast, hinge ids, legend and scale bar; design/preview.py: the
colour bar and the preview."""

import re
import xml.etree.ElementTree as ET
from types import SimpleNamespace

import numpy as np
import pytest
from PIL import Image

from design.preview import colormap, colour_bar, nice_ticks, render_preview_png, tick_label
from design.render import (LABEL_MAX, MIN_CONTRAST, STYLES, contrast_ratio, hinge_kinds, nice_length, pattern_svg,
                           render_pattern_svg)
from design.topology import topology
from tests.conftest import grid_mesh
from tests.conftest import svg_line_ends as ends

NS = {"s": "http://www.w3.org/2000/svg"}


def parse(text):
    return ET.fromstring(text)


def hex_rgb(c):
    return tuple(int(c[i:i + 2], 16) for i in (1, 3, 5))


def hinges_of(F, n):
    t = topology(F, n)
    inner = ~t.boundary_edge
    return t.E[inner], t.E[t.boundary_edge]


@pytest.fixture
def grid():
    """A 5 x 4 grid of 10 mm squares (40 triangles); hinge angles valley, mountain and flat in turn."""
    V, F = grid_mesh(6, 5, size=50.0)
    hv, boundary = hinges_of(F, len(V))
    ang = np.tile([0.6, -1.1, 0.0], len(hv))[:len(hv)]
    return V[:, :2], F, hv, ang, boundary


def test_contrast_ratio_hand_cases():
    assert contrast_ratio((0, 0, 0)) == pytest.approx(21.0)
    assert contrast_ratio((255, 255, 255)) == pytest.approx(1.0)
    assert contrast_ratio((0x76, 0x76, 0x76)) == pytest.approx(4.54, abs=0.01)  # the usual AA grey
    assert contrast_ratio((255, 255, 255), (0, 0, 0)) == pytest.approx(21.0)


def test_every_style_colour_is_readable_on_white():
    for kind, s in STYLES.items():
        for end in (s.light, s.dark):
            assert contrast_ratio(end) >= MIN_CONTRAST >= 4.5, kind


def test_hinge_kinds_rigid_is_neither_valley_nor_mountain():
    a = np.array([0.5, -0.5, 0.0, 1e-12, -2e-9])
    assert hinge_kinds(a).tolist() == ["valley", "mountain", "rigid", "rigid", "mountain"]
    assert hinge_kinds(a, rigid=[True, False, False, False, True]).tolist() == [
        "rigid", "mountain", "mountain", "valley", "rigid"]


def test_svg_classes_dashes_and_contrast(grid):
    P, F, hv, ang, boundary = grid
    root = parse(pattern_svg(P, F, hv, ang, cut_edges=boundary[:3], outline_edges=boundary[3:], overlap_faces=[0]))
    groups = {g.get("class"): g for g in root.findall("s:g", NS) if g.get("class")}
    dash = {k: groups[k].get("stroke-dasharray") for k in ("hinge valley", "hinge mountain", "hinge rigid")}
    # paper-craft: valley dashed (dash, gap), mountain dash-dot (dash, gap, dot, gap), rigid dotted
    assert len(dash["hinge valley"].split()) == 2 and len(dash["hinge mountain"].split()) == 4
    d = [float(x) for x in dash["hinge mountain"].split()]
    assert d[2] < d[0] / 3  # the dot is much shorter than the dash
    assert groups["hinge rigid"].get("stroke-linecap") == "round" and len(dash["hinge rigid"].split()) == 2
    assert groups["cut"].get("stroke-dasharray") is None and groups["outline"].get("stroke-dasharray") is None
    for k in ("hinge valley", "hinge mountain", "hinge rigid", "cut", "outline"):
        assert float(groups[k].get("stroke-width")) > 0
    # each group holds its own hinges: positive angles valley, negative mountain, zero rigid
    for k, sel in (("hinge valley", ang > 0), ("hinge mountain", ang < 0), ("hinge rigid", ang == 0)):
        ids = sorted(int(e.get("id")[1:]) for e in groups[k].iter("{%s}line" % NS["s"]))
        assert ids == np.flatnonzero(sel).tolist()
    # every stroke colour in the document (hinges, cuts, legend, scale bar) against the white page
    colours = set(re.findall(r'stroke="(#[0-9a-f]{6})"', ET.tostring(root, encoding="unicode")))
    assert len(colours) > 4
    for c in colours:
        assert contrast_ratio(hex_rgb(c)) >= MIN_CONTRAST, c
    assert len(groups["cut"]) == 3 and len(groups["outline"]) == len(boundary) - 3


def test_hinge_ids_are_hinges_csv_rows_and_drawn_to_scale(grid):
    P, F, hv, ang, boundary = grid
    root = parse(pattern_svg(P, F, hv, ang, outline_edges=boundary))
    lines = {e.get("id"): e for e in root.iter("{%s}line" % NS["s"]) if (e.get("id") or "").startswith("h")}
    assert sorted(lines) == sorted(f"h{i}" for i in range(len(hv)))
    # one translation (and the y flip) maps every hinge's pattern ends, in mm, onto its line: row i is line hi
    shift = ends(lines["h0"])[0] - P[hv[0, 0]] * [1, -1]
    for i, (a, b) in enumerate(hv):
        np.testing.assert_allclose(ends(lines[f"h{i}"]), np.array([P[a], P[b]]) * [1, -1] + shift, atol=1e-3)
        title = lines[f"h{i}"].find("s:title", NS).text
        assert title.startswith(f"hinge {i}: ") and f"{np.degrees(ang[i]):.1f} deg" in title
    # labels: every hinge numbered at its midpoint (few hinges)
    labels = {int(t.get("data-hinge")): t for t in root.iter("{%s}text" % NS["s"]) if t.get("data-hinge")}
    assert sorted(labels) == list(range(len(hv)))
    for i, t in labels.items():
        assert t.text == str(i)
        mid = ends(lines[f"h{i}"]).mean(0)
        assert abs(float(t.get("x")) - mid[0]) < 1e-3 and abs(float(t.get("y")) - mid[1]) < 1e-3


def test_many_hinges_get_tooltips_not_labels():
    V, F = grid_mesh(25, 21, size=100.0)
    hv, boundary = hinges_of(F, len(V))
    assert len(hv) > LABEL_MAX
    root = parse(pattern_svg(V[:, :2], F, hv, np.full(len(hv), 0.3), outline_edges=boundary))
    assert not [t for t in root.iter("{%s}text" % NS["s"]) if t.get("data-hinge")]
    assert all(e.find("s:title", NS) is not None for e in root.iter("{%s}line" % NS["s"])
               if (e.get("id") or "").startswith("h"))
    root = parse(pattern_svg(V[:, :2], F, hv, np.full(len(hv), 0.3), outline_edges=boundary, labels=[5, 7]))
    assert sorted(int(t.text) for t in root.iter("{%s}text" % NS["s"]) if t.get("data-hinge")) == [5, 7]


def test_legend_and_scale_bar_in_mm(grid):
    P, F, hv, ang, boundary = grid
    root = parse(pattern_svg(P, F, hv, ang, cut_edges=boundary[:2], outline_edges=boundary[2:]))
    # 1 user unit = 1 mm
    w_mm, h_mm = float(root.get("width").removesuffix("mm")), float(root.get("height").removesuffix("mm"))
    vb = [float(x) for x in root.get("viewBox").split()]
    assert vb[:2] == [0, 0] and vb[2] == pytest.approx(w_mm, abs=1e-3) and vb[3] == pytest.approx(h_mm, abs=1e-3)
    legend = root.find(".//s:g[@id='legend']", NS)
    entries = {e.get("data-kind"): "".join(e.itertext()) for e in legend.findall("s:g", NS)}
    assert list(entries) == ["valley", "mountain", "rigid", "cut", "outline", "overlap"]
    assert f"({(ang > 0).sum()})" in entries["valley"] and f"({(ang < 0).sum()})" in entries["mountain"]
    assert f"({(ang == 0).sum()})" in entries["rigid"] and "(2)" in entries["cut"]
    # the legend's samples are drawn in the styles of the pattern
    sample = {e.get("data-kind"): e.find("s:g", NS) for e in legend.findall("s:g", NS)}
    assert len(sample["mountain"].get("stroke-dasharray").split()) == 4
    assert sample["cut"].get("stroke-dasharray") is None
    bar = root.find(".//s:g[@id='scale-bar']", NS)
    length = float(bar.get("data-length-mm"))
    line = bar.find("s:line[@class='bar']", NS)
    assert float(line.get("x2")) - float(line.get("x1")) == pytest.approx(length, abs=1e-3)
    assert "".join(bar.itertext()).strip() == f"{length:g} mm"
    # the pattern is 50 mm wide: a round length near a quarter of it
    assert length == 10.0
    # legend and scale bar lie below the pattern, inside the drawing
    ys = [float(e.get("y1")) for e in root.iter("{%s}line" % NS["s"]) if (e.get("id") or "").startswith("h")]
    assert float(line.get("y1")) > max(ys) and float(line.get("y1")) < h_mm


def test_nice_length_and_ticks_hand_cases():
    assert [nice_length(x) for x in (19.0, 20.0, 0.37, 7.0)] == [10.0, 20.0, 0.2, 5.0]
    np.testing.assert_allclose(nice_ticks(7.82), [0, 2, 4, 6, 8])
    np.testing.assert_allclose(nice_ticks(0.73), [0, 0.2, 0.4, 0.6, 0.8])
    np.testing.assert_allclose(nice_ticks(11.0), [0, 2.5, 5, 7.5, 10, 12.5])
    np.testing.assert_allclose(nice_ticks(4.0), [0, 1, 2, 3, 4])
    assert [tick_label(t, nice_ticks(11.0)) for t in nice_ticks(11.0)][:2] == ["0.0", "2.5"]
    assert tick_label(0.4, nice_ticks(0.73)) == "0.4"
    assert nice_ticks(0.0).tolist() == nice_ticks(3e-16).tolist() == [0.0, 1.0]  # an exact design: nothing to show
    np.testing.assert_allclose(nice_ticks(3e-6), [0, 1e-6, 2e-6, 3e-6])
    assert nice_ticks(2.0).tolist() == [0.0, 0.5, 1.0, 1.5, 2.0]


def test_colour_bar_ticks_and_colours():
    bar = colour_bar(0.73, "distance (mm)", width_px=300)
    assert bar.top == pytest.approx(0.8) and bar.ticks[-1] >= 0.73
    px = np.asarray(bar.image.convert("RGB"))
    y = (bar.bar_y_px[0] + bar.bar_y_px[1]) // 2
    x0 = bar.tick_x_px[0]
    for t, x in zip(bar.ticks, bar.tick_x_px):
        # each tick sits where its value is along the bar (to half a pixel), and the bar's colour there is the
        # colour a face of that pixel's value gets
        assert abs((x - x0) - t / bar.top * 299) <= 0.5
        np.testing.assert_array_equal(px[y, x], colormap(np.array([(x - x0) / 299]))[0])
        assert (px[bar.bar_y_px[1] + 2, x] < 60).all()  # the tick mark below the bar
    np.testing.assert_allclose(np.diff(bar.tick_x_px), np.diff(bar.tick_x_px)[0], atol=1)


def test_preview_colour_bar_in_mm(tmp_path):
    """Faces at known heights above a flat input: the preview's bar runs to the tick at or above the largest
    distance in mm."""
    V, F = grid_mesh(4, 4, size=3.0)
    X = V.copy()
    X[:, 2] = 0.01 * np.arange(len(V)) % 0.07  # up to 0.06 model units above the input
    d = SimpleNamespace(input=SimpleNamespace(V=V, F=F), X=X, F=F, metrics={})
    bar = render_preview_png(tmp_path / "p.png", d, size=200, unit_mm=40.0)
    dmax_mm = 40.0 * X[F].mean(axis=1)[:, 2].max()
    assert bar.ticks[-1] >= dmax_mm > bar.ticks[-2]
    assert Image.open(tmp_path / "p.png").size[1] > 200 + bar.image.height


def test_render_pattern_svg_of_a_design(grid, tmp_path):
    """A design object: cut sides (input edge interior) apart from the outline, overlaps filled, rigid by angle."""
    P, F, hv, ang, boundary = grid
    # the input has two more faces, beyond the pattern's boundary edges (0, 1) and (1, 2): those input edges are
    # interior, so the two pattern edges are the sides of cuts; every other boundary edge is the outline
    Vin = np.vstack([np.column_stack([P, np.zeros(len(P))]), [[10.0, -10.0, 0.0]]])
    extra = np.array([[1, 0, len(P)], [2, 1, len(P)]])
    d = SimpleNamespace(P=P, F=F, vertex_source=np.arange(len(P)),
                        input=SimpleNamespace(V=Vin, F=np.vstack([F, extra])),
                        hinges=SimpleNamespace(v0=hv[:, 0], v1=hv[:, 1], angle_rad=ang),
                        metrics={"final": {"overlapping_face_pairs": [[3, 4]]}})
    render_pattern_svg(tmp_path / "pattern.svg", d, unit_mm=2.0, rigid_below_rad=0.7)
    root = parse((tmp_path / "pattern.svg").read_text())
    groups = {g.get("class"): g for g in root.findall("s:g", NS) if g.get("class")}
    # the two cut sides: 20 mm each (10 model units at 2 mm), along the pattern's y = 0 row, which the flipped
    # drawing puts lowest (largest y) of all the hinges' ends
    ends = [float(e.get(k)) for e in groups["hinge mountain"] for k in ("y1", "y2")]
    for e in groups["cut"]:
        x1, y1, x2, y2 = (float(e.get(k)) for k in ("x1", "y1", "x2", "y2"))
        assert abs(abs(x2 - x1) - 20.0) < 1e-3 and abs(y1 - y2) < 1e-9 and y1 >= max(ends) - 1e-9
    assert len(groups["cut"]) == 2 and len(groups["outline"]) == len(boundary) - 2
    assert len(groups["overlap"]) == 2
    # |0.6| <= 0.7: the valleys are rigid now; only the mountains stay
    assert "hinge valley" not in groups
    assert len(groups["hinge rigid"]) == int((np.abs(ang) <= 0.7).sum())
    assert float(root.get("width").removesuffix("mm")) > 2 * 50.0  # drawn in mm: 2 mm per model unit
