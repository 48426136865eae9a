"""The pictures of the report page (and of fab inspect's heat map): meshes side by side, flat-shaded in one view,
a surface coloured by its distance to the mesh over a colour bar, PNG data URIs; and the distances they show.
"""

from __future__ import annotations

import base64
import io
import pathlib
from dataclasses import dataclass

import numpy as np
from PIL import Image, ImageDraw

from design.preview import view_basis

GREY = 200


def mesh_image(items, size: int = 480, footer: int = 0, basis=None) -> Image.Image:
    """Meshes side by side in one view and one scale, flat-shaded, painter's order.

    Parameters
    ----------
    items : list of (V (n, 3), F (m, 3), colors (m, 3) uint8 or None for grey)
    size : int, the side of each panel in pixels
    footer : int, white rows added below for captions
    """
    V0, F0 = items[0][0], items[0][1]
    basis = view_basis(V0, F0) if basis is None else basis
    S = np.vstack([np.asarray(V, float) for V, _, _ in items]) @ basis.T
    lo, hi = S[:, :2].min(0), S[:, :2].max(0)
    scale = 0.9 * size / max(float(max(hi - lo)), 1e-12)
    img = Image.new("RGB", (size * len(items), size + footer), "white")
    draw = ImageDraw.Draw(img)
    for k, (V, F, colors) in enumerate(items):
        T = (np.asarray(V, float) @ basis.T)[F]
        n = np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0])
        shade = 0.35 + 0.65 * np.abs(n[:, 2]) / np.maximum(np.linalg.norm(n, axis=1), 1e-300)
        cols = np.full((len(F), 3), GREY, np.uint8) if colors is None else np.asarray(colors)
        # centred in the panel: the common extent (hi - lo) is the same for every panel
        x0 = k * size + 0.5 * (size - (hi[0] - lo[0]) * scale)
        y0 = size - 0.5 * (size - (hi[1] - lo[1]) * scale)
        for f in np.argsort(T[:, :, 2].mean(1)):
            pts = [(x0 + (p[0] - lo[0]) * scale, y0 - (p[1] - lo[1]) * scale) for p in T[f]]
            draw.polygon(pts, fill=tuple(int(c * shade[f]) for c in cols[f]))
    return img


def png_data_uri(img: Image.Image) -> str:
    buf = io.BytesIO()
    img.save(buf, format="PNG", optimize=True)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def file_data_uri(path: pathlib.Path, max_width: int = 960) -> str:
    with Image.open(path) as im:
        im.load()
        if im.width > max_width:
            im = im.resize((max_width, max(1, round(im.height * max_width / im.width))), Image.LANCZOS)
        return png_data_uri(im.convert("L") if im.mode in ("1", "L", "I;16") else im.convert("RGB"))


def heat_image(items, face_distance_mm: np.ndarray, label: str, size: int, basis, captions=()) -> tuple:
    """Meshes side by side (the last one coloured by ``face_distance_mm``) over a colour bar in mm with labelled
    ticks; returns (image, the design.preview.ColourBar)."""
    from design.preview import colour_bar, colormap, font

    bar = colour_bar(float(np.max(face_distance_mm, initial=0.0)), label)
    V, F, _ = items[-1]
    items = list(items[:-1]) + [(V, F, colormap(np.asarray(face_distance_mm) / bar.top))]
    img = mesh_image(items, size=size, footer=bar.image.height + 24, basis=basis)
    d = ImageDraw.Draw(img)
    for k, text in enumerate(captions):
        d.text((k * size + 10, size + 4), text, fill="black", font=font(14))
    img.paste(bar.image, ((len(items) - 1) * size, size + 24))
    return img, bar



@dataclass(frozen=True)
class MeshDistance:
    """A surface against the mesh, in mm: each face centre's distance (the heat map's colours) and the two-sided
    sampled Hausdorff figures (design.hausdorff)."""

    face_distance_mm: np.ndarray
    hausdorff_mean_mm: float
    hausdorff_max_mm: float
    hausdorff_max_rel: float


def face_centre_distance(V: np.ndarray, F: np.ndarray, tree) -> np.ndarray:
    """(m,) distance of each face's centre to the mesh of ``tree`` (a design.closest_point.ClosestPoint)."""
    return tree.query(np.asarray(V, float)[F].mean(axis=1))[0]


def distance_to_mesh(V: np.ndarray, F: np.ndarray, Vm: np.ndarray, Fm: np.ndarray, samples: int = 20000,
                     tree=None) -> MeshDistance:
    """Distances of surface (V, F) to the mesh (Vm, Fm), both in mm; vertices no face uses are ignored.
    ``tree``: a design.closest_point.ClosestPoint of the mesh, when one is at hand."""
    from design.closest_point import ClosestPoint
    from design.hausdorff import hausdorff

    used, Fc = np.unique(F, return_inverse=True)
    Vc, Fc = np.asarray(V, float)[used], Fc.reshape(-1, 3)
    tree = tree or ClosestPoint(Vm, Fm)
    d_face = face_centre_distance(Vc, Fc, tree)
    h = hausdorff(Vc, Fc, Vm, Fm, samples=samples, tree_b=tree)
    return MeshDistance(face_distance_mm=d_face, hausdorff_mean_mm=float(h.mean), hausdorff_max_mm=float(h.max),
                        hausdorff_max_rel=float(h.max_rel))
