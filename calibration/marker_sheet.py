"""Printable sheets of the coupon's ArUco markers (DICT_4X4_50) at scale: PNG (dpi recorded) and SVG (mm).

For sticking markers onto panels whose resin cannot carry them: marker j goes centred on its panel, on the
front (+z) side, with its top edge toward the pattern's +y, the same way up as its label. Sheets are A4
(190 x 277 mm usable); a coupon whose markers do not fit one sheet gets more pages (markers.png, markers-p2.png...).
"""

from __future__ import annotations

import io
import logging
import os
import pathlib

import cv2
import numpy as np
from PIL import Image, ImageDraw, ImageFont

from calibration.atomic_write import atomic_write

log = logging.getLogger(__name__)

MODULES = 6  # a 4x4 marker plus its one-module black border
PAGE_MM = (190.0, 277.0)  # A4 less margins
MARGIN_MM = 5.0
LABEL_MM = 6.0  # space under each marker for its label
FOOTER_MM = 16.0


def aruco_dictionary():
    return cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50)


def marker_modules(marker_id: int) -> np.ndarray:
    """(6, 6) uint8 array of 0 (black) / 255 (white) for marker ``marker_id``."""
    return cv2.aruco.generateImageMarker(aruco_dictionary(), int(marker_id), MODULES, borderBits=1)


def labels_for(marker_ids, hinge_of) -> list[str]:
    return [f"H{hinge_of(m)} {'AB'[m % 2]}  #{m}" for m in marker_ids]


def _cell(side_mm: float) -> tuple[float, float]:
    quiet = side_mm / MODULES  # one white module each side: the cut line
    return side_mm + 2 * quiet + 3.0, side_mm + 2 * quiet + LABEL_MM


def _capacity(side_mm: float) -> tuple[int, int]:
    cw, ch = _cell(side_mm)
    cols = max(1, int((PAGE_MM[0] - 2 * MARGIN_MM) // cw))
    rows = max(1, int((PAGE_MM[1] - 2 * MARGIN_MM - FOOTER_MM) // ch))
    return cols, rows


def write_sheets(directory: str | os.PathLike, marker_ids, labels, side_mm: float, dpi: int = 600) -> list[str]:
    """Write markers.png/.svg (and markers-p2.png/.svg ... when needed) into ``directory``; returns the paths."""
    d = pathlib.Path(directory)
    cols, rows = _capacity(side_mm)
    per = cols * rows
    ids, labels = list(marker_ids), list(labels)
    out = []
    pages = max(1, -(-len(ids) // per))
    for p in range(pages):
        stem = "markers" if p == 0 else f"markers-p{p + 1}"
        chunk = slice(p * per, (p + 1) * per)
        note = f"page {p + 1} of {pages}" if pages > 1 else ""
        write_png(d / f"{stem}.png", ids[chunk], labels[chunk], side_mm, dpi=dpi, note=note)
        write_svg(d / f"{stem}.svg", ids[chunk], labels[chunk], side_mm, note=note)
        out += [str(d / f"{stem}.png"), str(d / f"{stem}.svg")]
    return out


def _layout(n: int, side_mm: float):
    cols, _ = _capacity(side_mm)
    cw, ch = _cell(side_mm)
    rows = -(-n // cols)
    quiet = side_mm / MODULES
    pos = [(MARGIN_MM + quiet + (i % cols) * cw, MARGIN_MM + quiet + (i // cols) * ch) for i in range(n)]
    return pos, PAGE_MM[0], min(PAGE_MM[1], 2 * MARGIN_MM + rows * ch + FOOTER_MM)


def write_png(path, marker_ids, labels, side_mm: float, dpi: int = 600, note: str = "") -> None:
    """One sheet as PNG with ``dpi`` recorded; a 50 mm scale bar checks the print scale."""
    px = dpi / 25.4
    pos, W_mm, H_mm = _layout(len(marker_ids), side_mm)
    img = Image.new("L", (int(round(W_mm * px)), int(round(H_mm * px))), 255)
    draw = ImageDraw.Draw(img)
    font = ImageFont.load_default(size=max(10, int(2.8 * px)))
    side_px = int(round(side_mm * px))
    q = side_mm / MODULES * px
    for (x_mm, y_mm), m, label in zip(pos, marker_ids, labels):
        x0, y0 = int(round(x_mm * px)), int(round(y_mm * px))
        big = cv2.resize(marker_modules(m), (side_px, side_px), interpolation=cv2.INTER_NEAREST)
        img.paste(Image.fromarray(big), (x0, y0))
        draw.rectangle([x0 - q, y0 - q, x0 + side_px + q, y0 + side_px + q], outline=170, width=max(1, int(0.15 * px)))
        draw.text((x0, y0 + side_px + q + 0.8 * px), label, fill=0, font=font)
    y = (H_mm - FOOTER_MM + 6) * px
    draw.line([(MARGIN_MM * px, y), ((MARGIN_MM + 50) * px, y)], fill=0, width=max(1, int(0.4 * px)))
    draw.text((MARGIN_MM * px, y + 1.5 * px), f"50 mm at {dpi} dpi; DICT_4X4_50 markers {side_mm:g} mm; print at "
              f"100 %, cut on the grey lines  {note}", fill=0, font=font)
    buf = io.BytesIO()
    img.save(buf, format="PNG", dpi=(dpi, dpi))
    atomic_write(path, buf.getvalue())


def write_svg(path, marker_ids, labels, side_mm: float, note: str = "") -> None:
    """One sheet as SVG in mm: each black marker module a square."""
    pos, W, H = _layout(len(marker_ids), side_mm)
    mod = side_mm / MODULES
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W:.3f}mm" height="{H:.3f}mm" viewBox="0 0 {W:.3f} {H:.3f}">',
           f'<rect width="{W:.3f}" height="{H:.3f}" fill="white"/>']
    for (x0, y0), m, label in zip(pos, marker_ids, labels):
        out.append(f'<rect x="{x0 - mod:.4f}" y="{y0 - mod:.4f}" width="{side_mm + 2 * mod:.4f}" '
                   f'height="{side_mm + 2 * mod:.4f}" fill="none" stroke="#aaaaaa" stroke-width="0.15"/>')
        for yy, xx in zip(*np.nonzero(marker_modules(m) == 0)):
            out.append(f'<rect x="{x0 + xx * mod:.4f}" y="{y0 + yy * mod:.4f}" width="{mod:.4f}" '
                       f'height="{mod:.4f}" fill="black"/>')
        out.append(f'<text x="{x0:.3f}" y="{y0 + side_mm + mod + 3.5:.3f}" font-size="2.8" '
                   f'font-family="sans-serif">{label}</text>')
    y = H - FOOTER_MM + 6
    out.append(f'<line x1="{MARGIN_MM}" y1="{y:.3f}" x2="{MARGIN_MM + 50}" y2="{y:.3f}" stroke="black" stroke-width="0.4"/>')
    out.append(f'<text x="{MARGIN_MM}" y="{y + 4:.3f}" font-size="2.8" font-family="sans-serif">50 mm; DICT_4X4_50 '
               f'markers {side_mm:g} mm; print at 100 %, cut on the grey lines  {note}</text>')
    out.append("</svg>")
    atomic_write(path, "\n".join(out) + "\n")
