"""The film cut file: SVG and DXF of the film piece's outline, the pattern's boundary loops (every cut, interior
slits included) and the fiducial marks, at scale in millimetres.

Frame: the film seen from its front side as placed on the printer. SVG: x = u, y = v (y down, like the build
plane seen from the projector, which looks at the front). DXF: x = u, y = image height - v (y up). One unit = 1 mm.
Layers/classes: ``CUT`` (the pattern's boundary), ``OUTLINE`` (the film piece), ``FIDUCIAL`` (marks, not cut).
"""

from __future__ import annotations

import pathlib

import numpy as np


def write_svg(path, loops_mm: list[np.ndarray], outline_mm: np.ndarray, fiducials_mm: np.ndarray,
              fid_radius_mm: float, size_mm: tuple[float, float]) -> None:
    """Write an SVG with ``width``/``height`` in mm and a viewBox in mm (1 user unit = 1 mm)."""
    W, H = size_mm
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W:.4f}mm" height="{H:.4f}mm" '
           f'viewBox="0 0 {W:.4f} {H:.4f}">',
           '<style>.cut{fill:none;stroke:#d00;stroke-width:0.1}.outline{fill:none;stroke:#00d;stroke-width:0.1}'
           '.fiducial{fill:none;stroke:#080;stroke-width:0.1}</style>']
    for L in [outline_mm] + list(loops_mm):
        cls = "outline" if L is outline_mm else "cut"
        pts = " ".join(f"{x:.4f},{y:.4f}" for x, y in L)
        out.append(f'<polygon class="{cls}" points="{pts}"/>')
    for x, y in fiducials_mm:
        out.append(f'<circle class="fiducial" cx="{x:.4f}" cy="{y:.4f}" r="{fid_radius_mm:.4f}"/>')
    out.append("</svg>")
    pathlib.Path(path).write_text("\n".join(out) + "\n")


def write_dxf(path, loops_mm, outline_mm, fiducials_mm, fid_radius_mm, size_mm) -> None:
    """Write a DXF (R2010, $INSUNITS = mm) with closed LWPOLYLINEs on CUT/OUTLINE and CIRCLEs on FIDUCIAL."""
    import ezdxf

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
    doc.saveas(str(path))
