"""``reachable_folds``: the fold angles a calibration can print at a pixel pitch.

A hinge is either rigid (no gap: it folds 0) or a gap of a whole number of pixels whose width lies in the
calibrated range; that width folds to the law's angle. So the printable folds are {0} and the angles of the
whole-pixel widths in range, with either sign (valley or mountain). Between ``rigid_below_rad`` and
``alpha_min_rad`` lies the dead band, which no hinge reaches; the default policy refuses angles there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from calibration.config_keys import number
from calibration.read_only import read_only_arrays
from calibration.widths import EDGE_TOL_RAD

_PX_TOL = 1e-9  # a width within this many pixels of the range edge counts as inside


@dataclass(frozen=True)
class ReachableFolds:
    """The folds a calibration can print at one pixel pitch. Radians, mm; arrays read-only.

    Attributes
    ----------
    rigid_below_rad : float
        |angle| below this is printed rigid (width 0, fold 0).
    alpha_min_rad, alpha_max_rad : float
        The law at the ends of the calibrated range of widths: the smallest and largest fold the default policy
        accepts (besides rigid).
    pitch_mm : float
        Millimetres per pixel across the hinge.
    width_px : (q,) int
        Whole-pixel widths inside the calibrated range, increasing; where the law is flat only the narrowest
        width of each angle is kept.
    width_mm : (q,) float
        ``width_px * pitch_mm``.
    quantized_angles_rad : (q,) float
        The angle each of those widths folds to, strictly increasing: the folds a hinge can really make. An angle
        of this array given to ``width_for_angle(..., pitch_mm=pitch_mm)`` comes back as that width and angle.
    angle_sd_rad : (q,) float
        The scatter one hinge of that width folds with (the fit's uncertainty and the within- and between-run
        scatter).
    model : str
        "linear" or "monotone".
    calibration_sha256 : str
        ``Calibration.sha256`` of the calibration this came from.
    """

    rigid_below_rad: float
    alpha_min_rad: float
    alpha_max_rad: float
    pitch_mm: float
    width_px: np.ndarray
    width_mm: np.ndarray
    quantized_angles_rad: np.ndarray
    angle_sd_rad: np.ndarray
    model: str
    calibration_sha256: str

    def __post_init__(self):
        read_only_arrays(self)

    @property
    def dead_band_rad(self) -> tuple[float, float] | None:
        """(rigid_below_rad, alpha_min_rad), the folds no hinge reaches, or None when the two meet."""
        return (self.rigid_below_rad, self.alpha_min_rad) if self.rigid_below_rad < self.alpha_min_rad else None

    def reachable(self, angle_rad) -> np.ndarray:
        """Whether the default policy ("error") accepts each angle: rigid, or within [alpha_min, alpha_max].

        ``angle_rad`` is array_like of signed radians, of any shape; the answer is a bool array of that shape (a
        bool for a scalar).
        """
        mag = np.abs(np.asarray(angle_rad, dtype=float))
        ok = (mag < self.rigid_below_rad) | ((mag >= self.alpha_min_rad - EDGE_TOL_RAD)
                                             & (mag <= self.alpha_max_rad + EDGE_TOL_RAD))
        return bool(ok) if ok.ndim == 0 else ok

    def nearest_printable(self, angle_rad) -> np.ndarray:
        """The printable fold nearest each of the signed angles ``angle_rad`` (radians, array_like of any shape):
        0 (rigid) or +/- a quantized angle, as floats of the same shape (a float for a scalar)."""
        a = np.asarray(angle_rad, dtype=float)
        mag = np.abs(a)
        cand = np.concatenate([[0.0], self.quantized_angles_rad])
        j = np.clip(np.searchsorted(cand, mag), 1, len(cand) - 1) if len(cand) > 1 else np.zeros(mag.shape, int)
        lo, hi = cand[np.maximum(j - 1, 0)], cand[j]
        best = np.where(np.abs(mag - lo) <= np.abs(hi - mag), lo, hi)
        out = np.where(a < 0, -best, best)
        return float(out) if out.ndim == 0 else out


def reachable_folds(cal, pitch_mm: float) -> ReachableFolds:
    """The :class:`ReachableFolds` of a ``calibration.Calibration`` at ``pitch_mm`` millimetres per pixel.

    The whole-pixel widths kept are those n * pitch_mm (n >= 1) inside the calibrated range_width_mm, so every
    quantized angle is one the default policy accepts.

    Raises
    ------
    CalibrationError
        If ``pitch_mm`` is not a positive number.
    """
    p = number(pitch_mm, "pitch_mm", lo=0, lo_open=True, what="a pixel pitch in mm")
    wlo, whi = cal.range_width_mm
    n_lo = max(1, math.ceil(wlo / p - _PX_TOL))
    n_hi = math.floor(whi / p + _PX_TOL)
    px = np.arange(n_lo, n_hi + 1, dtype=np.int64) if n_hi >= n_lo else np.zeros(0, np.int64)
    w = px * p
    ang = np.asarray(cal.angle_rad(w), dtype=float).reshape(w.shape)
    keep = np.concatenate([[True], np.diff(ang) > 0]) if len(ang) else np.zeros(0, bool)
    px, w, ang = px[keep], w[keep], ang[keep]
    sd = np.asarray(cal.angle_sd_rad(w), dtype=float).reshape(w.shape)
    alo, ahi = cal.range_angle_rad
    return ReachableFolds(rigid_below_rad=float(cal.rigid_below_rad), alpha_min_rad=float(alo),
                          alpha_max_rad=float(ahi), pitch_mm=p, width_px=px, width_mm=w, quantized_angles_rad=ang,
                          angle_sd_rad=sd, model=cal.model.value, calibration_sha256=cal.sha256)
