"""Pictures a designer looks at before the numbers: the pattern to scale (SVG, mm) and a shaded preview (PNG).

The pattern follows the paper-craft convention, in line styles that survive a grey-scale print and colour
blindness: valley dashed (blue), mountain dash-dot (red), rigid (printed without a gap, no fold) dotted grey, cut
solid black, the sheet's outline solid grey, overlapping panels filled red. Every stroke colour has a WCAG 2
contrast ratio of at least :data:`MIN_CONTRAST` against the white page. Each hinge is a ``<line>`` with
``id="hN"``, N its row in hinges.csv (0-based) and so its id in the job (job.yaml ``hinges[].id``), and a
``<title>`` (a tooltip in a browser) with its fold; hinges are labelled with their number at their midpoint when
there are at most :data:`LABEL_MAX` of them (or the ones asked for), since more labels than that cover the
pattern. A legend and a scale bar in mm sit below the pattern. User units are millimetres.
"""

from __future__ import annotations

import html
from dataclasses import dataclass

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from design.closest_point import ClosestPoint
from design.topology import topology

_RAMP = np.array([[48, 18, 59], [70, 107, 227], [41, 187, 236], [112, 236, 112], [237, 208, 58], [240, 96, 36],
                  [122, 4, 3]], dtype=np.float64)  # a turbo-like ramp: low = dark blue, high = dark red

MIN_CONTRAST = 4.5   # WCAG 2 AA for text: every stroke of the pattern against white
LABEL_MAX = 400      # hinge numbers drawn as text up to this many hinges; beyond, tooltips and ids only
RIGID_TOL_RAD = 1e-9  # |angle| at or below this is a rigid hinge (two coplanar panels) unless told otherwise



@dataclass(frozen=True)
class LineStyle:
    """How one kind of line is drawn: its lightest and darkest stroke colour (0-255 sRGB; a hinge's colour runs
    between them with its |angle| over the largest), its width in units of the drawing's stroke, its dash pattern
    in units of the drawing's dash length (None: solid) and its line cap."""

    light: tuple[int, int, int]
    dark: tuple[int, int, int]
    width: float
    dash: tuple[float, ...] | None = None
    cap: str = "butt"


STYLES = {
    "valley": LineStyle((0x2F, 0x6B, 0xD6), (0x0B, 0x24, 0x6E), 1.0, (1.0, 0.6)),             # dashed
    "mountain": LineStyle((0xD0, 0x3A, 0x2F), (0x6E, 0x10, 0x0A), 1.0, (1.0, 0.4, 0.15, 0.4)),  # dash-dot
    "rigid": LineStyle((0x6B, 0x6B, 0x6B), (0x6B, 0x6B, 0x6B), 1.2, (0.05, 0.6), cap="round"),  # dotted
    "cut": LineStyle((0, 0, 0), (0, 0, 0), 2.0, cap="round"),
    "outline": LineStyle((0x4D, 0x4D, 0x4D), (0x4D, 0x4D, 0x4D), 1.6, cap="round"),
    "overlap": LineStyle((0xB0, 0x00, 0x00), (0xB0, 0x00, 0x00), 0.6),
}
OVERLAP_FILL = "#ff3030"
LEGEND = (("valley", "valley"), ("mountain", "mountain"), ("rigid", "rigid, no gap"), ("cut", "cut"),
          ("outline", "outline"), ("overlap", "overlapping panels"))


def colormap(t: np.ndarray) -> np.ndarray:
    """(k, 3) uint8 colours for values t in [0, 1]."""
    t = np.clip(np.nan_to_num(np.asarray(t, dtype=np.float64)), 0, 1) * (len(_RAMP) - 1)
    i = np.minimum(t.astype(int), len(_RAMP) - 2)
    f = (t - i)[:, None]
    return ((1 - f) * _RAMP[i] + f * _RAMP[i + 1]).astype(np.uint8)


def contrast_ratio(rgb, background=(255, 255, 255)) -> float:
    """WCAG 2 contrast ratio (1 to 21) of two sRGB colours given as 0-255 triples."""
    def luminance(c):
        c = np.asarray(c, dtype=np.float64) / 255.0
        lin = np.where(c <= 0.03928, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
        return float(lin @ [0.2126, 0.7152, 0.0722])

    a, b = sorted((luminance(rgb), luminance(background)))
    return (b + 0.05) / (a + 0.05)


def hinge_kinds(angle_rad: np.ndarray, rigid: np.ndarray | None = None) -> np.ndarray:
    """(k,) ``"valley"`` (angle > 0), ``"mountain"`` (< 0) or ``"rigid"`` (``rigid`` true, or by default
    |angle| <= :data:`RIGID_TOL_RAD`) for signed fold angles (docs/bundle-format.md's sign)."""
    a = np.asarray(angle_rad, dtype=np.float64)
    rigid = np.abs(a) <= RIGID_TOL_RAD if rigid is None else np.asarray(rigid, dtype=bool)
    return np.where(rigid, "rigid", np.where(a > 0, "valley", "mountain"))


def nice_length(x: float) -> float:
    """The largest 1, 2 or 5 times a power of ten not above ``x`` (> 0)."""
    p = 10.0 ** np.floor(np.log10(x))
    return float(max(m * p for m in (1, 2, 5) if m * p <= x * (1 + 1e-12)))


def _hex(rgb) -> str:
    return "#%02x%02x%02x" % tuple(int(v) for v in rgb)


def _stroke_colours(kind: str, t: np.ndarray) -> list[str]:
    s = STYLES[kind]
    lo, hi = np.asarray(s.light, float), np.asarray(s.dark, float)
    rgb = np.rint(lo + np.clip(t, 0, 1)[:, None] * (hi - lo)).astype(int)
    return [_hex(c) for c in rgb]


@dataclass(frozen=True)
class PatternStyle:
    """Sizes of one drawing, in mm: the stroke, the dash length, the label and legend fonts, the margin."""

    stroke_mm: float
    dash_mm: float
    label_mm: float
    legend_mm: float
    margin_mm: float

    @staticmethod
    def for_pattern(extent_mm: float, hinge_length_mm: np.ndarray) -> PatternStyle:
        """Strokes and dashes scaled to the pattern: a typical hinge shows two or more dash periods; strokes no
        wider than a fine pen's 0.35 mm when printed at scale."""
        L = float(np.median(hinge_length_mm)) if len(hinge_length_mm) else 0.1 * extent_mm
        L = max(L, 1e-6 * extent_mm, 1e-9)
        stroke = min(0.004 * extent_mm, L / 14, 0.35)
        dash = max(L / 5, 3 * stroke)
        return PatternStyle(stroke_mm=stroke, dash_mm=dash, label_mm=min(0.25 * L, 0.02 * extent_mm),
                            legend_mm=max(0.025 * extent_mm, 1e-3), margin_mm=0.05 * extent_mm + 1.0)

    def dasharray(self, kind: str) -> str | None:
        d = STYLES[kind].dash
        if d is None:
            return None
        return " ".join(f"{v * self.dash_mm:.4g}" for v in d)


def _group(kind: str, style: PatternStyle, extra: str = "", cls: str | None = None) -> str:
    """The opening tag of a group drawn in ``kind``'s style (as attributes, not CSS: some programs ignore CSS)."""
    s = STYLES[kind]
    dash = style.dasharray(kind)
    cls = cls or (f"hinge {kind}" if kind in ("valley", "mountain", "rigid") else kind)
    return (f'<g class="{cls}" stroke-width="{s.width * style.stroke_mm:.4g}" fill="none" '
            f'stroke-linecap="{s.cap}"' + (f' stroke-dasharray="{dash}"' if dash else "") + f"{extra}>")


def pattern_svg(P_mm: np.ndarray, F: np.ndarray, hinge_v: np.ndarray, hinge_angle_rad: np.ndarray, *,
                cut_edges=(), outline_edges=(), overlap_faces=(), rigid=None, labels=None, status=None,
                title: str = "fold pattern") -> str:
    """The pattern to scale as SVG text (user unit = 1 mm), in the conventions of the module docstring.

    Parameters
    ----------
    P_mm : (n, 2) float, pattern vertices in mm, front = +z (y up: drawn with y flipped).
    F : (m, 3) int, faces.
    hinge_v : (k, 2) int, the two pattern vertices of each hinge, hinges.csv order (row i is ``id="hi"``).
    hinge_angle_rad : (k,) signed fold angles (positive = valley seen from the front).
    cut_edges, outline_edges : (c, 2) int, boundary edges drawn as cuts and as the sheet's outline.
    overlap_faces : face ids filled as overlapping.
    rigid : (k,) bool, hinges printed rigid (default: |angle| <= RIGID_TOL_RAD).
    labels : hinge ids to label with their number (default: all when k <= LABEL_MAX, else none).
    status : (k,) str, a note per hinge added to its tooltip (a job's design angle and status).
    title : the document's ``<title>``.
    """
    P = np.asarray(P_mm, dtype=np.float64)[:, :2]
    F = np.asarray(F, dtype=np.int64)
    hv = np.asarray(hinge_v, dtype=np.int64).reshape(-1, 2)
    ang = np.asarray(hinge_angle_rad, dtype=np.float64)
    used = np.unique(F)
    lo, hi = P[used].min(0), P[used].max(0)
    extent = float(max(hi - lo)) or 1.0
    hlen = np.linalg.norm(P[hv[:, 1]] - P[hv[:, 0]], axis=1)
    st = PatternStyle.for_pattern(extent, hlen)
    m = st.margin_mm
    w = float(hi[0] - lo[0]) + 2 * m

    def tx(q):
        return q[..., 0] - lo[0] + m, hi[1] - q[..., 1] + m

    kinds = hinge_kinds(ang, rigid)
    counts = {k: int((kinds == k).sum()) for k in ("valley", "mountain", "rigid")}
    counts["cut"], counts["outline"], counts["overlap"] = len(cut_edges), len(outline_edges), len(overlap_faces)
    legend, legend_h = _legend(st, counts, w, float(hi[1] - lo[1]) + 2 * m)
    h = float(hi[1] - lo[1]) + 2 * m + legend_h
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w:.3f}mm" height="{h:.3f}mm" '
           f'viewBox="0 0 {w:.3f} {h:.3f}">',
           f"<title>{html.escape(title)}</title>",
           "<desc>To scale, 1 user unit = 1 mm, seen from the front (+z). Valley dashed, mountain dash-dot, "
           "rigid dotted, cut solid black, outline solid grey, overlapping panels red. Hinge hN is row N of "
           "hinges.csv and hinge id N of the job.</desc>",
           f'<rect width="{w:.3f}" height="{h:.3f}" fill="white"/>']
    if len(overlap_faces):
        out.append(f'<g class="overlap" fill="{OVERLAP_FILL}" fill-opacity="0.5" '
                   f'stroke="{_hex(STYLES["overlap"].dark)}" stroke-width="{st.stroke_mm * 0.6:.4g}">')
        for f in overlap_faces:
            x, y = tx(P[F[int(f)]])
            out.append('<polygon points="' + " ".join(f"{a:.3f},{b:.3f}" for a, b in zip(x, y)) + '"/>')
        out.append("</g>")
    amax = max(float(np.abs(ang).max(initial=0.0)), 1e-12)
    (ax, ay), (bx, by) = tx(P[hv[:, 0]]), tx(P[hv[:, 1]])
    deg = np.degrees(ang)
    for kind in ("rigid", "valley", "mountain"):
        idx = np.flatnonzero(kinds == kind)
        if not len(idx):
            continue
        cols = _stroke_colours(kind, np.abs(ang[idx]) / amax)
        out.append(_group(kind, st))
        name = "rigid, no fold" if kind == "rigid" else kind
        out += [f'<line id="h{i}" x1="{ax[i]:.3f}" y1="{ay[i]:.3f}" x2="{bx[i]:.3f}" y2="{by[i]:.3f}" '
                f'stroke="{c}"><title>hinge {i}: {name}, {deg[i]:.1f} deg'
                + (f"; {html.escape(str(status[i]))}" if status is not None else "") + "</title></line>"
                for i, c in zip(idx.tolist(), cols)]
        out.append("</g>")
    for kind, edges in (("cut", cut_edges), ("outline", outline_edges)):
        E = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
        if not len(E):
            continue
        (x1, y1), (x2, y2) = tx(P[E[:, 0]]), tx(P[E[:, 1]])
        out.append(_group(kind, st, f' stroke="{_hex(STYLES[kind].dark)}"'))
        out += [f'<line x1="{a:.3f}" y1="{b:.3f}" x2="{c:.3f}" y2="{d:.3f}"/>' for a, b, c, d in zip(x1, y1, x2, y2)]
        out.append("</g>")
    lab = (np.arange(len(hv)) if len(hv) <= LABEL_MAX else np.zeros(0, int)) if labels is None else \
        np.asarray(labels, dtype=np.int64).reshape(-1)
    if len(lab):
        fs = st.label_mm
        out.append(f'<g id="hinge-labels" font-family="sans-serif" font-size="{fs:.4g}" fill="black" '
                   f'text-anchor="middle" dominant-baseline="central" stroke="white" '
                   f'stroke-width="{0.18 * fs:.4g}" paint-order="stroke">')
        mx, my = 0.5 * (ax + bx), 0.5 * (ay + by)
        out += [f'<text x="{mx[i]:.3f}" y="{my[i]:.3f}" data-hinge="{i}">{i}</text>' for i in lab.tolist()]
        out.append("</g>")
    out += legend
    out.append("</svg>")
    return "\n".join(out) + "\n"


def _legend(st: PatternStyle, counts: dict, width_mm: float, top_mm: float) -> tuple[list[str], float]:
    """SVG elements of the legend (a sample of each style, wrapped in rows) and the scale bar, below ``top_mm``;
    and the height they take."""
    f = st.legend_mm
    sample = max(4 * f, 2.2 * st.dash_mm * sum(STYLES["mountain"].dash))
    x0, row_h = st.margin_mm, 1.8 * f
    x, y = x0, top_mm + f
    out = [f'<g id="legend" font-family="sans-serif" font-size="{f:.4g}" fill="black">']
    for kind, text in LEGEND:
        label = f"{text} ({counts[kind]})" if kind != "outline" else text
        wid = sample + 0.5 * f + 0.56 * f * len(label) + 1.5 * f
        if x > x0 and x + wid > width_mm - st.margin_mm:
            x, y = x0, y + row_h
        out.append(f'<g class="legend-entry" data-kind="{kind}">')
        if kind == "overlap":
            out.append(f'<rect x="{x:.3f}" y="{y - 0.4 * f:.3f}" width="{sample:.3f}" height="{0.8 * f:.3f}" '
                       f'fill="{OVERLAP_FILL}" fill-opacity="0.5" stroke="{_hex(STYLES["overlap"].dark)}" '
                       f'stroke-width="{st.stroke_mm * 0.6:.4g}"/>')
        else:
            out.append(_group(kind, st, f' stroke="{_hex(STYLES[kind].dark)}"', cls=f"sample {kind}")
                       + f'<line x1="{x:.3f}" y1="{y:.3f}" x2="{x + sample:.3f}" y2="{y:.3f}"/></g>')
        out.append(f'<text x="{x + sample + 0.5 * f:.3f}" y="{y:.3f}" dominant-baseline="central">'
                   f"{html.escape(label)}</text></g>")
        x += wid
    out.append("</g>")
    # scale bar: a round length near a quarter of the width, with end ticks, labelled in mm
    bar = nice_length(0.25 * max(width_mm - 2 * st.margin_mm, 1e-9))
    y += row_h + 0.5 * f
    sw = 1.5 * st.stroke_mm
    out.append(f'<g id="scale-bar" data-length-mm="{bar:g}" stroke="black" stroke-width="{sw:.4g}" '
               f'font-family="sans-serif" font-size="{f:.4g}">'
               f'<line class="bar" x1="{x0:.4f}" y1="{y:.3f}" x2="{x0 + bar:.4f}" y2="{y:.3f}"/>'
               f'<line x1="{x0:.4f}" y1="{y - 0.4 * f:.3f}" x2="{x0:.4f}" y2="{y + 0.4 * f:.3f}"/>'
               f'<line x1="{x0 + bar:.4f}" y1="{y - 0.4 * f:.3f}" x2="{x0 + bar:.4f}" y2="{y + 0.4 * f:.3f}"/>'
               f'<text x="{x0 + bar + 0.6 * f:.3f}" y="{y:.3f}" stroke="none" fill="black" '
               f'dominant-baseline="central">{bar:g} mm</text></g>')
    return out, y + f + st.margin_mm - top_mm


def boundary_edges(F: np.ndarray, n_vertices: int, vertex_source: np.ndarray, input_F: np.ndarray,
                   n_input: int) -> tuple[np.ndarray, np.ndarray]:
    """The pattern's boundary edges split into cut sides and the outline, each (c, 2) vertex ids.

    A boundary edge is a cut's side when the input edge it comes from (``vertex_source``) is interior to the
    input: the input had the surface on both sides of it.
    """
    topo = topology(F, n_vertices)
    src = np.asarray(vertex_source, dtype=np.int64)
    in_topo = topology(input_F, n_input)
    interior_in = set(map(tuple, in_topo.E[~in_topo.boundary_edge].tolist()))
    E = topo.E[topo.boundary_edge]
    is_cut = np.array([tuple(sorted((int(src[a]), int(src[b])))) in interior_in for a, b in E], dtype=bool)
    return E[is_cut], E[~is_cut]


def overlap_faces(metrics: dict) -> np.ndarray:
    """Face ids in ``metrics["final"]["overlapping_face_pairs"]`` (a list of pairs; a count alone gives none)."""
    pairs = metrics.get("final", {}).get("overlapping_face_pairs", [])
    if not isinstance(pairs, (list, tuple, np.ndarray)) or not len(pairs):
        return np.zeros(0, dtype=np.int64)
    return np.unique(np.asarray(pairs, dtype=np.int64).ravel())


def render_pattern_svg(path, design, unit_mm: float = 1.0, overlap_pairs=None, rigid_below_rad: float = 0.0) -> None:
    """Write ``design``'s pattern as SVG (:func:`pattern_svg`) in mm; a hinge with |angle| <= max(
    ``rigid_below_rad``, RIGID_TOL_RAD) is drawn rigid."""
    P = np.asarray(design.P)[:, :2] * unit_mm
    cut, outline = boundary_edges(design.F, len(P), design.vertex_source, design.input.F, len(design.input.V))
    ov = overlap_faces({"final": {"overlapping_face_pairs": overlap_pairs}}) if overlap_pairs is not None else \
        overlap_faces(design.metrics)
    h = design.hinges
    text = pattern_svg(P, design.F, np.column_stack([h.v0, h.v1]), h.angle_rad, cut_edges=cut,
                       outline_edges=outline, overlap_faces=ov,
                       rigid=np.abs(h.angle_rad) <= max(rigid_below_rad, RIGID_TOL_RAD),
                       title="fold pattern, seen from the front (+z)")
    with open(path, "w") as fh:
        fh.write(text)


# ---------------------------------------------------------------------------------------------- raster pictures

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
