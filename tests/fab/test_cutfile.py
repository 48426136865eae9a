"""The film cut files read back as a cutter's software reads them: the SVG by an XML parse (styles as attributes,
not only CSS), the DXF by ezdxf (units, layers, and the drawing extents in the header)."""

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from fab.cutfile import write_dxf, write_svg

SVG_NS = "{http://www.w3.org/2000/svg}"
# an L-shaped cut loop, a slit's two lips as a second loop, the film outline, three fiducials (mm, y down)
LOOPS = [np.array([[20.0, 10.0], [60.0, 10.0], [60.0, 20.0], [30.0, 20.0], [30.0, 40.0], [20.0, 40.0]]),
         np.array([[40.0, 14.0], [50.0, 14.0], [50.0, 14.5], [40.0, 14.5]])]
OUTLINE = np.array([[12.0, 4.0], [68.0, 4.0], [68.0, 46.0], [12.0, 46.0]])
FIDUCIALS = np.array([[16.0, 8.0], [64.0, 8.0], [16.0, 42.0]])
R = 1.0
SIZE = (96.0, 54.0)


def test_svg_styles_are_attributes_on_every_shape(tmp_path):
    write_svg(tmp_path / "c.svg", LOOPS, OUTLINE, FIDUCIALS, R, SIZE)
    root = ET.parse(tmp_path / "c.svg").getroot()
    assert root.get("width") == "96.0000mm" and root.get("viewBox") == "0 0 96.0000 54.0000"
    shapes = [el for el in root.iter() if el.tag in (SVG_NS + "polygon", SVG_NS + "circle")]
    assert len(shapes) == 1 + len(LOOPS) + len(FIDUCIALS)
    colours = {"cut": "#d00", "outline": "#00d", "fiducial": "#080"}
    for el in shapes:
        # a reader that ignores <style> still draws a thin unfilled line, never a black fill
        assert el.get("fill") == "none" and el.get("stroke") == colours[el.get("class")]
        assert float(el.get("stroke-width")) == pytest.approx(0.1)
    polys = [el for el in shapes if el.tag == SVG_NS + "polygon"]
    assert [el.get("class") for el in polys] == ["outline", "cut", "cut"]
    pts = np.array([[float(v) for v in xy.split(",")] for xy in polys[1].get("points").split()])
    np.testing.assert_allclose(pts, LOOPS[0], atol=1e-4)


def test_dxf_extents_are_the_entities_bounding_box(tmp_path):
    import ezdxf

    write_dxf(tmp_path / "c.dxf", LOOPS, OUTLINE, FIDUCIALS, R, SIZE)
    doc = ezdxf.readfile(tmp_path / "c.dxf")
    assert doc.header["$INSUNITS"] == 4
    msp = doc.modelspace()
    # the bounding box from the entities themselves: polyline vertices and circles' centre +- radius
    pts = [np.array([p[:2] for p in e.get_points()]) for e in msp.query("LWPOLYLINE")]
    circ = [(np.array([e.dxf.center.x, e.dxf.center.y]), e.dxf.radius) for e in msp.query("CIRCLE")]
    lo = np.min([P.min(0) for P in pts] + [c - r for c, r in circ], axis=0)
    hi = np.max([P.max(0) for P in pts] + [c + r for c, r in circ], axis=0)
    np.testing.assert_allclose(np.array(doc.header["$EXTMIN"])[:2], lo, atol=1e-9)
    np.testing.assert_allclose(np.array(doc.header["$EXTMAX"])[:2], hi, atol=1e-9)
    # by hand: the outline is the outermost shape, flipped to y up (y = 54 - v)
    np.testing.assert_allclose(lo, [12.0, 54.0 - 46.0])
    np.testing.assert_allclose(hi, [68.0, 54.0 - 4.0])
    layers = sorted(e.dxf.layer for e in msp)
    assert layers == ["CUT"] * 2 + ["FIDUCIAL"] * 3 + ["OUTLINE"]


def test_job_cut_files_read_back(tmp_path, small_printer):
    """The job's own cut files: attributes on every SVG shape, DXF extents around its outline."""
    import ezdxf

    from fab.cli import main
    from synth import make_bundle, strip, strip_angles

    P, F = strip(4, 10.0)
    make_bundle(tmp_path / "design", P, F, strip_angles(P), unit_mm=0.5)
    assert main(["-q", "plan", str(tmp_path / "design"), "--printer", str(small_printer[0]),
                 "-o", str(tmp_path / "job")]) == 0
    root = ET.parse(tmp_path / "job" / "cut.svg").getroot()
    shapes = [el for el in root.iter() if el.tag in (SVG_NS + "polygon", SVG_NS + "circle")]
    assert shapes and all(el.get("fill") == "none" and el.get("stroke") for el in shapes)
    outline = next(el for el in shapes if el.get("class") == "outline")
    o = np.array([[float(v) for v in xy.split(",")] for xy in outline.get("points").split()])
    doc = ezdxf.readfile(tmp_path / "job" / "cut.dxf")
    lo, hi = np.array(doc.header["$EXTMIN"])[:2], np.array(doc.header["$EXTMAX"])[:2]
    np.testing.assert_allclose(lo, [o[:, 0].min(), 54.0 - o[:, 1].max()], atol=1e-3)
    np.testing.assert_allclose(hi, [o[:, 0].max(), 54.0 - o[:, 1].min()], atol=1e-3)
