"""The shaded preview of a design (PNG): the input in grey beside the folded shape coloured by its distance to the
input, over a colour bar in mm; and the raster pieces fab's report draws with (the colour map, fonts, ticks,
the view). The pattern to scale is :mod:`design.render`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from design.closest_point import ClosestPoint
from design.render import overlap_faces

_RAMP = np.array([[48, 18, 59], [70, 107, 227], [41, 187, 236], [112, 236, 112], [237, 208, 58], [240, 96, 36],
                  [122, 4, 3]], dtype=np.float64)  # a turbo-like ramp: low = dark blue, high = dark red


def colormap(t: np.ndarray) -> np.ndarray:
    """(k, 3) uint8 colours for values t in [0, 1]."""
    t = np.clip(np.nan_to_num(np.asarray(t, dtype=np.float64)), 0, 1) * (len(_RAMP) - 1)
    i = np.minimum(t.astype(int), len(_RAMP) - 2)
    f = (t - i)[:, None]
    return ((1 - f) * _RAMP[i] + f * _RAMP[i + 1]).astype(np.uint8)


def font(size_px: int):
    """A scalable font of ``size_px`` pixels (Pillow's bundled one), or its bitmap font where FreeType is absent."""
    try:
        return ImageFont.load_default(size=size_px)
    except (TypeError, OSError):
        return ImageFont.load_default()


def nice_ticks(vmax: float, target: int = 5, zero: float = 1e-9) -> np.ndarray:
    """Ticks 0, s, 2s, ... up to the first at or above ``vmax``, with s 1, 2, 2.5 or 5 times a power of ten and at
    most ``target`` steps. ``vmax`` at or below ``zero`` (round-off of an exact design, in mm) gives [0, 1]."""
    if not vmax > zero:
        return np.array([0.0, 1.0])
    p = 10.0 ** np.floor(np.log10(vmax / target))
    step = next(m * p for m in (1, 2, 2.5, 5, 10, 20) if vmax / (m * p) <= target + 1e-9)
    n = max(1, int(np.ceil(vmax / step - 1e-9)))
    return np.array([float(f"{k * step:.12g}") for k in range(n + 1)])


def tick_label(value: float, ticks: np.ndarray) -> str:
    """``value`` with as many decimals as the finest tick needs."""
    dec = max(len(np.format_float_positional(float(t), trim="-").partition(".")[2]) for t in ticks)
    return f"{value:.{dec}f}"


@dataclass(frozen=True)
class ColourBar:
    """A colour bar strip: its image, the value at its right end, the ticks and where they are (pixels).

    Faces are coloured ``colormap(value / top)``: the bar's right end is its last tick, at or above the largest
    value, so every tick is labelled.
    """

    image: Image.Image
    top: float
    ticks: np.ndarray
    tick_x_px: np.ndarray
    bar_y_px: tuple[int, int]


def colour_bar(vmax: float, label: str, width_px: int = 420, pad_px: int = 12) -> ColourBar:
    """A horizontal colour bar from 0 to the tick at or above ``vmax``, ticks labelled below it, ``label`` above."""
    ticks = nice_ticks(vmax)
    top = float(ticks[-1])
    fnt = font(13)
    h = 66
    img = Image.new("RGB", (width_px + 2 * pad_px, h), "white")
    d = ImageDraw.Draw(img)
    d.text((pad_px, 2), label, fill="black", font=fnt)
    y0, y1 = 22, 36
    cols = colormap(np.linspace(0, 1, width_px))
    for i, c in enumerate(cols):
        d.line([(pad_px + i, y0), (pad_px + i, y1)], fill=tuple(int(v) for v in c))
    xs = pad_px + np.rint(ticks / top * (width_px - 1)).astype(int)
    for t, x in zip(ticks, xs):
        d.line([(x, y1), (x, y1 + 5)], fill="black")
        text = tick_label(t, ticks)
        tw = d.textlength(text, font=fnt)
        d.text((min(max(x - tw / 2, 0), img.width - tw), y1 + 7), text, fill="black", font=fnt)
    return ColourBar(image=img, top=top, ticks=ticks, tick_x_px=xs, bar_y_px=(y0, y1))


def view_basis(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Rows: screen x, screen y, view direction (toward the viewer), from the area-weighted mean normal."""
    T = V[F]
    n = np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]).sum(0)
    z = n / np.linalg.norm(n) if np.linalg.norm(n) > 1e-12 else np.array([0.0, 0.0, 1.0])
    # a little oblique so relief shows
    up = np.array([0.0, 1.0, 0.0]) if abs(z[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x = np.cross(up, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    c, s = np.cos(0.35), np.sin(0.35)
    z2 = c * z + s * x
    x2 = np.cross(y, z2)
    return np.stack([x2, y, z2])


def _draw(img, V, F, basis, colors, box, lo, scale):
    d = ImageDraw.Draw(img)
    S = V @ basis.T
    T = S[F]
    n = np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0])
    shade = 0.35 + 0.65 * np.abs(n[:, 2]) / np.maximum(np.linalg.norm(n, axis=1), 1e-300)
    order = np.argsort(T[:, :, 2].mean(1))  # painter's algorithm: far first
    x0, y0 = box
    for f in order:
        pts = [(x0 + (p[0] - lo[0]) * scale, y0 + (p[1] - lo[1]) * -scale) for p in T[f]]
        col = tuple(int(c * shade[f]) for c in colors[f])
        d.polygon(pts, fill=col)


def render_preview_png(path, design, size: int = 640, unit_mm: float = 1.0) -> ColourBar:
    """Input (grey) and folded shape coloured by the distance of each face's centre to the input, side by side,
    over a colour bar in mm with labelled ticks. Returns the colour bar (its ticks and scale)."""
    Vin, Fin = design.input.V, design.input.F
    X, F = design.X, design.F
    tree = ClosestPoint(Vin, Fin)
    dist = tree.query(X[F].mean(axis=1))[0] * unit_mm
    basis = view_basis(Vin, Fin)
    S = np.vstack([Vin, X]) @ basis.T
    lo, hi = S[:, :2].min(0), S[:, :2].max(0)
    scale = 0.9 * size / float(max(hi - lo))
    bar = colour_bar(float(dist.max()), "distance of each panel's centre to the input (mm)")
    foot = bar.image.height + 26
    img = Image.new("RGB", (2 * size, size + foot), "white")
    ext = (hi - lo) * scale  # centre the picture in its half, both ways
    top = ((size - ext[0]) / 2, (size + ext[1]) / 2)
    _draw(img, Vin, Fin, basis, np.full((len(Fin), 3), 200, dtype=np.uint8), top, lo, scale)
    colors = colormap(dist / bar.top)
    pairs = overlap_faces(design.metrics)
    if len(pairs):  # faces whose pattern overlaps another: magenta, so a kept self-intersection shows
        colors[pairs] = (255, 0, 255)
    _draw(img, X, F, basis, colors, (size + top[0], top[1]), lo, scale)
    d = ImageDraw.Draw(img)
    fnt = font(14)
    d.text((10, size + 4), "input", fill="black", font=fnt)
    d.text((size + 10, size + 4), f"folded: largest {dist.max():.3g} mm"
           + (f"; magenta: {len(pairs)} faces of overlapping pattern pairs" if len(pairs) else ""),
           fill="black", font=fnt)
    img.paste(bar.image, (size, size + 24))
    img.save(path)
    return bar
