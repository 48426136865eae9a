"""The film cut file: SVG and DXF of the film piece's outline, the pattern's boundary loops (every cut, interior
slits included) and the fiducial marks, at scale in millimetres.

Frame: the film seen from its front side as placed on the printer. SVG: x = u, y = v (y down, like the build
plane seen from the projector, which looks at the front). DXF: x = u, y = image height - v (y up). One unit = 1 mm.
Layers/classes: ``CUT`` (the pattern's boundary), ``OUTLINE`` (the film piece), ``FIDUCIAL`` (marks, not cut).
"""

from __future__ import annotations

import pathlib

import numpy as np

from design.topology import Topology, boundary_loops, edge_index

def cut_loops(F: np.ndarray, topo: Topology) -> list[np.ndarray]:
    """The pattern's boundary loops (design.topology.boundary_loops, in the faces' direction), each starting at its
    edge of lowest id in ``topo`` and the loops in the order of those edges, so that the cut files list the cuts
    in an order of the pattern alone.

    Returns a list of (p,) int64 vertex ids.
    """
    loops = boundary_loops(F, topo.n_vertices)
    firsts = []
    for k, loop in enumerate(loops):
        ids = edge_index(topo, np.column_stack([loop, np.roll(loop, -1)]))
        i = int(np.argmin(ids))
        loops[k] = np.roll(loop, -i)
        firsts.append(ids[i])
    return [loops[k] for k in np.argsort(firsts, kind="stable")]


# stroke colour per class; given as attributes too (some cutter software ignores CSS and fills the shapes black)
SVG_STROKE = {"cut": "#d00", "outline": "#00d", "fiducial": "#080"}
SVG_STROKE_WIDTH_MM = 0.1


def write_svg(path, loops_mm: list[np.ndarray], outline_mm: np.ndarray, fiducials_mm: np.ndarray,
              fid_radius_mm: float, size_mm: tuple[float, float]) -> None:
    """Write an SVG with ``width``/``height`` in mm and a viewBox in mm (1 user unit = 1 mm).

    Every element carries its style twice: as presentation attributes (``stroke``, ``fill="none"``,
    ``stroke-width``), which every SVG reader applies, and through its class in a ``<style>`` sheet.
    """
    W, H = size_mm
    css = "".join(f".{c}{{fill:none;stroke:{col};stroke-width:{SVG_STROKE_WIDTH_MM:g}}}"
                  for c, col in SVG_STROKE.items())
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W:.4f}mm" height="{H:.4f}mm" '
           f'viewBox="0 0 {W:.4f} {H:.4f}">', f"<style>{css}</style>"]

    def style(cls):
        return f'class="{cls}" fill="none" stroke="{SVG_STROKE[cls]}" stroke-width="{SVG_STROKE_WIDTH_MM:g}"'

    for L in [outline_mm] + list(loops_mm):
        cls = "outline" if L is outline_mm else "cut"
        pts = " ".join(f"{x:.4f},{y:.4f}" for x, y in L)
        out.append(f'<polygon {style(cls)} points="{pts}"/>')
    for x, y in fiducials_mm:
        out.append(f'<circle {style("fiducial")} cx="{x:.4f}" cy="{y:.4f}" r="{fid_radius_mm:.4f}"/>')
    out.append("</svg>")
    pathlib.Path(path).write_text("\n".join(out) + "\n")


def write_dxf(path, loops_mm, outline_mm, fiducials_mm, fid_radius_mm, size_mm) -> None:
    """Write a DXF (R2010, $INSUNITS = mm) with closed LWPOLYLINEs on CUT/OUTLINE and CIRCLEs on FIDUCIAL.

    The drawing extents ($EXTMIN/$EXTMAX) are the entities' bounding box (computed by ``ezdxf.bbox``), and the
    view is zoomed to them, so a reader that trusts the header frames the part.
    """
    import ezdxf
    import ezdxf.bbox
    import ezdxf.zoom

    H = size_mm[1]
    doc = ezdxf.new("R2010")
    doc.units = ezdxf.units.MM
    doc.header["$INSUNITS"] = 4
    for name, color in (("CUT", 1), ("OUTLINE", 5), ("FIDUCIAL", 3)):
        doc.layers.add(name, color=color)
    msp = doc.modelspace()

    def up(P):
        return [(float(x), float(H - y)) for x, y in P]

    msp.add_lwpolyline(up(outline_mm), close=True, dxfattribs={"layer": "OUTLINE"})
    for L in loops_mm:
        msp.add_lwpolyline(up(L), close=True, dxfattribs={"layer": "CUT"})
    for c in up(fiducials_mm):
        msp.add_circle(c, fid_radius_mm, dxfattribs={"layer": "FIDUCIAL"})
    box = ezdxf.bbox.extents(msp)
    if box.has_data:
        lo, hi = (float(box.extmin.x), float(box.extmin.y), 0.0), (float(box.extmax.x), float(box.extmax.y), 0.0)
        doc.header["$EXTMIN"], doc.header["$EXTMAX"] = lo, hi
        msp.reset_extents(lo, hi)
        ezdxf.zoom.extents(msp)
    doc.saveas(str(path))
