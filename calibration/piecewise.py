"""A non-decreasing piecewise-linear law through knots, its basis, and its inverse.

Knots are ``(w_0, y_0), ..., (w_{m-1}, y_{m-1})`` with ``w`` strictly increasing and ``y`` non-decreasing;
the calibration's monotone law has ``(w_0, y_0) = (0, 0)``. Between knots the law is the straight segment;
outside them it continues the end segments (so the law is defined, continuous and non-decreasing everywhere).
"""

from __future__ import annotations

import numpy as np


def _segments(knots_w: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The segment index i of each width (w in [knots_w[i], knots_w[i+1]), end segments extended) and t in it."""
    i = np.clip(np.searchsorted(knots_w, w, side="right") - 1, 0, len(knots_w) - 2)
    t = (w - knots_w[i]) / (knots_w[i + 1] - knots_w[i])
    return i, t


def hat_basis(knots_w, width_mm) -> np.ndarray:
    """The law's basis: row j holds the weights of the knot values in the law at ``width_mm[j]``.

    Parameters
    ----------
    knots_w : (m,) strictly increasing knot widths, mm.
    width_mm : (n,) widths, mm.

    Returns
    -------
    (n, m) float: law(width_mm) = hat_basis(...) @ knot values. Two non-zero weights per row, (1 - t, t); outside
    the knots t < 0 or t > 1 on the end segments.
    """
    kw = np.asarray(knots_w, dtype=float)
    w = np.atleast_1d(np.asarray(width_mm, dtype=float))
    i, t = _segments(kw, w)
    B = np.zeros((len(w), len(kw)))
    rows = np.arange(len(w))
    B[rows, i] = 1.0 - t
    B[rows, i + 1] += t
    return B


def evaluate(knots_w, knots_y, width_mm) -> np.ndarray:
    """The law at ``width_mm`` (array of any shape): the knot value at a knot, the segment between knots.

    Inside the knots the value is kept within its segment's end values, so rounding never makes the law decrease.
    """
    kw, ky = np.asarray(knots_w, dtype=float), np.asarray(knots_y, dtype=float)
    w = np.asarray(width_mm, dtype=float)
    i, t = _segments(kw, w)
    y0, y1 = ky[i], ky[i + 1]
    y = y0 + t * (y1 - y0)
    inside = (t >= 0) & (t <= 1)
    return np.where(inside, np.clip(y, y0, y1), y)


def segment_slope(knots_w, knots_y, i) -> np.ndarray:
    """The slope (angle per mm) of segment(s) ``i``, between knots i and i + 1."""
    kw, ky = np.asarray(knots_w, dtype=float), np.asarray(knots_y, dtype=float)
    i = np.asarray(i)
    return (ky[i + 1] - ky[i]) / (kw[i + 1] - kw[i])


def inverse_narrowest(knots_w, knots_y, y) -> tuple[np.ndarray, np.ndarray]:
    """The narrowest width at which the law reaches ``y``, and the segment it lies on.

    Where the law is flat (two equal knot values), every width of the flat stretch gives the same value; the
    narrowest one is returned: the smallest hinge, the most panel kept. Between the first and last knot values
    the segment returned rises (its slope is positive). Outside them the end segments are extended; where an end
    segment is flat, a value at or below a flat start gives the first knot's width, and one above a flat end
    gives inf (never reached).

    Parameters
    ----------
    knots_w, knots_y : (m,) knots, widths strictly increasing, values non-decreasing.
    y : (n,) values (angles), any order.

    Returns
    -------
    width : (n,) float; segment : (n,) int, index i of the segment [knots_w[i], knots_w[i+1]] the width is on.
    """
    kw, ky = np.asarray(knots_w, dtype=float), np.asarray(knots_y, dtype=float)
    y = np.asarray(y, dtype=float)
    m = len(kw)
    k = np.searchsorted(ky, y, side="left")  # first knot with ky[k] >= y
    i = np.clip(k - 1, 0, m - 2)
    y0, y1, w0, w1 = ky[i], ky[i + 1], kw[i], kw[i + 1]
    rise = y1 - y0
    with np.errstate(divide="ignore", invalid="ignore"):
        w = w0 + (y - y0) / rise * (w1 - w0)
    inner = (k >= 1) & (k <= m - 1)
    w = np.where(inner, np.clip(w, w0, w1), w)
    w = np.where((k == 0) & ~(rise > 0), kw[0], w)  # at or below a flat start: its narrowest width
    w = np.where((k == m) & ~(rise > 0), np.inf, w)  # above a flat end: never reached
    return w, i
