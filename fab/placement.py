"""Place the pattern on the build plane: a rotation that fits the usable area, centred in the projected image.

The front-view pattern (x right, y up, seen from +z, the front) maps to the build plane (u right, v down, seen from
the projector) by rotating by ``theta`` then flipping y: looking at the front side from the projector is looking at
it from its own front, so no mirror is involved.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from fab.errors import FabError


@dataclass(frozen=True)
class Placement:
    """``to_build(P) = R(theta) P * [1, -1] + offset`` (mm)."""

    theta_rad: float
    offset_mm: np.ndarray
    size_mm: tuple[float, float]      # the rotated pattern's box
    required_mm: tuple[float, float]  # the box with fiducials
    usable_mm: tuple[float, float]

    def to_build(self, P: np.ndarray) -> np.ndarray:
        c, s = np.cos(self.theta_rad), np.sin(self.theta_rad)
        R = np.array([[c, -s], [s, c]])
        Q = np.asarray(P, float) @ R.T
        Q[:, 1] = -Q[:, 1]
        return Q + self.offset_mm


def _box(P, theta):
    c, s = np.cos(theta), np.sin(theta)
    Q = P @ np.array([[c, -s], [s, c]]).T
    Q[:, 1] = -Q[:, 1]
    return Q.min(0), Q.max(0)


def place(P: np.ndarray, usable_mm: tuple[float, float], image_mm: tuple[float, float],
          border_mm: float = 0.0) -> Placement:
    """Choose a rotation and offset for pattern ``P`` (n, 2) mm.

    Tries no rotation first (hinges stay as designed), then 90 degrees, and takes the first that fits; otherwise
    every edge direction of the convex hull (the minimum-area rectangle is among them), keeping the one that fits
    with the most slack.
    ``border_mm`` is added on every side (fiducials). The pattern's box is centred in the projected image.

    Raises
    ------
    FabError
        If no rotation fits; the message gives the smallest box the pattern needs and the usable area.
    """
    P = np.asarray(P, float)
    cands = [0.0, np.pi / 2]
    try:
        H = P[ConvexHull(P).vertices]
        e = np.roll(H, -1, 0) - H
        ang = np.arctan2(e[:, 1], e[:, 0])
        cands += list(-ang) + list(-ang + np.pi / 2)
    except (QhullError, ValueError):
        pass
    W, Hh = usable_mm
    best, best_slack, smallest = None, -np.inf, None
    for i, th in enumerate(cands):
        lo, hi = _box(P, th)
        w, h = hi - lo + 2 * border_mm
        if smallest is None or w * h < smallest[0] * smallest[1]:
            smallest = (w, h)
        slack = min(W - w, Hh - h)
        if slack >= 0 and i < 2:  # no rotation, or a quarter turn, whenever they fit: hinges stay as drawn
            best = th
            break
        if slack > best_slack:
            best, best_slack = th, slack
    lo, hi = _box(P, best)
    w, h = hi - lo + 2 * border_mm
    if w > W + 1e-9 or h > Hh + 1e-9:
        smallest = sorted(smallest, reverse=W >= Hh)  # the long side along the area's long side
        raise FabError(f"the pattern does not fit the build area: it needs at least {smallest[0]:.1f} x "
                       f"{smallest[1]:.1f} mm (pattern plus {border_mm:.1f} mm for fiducials, best rotation), "
                       f"the usable area is {W:.1f} x {Hh:.1f} mm")
    centre = np.array(image_mm) / 2
    offset = centre - (lo + hi) / 2
    return Placement(theta_rad=float(best), offset_mm=offset, size_mm=(float(hi[0] - lo[0]), float(hi[1] - lo[1])),
                     required_mm=(float(w), float(h)), usable_mm=(float(W), float(Hh)))
