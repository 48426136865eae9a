"""The fold pattern to scale (SVG, mm), the picture a designer looks at before the numbers; the shaded preview
(PNG) is :mod:`design.preview`.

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

from design.topology import topology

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
