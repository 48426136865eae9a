"""Pixel-level checks of the masks: size, every hinge gap, cured area, constraining sides, front/back registration."""

import cv2
import numpy as np
import pytest
import yaml

from calibration import Calibration
from fab.bundle_io import read_bundle
from fab.masks import disc, measure_gaps, pitch_along
from fab.plan import make_plan
from fab.printer_profile import profile_from_dict
from fab.raster import signed_area
from synth import grid, hexagon_fan, interior, make_bundle, strip, strip_angles

CAL = Calibration.paper_default()


def _rotate(P, deg):
    t = np.radians(deg)
    return P @ np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]]).T


def _profile(d, **proj):
    d = yaml.safe_load(yaml.safe_dump(d))
    d["projector"].update(proj)
    return profile_from_dict(d, "test.yaml")


def _fan_angles(topo):
    ang = np.zeros(len(topo.E))
    inner = np.flatnonzero(interior(topo))
    ang[inner] = np.radians([40, -55, 70, -85, 100, -45][:len(inner)])
    return ang


PATTERNS = {
    "strip": lambda: (strip(4, 10.0), None),
    "strip_rotated_30": lambda: ((_rotate(strip(4, 10.0)[0], 30), strip(4, 10.0)[1]), None),
    "hexagon_fan": lambda: (hexagon_fan(15.0), _fan_angles),
}


@pytest.fixture(params=sorted(PATTERNS))
def planned(request, tmp_path, small_printer):
    (P, F), angf = PATTERNS[request.param]()
    angf = angf or strip_angles(strip(4, 10.0)[0])
    make_bundle(tmp_path / "b", P, F, angf)
    prof = _profile(small_printer[1], pitch_x_um=50.0, pitch_y_um=50.0)
    return make_plan(read_bundle(tmp_path / "b"), prof, CAL), prof


def test_every_mask_is_exactly_the_projector_size(planned):
    plan, prof = planned
    assert set(plan.masks) == {"body_front", "constraining_front", "body_back", "constraining_back"}
    for m in plan.masks.values():
        assert m.shape == (prof.height_px, prof.width_px) and m.dtype == np.uint8


def test_each_hinge_gap_measures_its_width_within_one_pixel(planned):
    plan, prof = planned
    w = plan.widths
    active = np.nonzero(w.n_px > 0)[0]
    assert len(active) >= 3
    pitch = (prof.pitch_x_mm, prof.pitch_y_mm)
    edges = plan.edges.runs[plan.hinge_edges[active]]
    meas, p_n = measure_gaps(plan.masks["body_front"], plan.Q, edges, w.realized_width_mm[active], pitch)
    err_px = (meas - w.realized_width_mm[active]) / p_n
    assert np.all(np.abs(err_px) < 1.0), err_px
    # in fact far better than a pixel: grayscale edges carry the sub-pixel position
    assert np.all(np.abs(err_px) < 0.2), err_px
    # the design width is met to half a pixel by quantization
    assert np.all(np.abs(w.realized_width_mm[active] - w.width_mm[active]) <= 0.5 * p_n + 1e-9)


def test_cured_area_equals_polygon_area_within_perimeter_bound(planned):
    from shapely.geometry import Polygon
    from shapely.ops import unary_union

    plan, prof = planned
    g = plan.geometry
    px = prof.pitch_x_mm
    body = unary_union([Polygon(t) for t in g.panels[g.panel_ok]]).difference(
        unary_union([Polygon(q) for q in g.gaps]))
    fids = [Polygon(disc(c, g.fiducial_radius_mm)[0]) for c in g.fiducials]
    area = body.area + sum(f.area for f in fids)
    per = body.length + sum(f.length for f in fids)
    for key in ("body_front", "body_back"):
        cured = plan.masks[key].sum(dtype=np.float64) / 255 * px * px
        # each boundary point may be off by half a fine pixel at most
        assert abs(cured - area) <= per * px * 0.5 / prof.masks["supersample"], (cured, area)
    # the polygon sum and the union agree where no panel overlaps another
    assert np.abs(signed_area(g.panels[g.panel_ok])).sum() >= body.area - 1e-9


def _mid(plan, k):
    a, b = plan.edges.runs[plan.hinge_edges[k]]
    return (plan.Q[a] + plan.Q[b]) / 2


def test_constraining_strips_go_opposite_the_fold(tmp_path, small_printer):
    P, F = strip(4, 10.0)
    make_bundle(tmp_path / "b", P, F, strip_angles(P, (1, -1, 1)))
    prof = _profile(small_printer[1])
    plan = make_plan(read_bundle(tmp_path / "b"), prof, CAL)
    W = prof.width_px
    front, back = plan.masks["constraining_front"], plan.masks["constraining_back"][:, ::-1]  # back seen as front
    valleys = np.nonzero((plan.widths.n_px > 0) & (plan.widths.angle_rad > 0))[0]
    mountains = np.nonzero((plan.widths.n_px > 0) & (plan.widths.angle_rad < 0))[0]
    assert len(valleys) == 2 and len(mountains) == 1
    for k in valleys:
        c, r = (_mid(plan, k) / prof.pitch_x_mm).astype(int)
        assert back[r, c] == 255 and front[r, c] == 0
    for k in mountains:
        c, r = (_mid(plan, k) / prof.pitch_x_mm).astype(int)
        assert front[r, c] == 255 and back[r, c] == 0
    # the strip is the gap plus the margin on each side: measure across the (vertical) hinge
    k = mountains[0]
    c, r = (_mid(plan, k) / prof.pitch_x_mm).astype(int)
    width_px = front[r, c - 80:c + 80].sum() / 255
    expect = (plan.widths.realized_width_mm[k] + 2 * prof.masks["constraining_margin_mm"]) / prof.pitch_x_mm
    assert abs(width_px - expect) < 1.0
    assert W == front.shape[1]


def _blobs(img):
    """Gray-weighted centroids (x, y) of connected cured regions, in pixel-centre coordinates."""
    n, lab, stats, _ = cv2.connectedComponentsWithStats((img > 0).astype(np.uint8), connectivity=8)
    out = []
    for i in range(1, n):
        ys, xs = np.nonzero(lab == i)
        w = img[ys, xs].astype(float)
        out.append((np.sum(xs * w) / w.sum(), np.sum(ys * w) / w.sum(), stats[i, cv2.CC_STAT_AREA]))
    return np.array(out)


@pytest.mark.parametrize("mirror_x,mirror_y,flip", [(False, False, "vertical"), (True, False, "vertical"),
                                                    (False, True, "horizontal"), (True, True, "vertical")])
def test_front_and_back_register_after_the_flip(tmp_path, small_printer, mirror_x, mirror_y, flip):
    P, F = grid(3, 2, 9.0)
    P = _rotate(P, 17) + [3.3, 1.1]
    make_bundle(tmp_path / "b", P, F, lambda topo: np.where(interior(topo), np.radians(60.0), 0.0)
                * np.where(np.arange(len(topo.E)) % 2, 1, -1))
    d = yaml.safe_load(yaml.safe_dump(small_printer[1]))
    d["flip_axis"] = flip
    prof = _profile(d, mirror_x=mirror_x, mirror_y=mirror_y, pitch_x_um=50.0, pitch_y_um=50.0)
    plan = make_plan(read_bundle(tmp_path / "b"), prof, CAL)
    W, H = prof.width_px, prof.height_px

    def physical(img):  # undo the projector's optics: what lands on the build plane
        img = img[:, ::-1] if mirror_x else img
        return img[::-1] if mirror_y else img

    def flip_back(xy):  # a back-side pixel position -> where that film point is when the front faces the projector
        xy = xy.copy()
        if flip == "vertical":
            xy[:, 0] = (W - 1) - xy[:, 0]
        else:
            xy[:, 1] = (H - 1) - xy[:, 1]
        return xy

    for kind in ("body", "constraining"):
        front = _blobs(physical(plan.masks[f"body_front" if kind == "body" else "constraining_front"]))
        back = _blobs(physical(plan.masks["body_back"]))
        if kind == "constraining":
            break
        fb = flip_back(back[:, :2])
        # every front feature has a back feature within one pixel, and vice versa
        dist = np.linalg.norm(front[:, None, :2] - fb[None, :, :2], axis=2)
        assert len(front) == len(back) >= 4
        assert dist.min(1).max() < 1.0 and dist.min(0).max() < 1.0
    # fiducials on every layer, all registered
    fids = [_blobs(physical(plan.masks[k])) for k in plan.masks]
    fid_px = plan.geometry.fiducials / prof.pitch_x_mm - 0.5
    for k, b in zip(plan.masks, fids):
        pts = b[:, :2] if k.endswith("front") else flip_back(b[:, :2])
        for c in fid_px:
            assert np.linalg.norm(pts - c, axis=1).min() < 1.0, (k, c)
    # and pixel by pixel the flipped back body mask is the front body mask
    fb_img = physical(plan.masks["body_back"])
    fb_img = fb_img[:, ::-1] if flip == "vertical" else fb_img[::-1]
    diff = np.abs(fb_img.astype(int) - physical(plan.masks["body_front"]).astype(int))
    # rendered independently from mirrored geometry: an edge moves at most a quarter pixel (fill rounding)
    assert diff.max() <= 64
    assert diff.sum() / 255 < 0.05 * (physical(plan.masks["body_front"]) > 0).sum()


def test_anisotropic_pitch_gaps(tmp_path, small_printer):
    P, F = strip(4, 10.0)
    P = _rotate(P, 25)
    make_bundle(tmp_path / "b", P, F, strip_angles(strip(4, 10.0)[0]))
    prof = _profile(small_printer[1], pitch_x_um=48.0, pitch_y_um=53.0)
    plan = make_plan(read_bundle(tmp_path / "b"), prof, CAL)
    w = plan.widths
    active = np.nonzero(w.n_px > 0)[0]
    edges = plan.edges.runs[plan.hinge_edges[active]]
    meas, p_n = measure_gaps(plan.masks["body_front"], plan.Q, edges, w.realized_width_mm[active],
                             (prof.pitch_x_mm, prof.pitch_y_mm))
    assert np.all(np.abs(meas - w.realized_width_mm[active]) / p_n < 0.25)
    n = plan.Q[edges[:, 1]] - plan.Q[edges[:, 0]]
    n = np.stack([-n[:, 1], n[:, 0]], 1) / np.linalg.norm(n, axis=1)[:, None]
    np.testing.assert_allclose(p_n, pitch_along(n, (0.048, 0.053)))
    assert 0.048 < p_n.min() and p_n.max() < 0.053


def test_rigidly_joined_panels_have_no_seam(tmp_path, small_printer):
    P, F = grid(6, 4, 6.0)
    P = _rotate(P, 11.0)
    rng = np.random.default_rng(3)
    make_bundle(tmp_path / "b", P, F, lambda topo: np.where(interior(topo) & (rng.random(len(topo.E)) < 0.3),
                                                            np.radians(70.0), 0.0))
    plan = make_plan(read_bundle(tmp_path / "b"), _profile(small_printer[1]), CAL)
    a = plan.masks["body_front"]
    nb = cv2.filter2D((a == 255).astype(np.float32), -1, np.ones((3, 3), np.float32))
    seam = (a > 0) & (a < 255) & (nb >= 7)  # a gray pixel inside white: a crack between joined faces
    assert seam.sum() == 0


def test_a_slit_closed_in_the_pattern_keeps_bare_film_between_its_sides(tmp_path, small_printer):
    """A slit whose two sides lie on one line in the pattern (design.kirigami's closed slits) is printed with
    ``cut_clearance_mm`` of bare film across it; without the clearance the panels would cure into one piece. The
    input's own boundary keeps its panels up to the edge."""
    from design.bundle import write_bundle_arrays
    from design.cuts import open_edges, path_edges
    from design.topology import topology
    from fab.plan import cut_side_edges

    P, F = grid(6, 4, 6.0)
    row = 2 * 7  # the vertices of the grid's middle row: x = 0, 6, ..., 36 at y = 12
    cm = open_edges(F, len(P), path_edges(list(range(row + 1, row + 6))))  # x = 6 .. 30, tip to tip
    Pc = P[cm.parent]
    topo = topology(cm.F, len(Pc))
    assert len(cut_side_edges(topo, cm.parent)) == 8  # four slit edges, two sides each
    assert len(cut_side_edges(topo, np.arange(len(Pc)))) == 0  # no two boundary edges from one input edge
    inner = np.flatnonzero(interior(topo))
    X = np.column_stack([Pc, np.zeros(len(Pc))])
    rows = {}
    for clearance in (0.2, 0.0):
        d = yaml.safe_load(yaml.safe_dump(small_printer[1]))
        d["masks"]["cut_clearance_mm"] = clearance
        write_bundle_arrays(tmp_path / f"b{clearance}", Pc, cm.F, X, topo.E[inner], np.zeros(len(inner)),
                            extra_report={"vertex_source": cm.parent.tolist()})
        prof = _profile(d, pitch_x_um=50.0, pitch_y_um=50.0)
        plan = make_plan(read_bundle(tmp_path / f"b{clearance}"), prof, CAL)
        # the column through the slit's middle (x = 18), rows from y = 9 to 15 mm in the pattern
        u, v = plan.Q[row + 3]
        j = int(u / prof.pitch_x_mm)
        i0 = int(v / prof.pitch_y_mm)
        rows[clearance] = plan.masks["body_front"][i0 - 60:i0 + 60, j]
        edge_j = int(plan.Q[row, 0] / prof.pitch_x_mm)  # the input's own boundary at x = 0
        assert plan.masks["body_front"][i0 - 20:i0 + 20, edge_j + 1].min() == 255
    assert rows[0.0].min() == 255  # no clearance: one printed piece across the closed slit
    dark = np.flatnonzero(rows[0.2] < 128)
    assert 3 <= len(dark) <= 5 and abs(dark.mean() - 60) <= 1  # 0.2 mm at 50 um, centred on the slit
    assert rows[0.2][:50].min() == 255 and rows[0.2][70:].min() == 255
