"""A printable sheet of the coupon's ArUco markers (DICT_4X4_50) at scale, as PNG (with its dpi) and SVG (mm).

For sticking the markers onto panels whose resin cannot carry them: marker j goes centred on its panel with its
top edge toward the pattern's +y, the same way up as the label.
"""

from __future__ import annotations

import io
import logging
import os

import cv2
import numpy as np
from PIL import Image, ImageDraw

from calibration.atomic_write import atomic_write

log = logging.getLogger(__name__)

MODULES = 6  # a 4x4 marker plus its one-module black border


def aruco_dictionary():
    return cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50)


def marker_modules(marker_id: int) -> np.ndarray:
    """(6, 6) uint8 array of 0 (black) / 255 (white) for marker ``marker_id``."""
    return cv2.aruco.generateImageMarker(aruco_dictionary(), int(marker_id), MODULES, borderBits=1)


def _grid(n: int, side_mm: float):
    cell = side_mm * 1.6 + 6.0
    cols = max(1, int(180 // cell))  # fits an A4 sheet's printable width
    rows = (n + cols - 1) // cols
    return cell, cols, rows


def labels_for(marker_ids, hinge_of) -> list[str]:
    return [f"H{hinge_of(m)} {'AB'[m % 2]} #{m}" for m in marker_ids]


def write_png(path: str | os.PathLike, marker_ids, labels, side_mm: float, dpi: int = 600) -> None:
    """The sheet as PNG with ``dpi`` recorded; a 50 mm scale bar checks the print scale."""
    px = dpi / 25.4
    cell, cols, rows = _grid(len(marker_ids), side_mm)
    W, H = int(round((cols * cell + 10) * px)), int(round((rows * cell + 25) * px))
    img = Image.new("L", (W, H), 255)
    draw = ImageDraw.Draw(img)
    mod_px = max(1, int(round(side_mm * px / MODULES)))
    for i, (m, label) in enumerate(zip(marker_ids, labels)):
        r, c = divmod(i, cols)
        x0, y0 = int(round((5 + c * cell) * px)), int(round((5 + r * cell) * px))
        big = np.kron(marker_modules(m), np.ones((mod_px, mod_px), np.uint8))
        big = cv2.resize(big, (int(round(side_mm * px)),) * 2, interpolation=cv2.INTER_NEAREST)
        img.paste(Image.fromarray(big), (x0, y0))
        draw.text((x0, y0 + big.shape[0] + int(1.5 * px)), label, fill=0)
        q = int(round(side_mm / MODULES * px))  # cut line one module outside the marker (its quiet zone)
        draw.rectangle([x0 - q, y0 - q, x0 + big.shape[1] + q, y0 + big.shape[0] + q], outline=160)
    y = H - int(12 * px)
    draw.line([(int(5 * px), y), (int(55 * px), y)], fill=0, width=max(1, int(0.4 * px)))
    draw.text((int(5 * px), y + int(2 * px)), f"50 mm at {dpi} dpi; markers {side_mm:g} mm", fill=0)
    buf = io.BytesIO()
    img.save(buf, format="PNG", dpi=(dpi, dpi))
    atomic_write(path, buf.getvalue())


def write_svg(path: str | os.PathLike, marker_ids, labels, side_mm: float) -> None:
    """The sheet as SVG in mm: each marker module a black square."""
    cell, cols, rows = _grid(len(marker_ids), side_mm)
    W, H = cols * cell + 10, rows * cell + 25
    mod = side_mm / MODULES
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W:.3f}mm" height="{H:.3f}mm" viewBox="0 0 {W:.3f} {H:.3f}">',
           f'<rect width="{W:.3f}" height="{H:.3f}" fill="white"/>']
    for i, (m, label) in enumerate(zip(marker_ids, labels)):
        r, c = divmod(i, cols)
        x0, y0 = 5 + c * cell, 5 + r * cell
        out.append(f'<rect x="{x0 - mod:.4f}" y="{y0 - mod:.4f}" width="{side_mm + 2 * mod:.4f}" '
                   f'height="{side_mm + 2 * mod:.4f}" fill="none" stroke="#a0a0a0" stroke-width="0.1"/>')
        bits = marker_modules(m)
        for (yy, xx) in zip(*np.nonzero(bits == 0)):
            out.append(f'<rect x="{x0 + xx * mod:.4f}" y="{y0 + yy * mod:.4f}" width="{mod:.4f}" '
                       f'height="{mod:.4f}" fill="black"/>')
        out.append(f'<text x="{x0:.3f}" y="{y0 + side_mm + 4:.3f}" font-size="3">{label}</text>')
    out.append(f'<line x1="5" y1="{H - 12:.3f}" x2="55" y2="{H - 12:.3f}" stroke="black" stroke-width="0.4"/>')
    out.append(f'<text x="5" y="{H - 8:.3f}" font-size="3">50 mm; markers {side_mm:g} mm</text>')
    out.append("</svg>")
    atomic_write(path, "\n".join(out) + "\n")
