"""Pictures a designer looks at before the numbers: the pattern to scale (SVG, mm) and a shaded preview (PNG)."""

from __future__ import annotations

import numpy as np
from PIL import Image, ImageDraw

from design.closest_point import ClosestPoint
from design.topology import topology

_RAMP = np.array([[48, 18, 59], [70, 107, 227], [41, 187, 236], [112, 236, 112], [237, 208, 58], [240, 96, 36],
                  [122, 4, 3]], dtype=np.float64)  # a turbo-like ramp: low = dark blue, high = dark red


def colormap(t: np.ndarray) -> np.ndarray:
    """(k, 3) uint8 colours for values t in [0, 1]."""
    t = np.clip(np.nan_to_num(np.asarray(t, dtype=np.float64)), 0, 1) * (len(_RAMP) - 1)
    i = np.minimum(t.astype(int), len(_RAMP) - 2)
    f = (t - i)[:, None]
    return ((1 - f) * _RAMP[i] + f * _RAMP[i + 1]).astype(np.uint8)


def render_pattern_svg(path, design, unit_mm: float = 1.0, overlap_pairs=None) -> None:
    """The pattern at scale in mm: faces light, hinges coloured by signed angle (blue valley, red mountain, darker
    = larger), cuts thick black, the outline grey, overlapping faces filled red."""
    P = np.asarray(design.P)[:, :2] * unit_mm
    F = design.F
    lo, hi = P.min(0), P.max(0)
    margin = 0.05 * float(max(hi - lo)) + 1.0
    w, h = (hi - lo) + 2 * margin
    tx = lambda q: (q[:, 0] - lo[0] + margin, hi[1] - q[:, 1] + margin)  # noqa: E731  y up in the pattern
    topo = topology(F, len(P))
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w:.3f}mm" height="{h:.3f}mm" '
           f'viewBox="0 0 {w:.3f} {h:.3f}">',
           '<title>fold pattern (front = +z); blue valley, red mountain, black cuts</title>',
           f'<rect width="{w:.3f}" height="{h:.3f}" fill="white"/>']
    stroke = max(float(max(w, h)) / 2000.0, 0.02)
    if overlap_pairs is None:
        overlap_pairs = design.metrics.get("final", {}).get("overlapping_face_pairs", [])
    bad = np.unique(np.asarray(overlap_pairs, dtype=np.int64).ravel()) if len(overlap_pairs) else []
    for f in bad:
        x, y = tx(P[F[f]])
        pts = " ".join(f"{a:.4f},{b:.4f}" for a, b in zip(x, y))
        out.append(f'<polygon points="{pts}" fill="#ff3030" fill-opacity="0.6" stroke="none"/>')
    h_ = design.hinges
    amax = max(float(np.abs(h_.angle_rad).max()) if len(h_.angle_rad) else 0.0, 1e-9)
    a = P[h_.v0]
    b = P[h_.v1]
    ax, ay = tx(a)
    bx, by = tx(b)
    for i in range(len(h_.angle_rad)):
        t = abs(h_.angle_rad[i]) / amax
        c = int(230 - 200 * t)
        col = f"rgb({c},{c},255)" if h_.angle_rad[i] > 0 else f"rgb(255,{c},{c})"
        out.append(f'<line x1="{ax[i]:.4f}" y1="{ay[i]:.4f}" x2="{bx[i]:.4f}" y2="{by[i]:.4f}" stroke="{col}" '
                   f'stroke-width="{stroke:.4f}"/>')
    # boundary edges: cuts (both sides come from interior edges of the input) thick black, the outline grey
    src = np.asarray(design.vertex_source)
    in_topo = topology(design.input.F, len(design.input.V))
    interior_in = set(map(tuple, in_topo.E[~in_topo.boundary_edge].tolist()))
    for e in topo.E[topo.boundary_edge]:
        key = tuple(sorted((int(src[e[0]]), int(src[e[1]]))))
        is_cut = key in interior_in
        (x1, x2), (y1, y2) = tx(P[e])
        col, sw = ("black", 4 * stroke) if is_cut else ("#555555", 2 * stroke)
        out.append(f'<line x1="{x1:.4f}" y1="{y1:.4f}" x2="{x2:.4f}" y2="{y2:.4f}" stroke="{col}" '
                   f'stroke-width="{sw:.4f}" stroke-linecap="round"/>')
    out.append("</svg>")
    with open(path, "w") as fh:
        fh.write("\n".join(out))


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


def render_preview_png(path, design, size: int = 640) -> None:
    """Input (grey) and folded shape coloured by distance to the input (blue 0 to red max), side by side."""
    Vin, Fin = design.input.V, design.input.F
    X, F = design.X, design.F
    tree = ClosestPoint(Vin, Fin)
    dist = tree.query(X[F].mean(axis=1))[0]
    dmax = max(float(dist.max()), 1e-12)
    basis = view_basis(Vin, Fin)
    S = np.vstack([Vin, X]) @ basis.T
    lo, hi = S[:, :2].min(0), S[:, :2].max(0)
    scale = 0.9 * size / float(max(hi - lo))
    img = Image.new("RGB", (2 * size, size + 40), "white")
    ext = (hi - lo) * scale  # centre the picture in its half, both ways
    top = ((size - ext[0]) / 2, (size + ext[1]) / 2)
    _draw(img, Vin, Fin, basis, np.full((len(Fin), 3), 200, dtype=np.uint8), top, lo, scale)
    colors = colormap(dist / dmax)
    pairs = design.metrics.get("final", {}).get("overlapping_face_pairs", [])
    if len(pairs):  # faces whose pattern overlaps another: magenta, so a kept self-intersection shows
        colors[np.unique(np.asarray(pairs, dtype=np.int64).ravel())] = (255, 0, 255)
    _draw(img, X, F, basis, colors, (size + top[0], top[1]), lo, scale)
    d = ImageDraw.Draw(img)
    d.text((10, size + 5), "input", fill="black")
    d.text((size + 10, size + 5), f"folded: distance to input, blue 0 to red {dmax:.3g} (model units)"
           + (f"; magenta: {len(pairs)} overlapping pattern face pairs" if len(pairs) else ""), fill="black")
    for i, c in enumerate(colormap(np.linspace(0, 1, 200))):
        d.line([(size + 10 + i, size + 22), (size + 10 + i, size + 34)], fill=tuple(int(v) for v in c))
    img.save(path)
