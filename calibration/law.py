"""The angle-width law of a hinge and its inverse: linear (the paper's) or monotone piecewise linear.

The paper (Kwok et al., section 5) fits the bending angle alpha (radians, angle between the two panels' normals,
0 = flat) against the hinge width L as ``alpha = a + b * sqrt(h / d**3) * L``, with h the active (film)
thickness and d the passive (resin) thickness; L * sqrt(h/d^3) has no unit, so h, d and L share one unit: mm.
The law's intercept (0.46 rad in the paper) means small folds are out of reach: below a small threshold a hinge is
made rigid, and between that threshold and the smallest calibrated angle the caller must choose (an error by
default). A lab whose coupons measure narrow hinges fits the monotone law instead: a non-decreasing piecewise-linear
alpha(L) through (0, 0) and knots at the measured widths (:mod:`calibration.monotone_fit`), which reaches the
small folds those hinges make. Either way the reachable folds are the law over the widths it was measured on.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import enum
import hashlib
import json
import logging
import math
import os
import pathlib
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import yaml

from calibration.atomic_write import atomic_write
from calibration.config_keys import check_keys, integer, load_yaml, number, text
from calibration.errors import CalibrationError
from calibration.piecewise import evaluate, inverse_narrowest, segment_slope

if TYPE_CHECKING:
    from calibration.reachable import ReachableFolds

log = logging.getLogger(__name__)

SCHEMA_VERSION = 1  # what a linear calibration is written as: every fab4d reads it
SCHEMA_VERSION_MODEL = 2  # schema 1 + the key `model` (linear or monotone) and the monotone law's knots
SCHEMAS = (SCHEMA_VERSION, SCHEMA_VERSION_MODEL)
KIND = "fab4d-calibration"
MODEL = "alpha_rad = a_rad + b * sqrt(h_mm / d_mm**3) * width_mm"
FORMULA_MONOTONE = ("alpha_rad = the straight segments through (knots_width_mm, knots_angle_rad), from (0, 0), "
                    "non-decreasing")
POLICIES = ("error", "snap", "rigid", "clamp")
STATUSES = ("ok", "rigid", "snapped", "clamped")
EDGE_TOL_RAD = 1e-9  # so that width_for_angle(angle_rad(range edge)) is not refused by a rounding error

H_MEASURES_DEFAULT = ("h: thickness of the active layer, the pre-strained polystyrene (Shrinky-Dinks) film "
                      "as printed on, before baking")
D_MEASURES_DEFAULT = ("d: thickness of the passive layer, the cured resin that bends with the hinge "
                      "(the constraining layer over the hinge gap, one side)")


class LawModel(str, enum.Enum):
    """The form of the law: the paper's straight line, or a non-decreasing piecewise-linear law from (0, 0)."""

    LINEAR = "linear"
    MONOTONE = "monotone"


@dataclass(frozen=True)
class Materials:
    """What the fit was made with; None where not recorded."""

    film: str | None = None
    resin: str | None = None
    exposure_s: float | None = None
    oven_temp_c: float | None = None
    oven_time_s: float | None = None


@dataclass(frozen=True)
class WidthResult:
    """The hinge width for one requested angle.

    Attributes
    ----------
    angle_rad : the requested angle (signed; only its magnitude sets the width).
    width_mm : the width to print (0 for a rigid edge).
    width_lo_mm, width_hi_mm : 95 % interval of the width from the covariance of (a, b).
    status : "ok", "rigid", "snapped" (raised to the smallest calibrated width) or "clamped" (cut to the largest).
    angle_sd_rad : predicted scatter of the angle a hinge of this width folds to (fit, within- and between-run).
    pitch_mm, quantized_width_mm, realized_angle_rad, quantization_error_rad : with a pixel pitch, the width as a
        whole number of pixels, the angle that width folds to, and realized minus the angle of ``width_mm``.
    """

    angle_rad: float
    width_mm: float
    width_lo_mm: float
    width_hi_mm: float
    status: str
    angle_sd_rad: float
    pitch_mm: float | None = None
    quantized_width_mm: float | None = None
    realized_angle_rad: float | None = None
    quantization_error_rad: float | None = None


@dataclass(frozen=True)
class WidthResults:
    """Widths for many angles at once: the fields of :class:`WidthResult` as read-only arrays of shape (n,)."""

    angle_rad: np.ndarray
    width_mm: np.ndarray
    width_lo_mm: np.ndarray
    width_hi_mm: np.ndarray
    status: np.ndarray
    angle_sd_rad: np.ndarray
    pitch_mm: float | None = None
    quantized_width_mm: np.ndarray | None = None
    realized_angle_rad: np.ndarray | None = None
    quantization_error_rad: np.ndarray | None = None

    def __post_init__(self):
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, np.ndarray):
                v.flags.writeable = False

    def __len__(self) -> int:
        return len(self.width_mm)

    def __getitem__(self, i: int) -> WidthResult:
        q = self.quantized_width_mm is not None
        return WidthResult(
            angle_rad=float(self.angle_rad[i]), width_mm=float(self.width_mm[i]),
            width_lo_mm=float(self.width_lo_mm[i]), width_hi_mm=float(self.width_hi_mm[i]),
            status=str(self.status[i]), angle_sd_rad=float(self.angle_sd_rad[i]), pitch_mm=self.pitch_mm,
            quantized_width_mm=float(self.quantized_width_mm[i]) if q else None,
            realized_angle_rad=float(self.realized_angle_rad[i]) if q else None,
            quantization_error_rad=float(self.quantization_error_rad[i]) if q else None)


def _t975(dof: int | None) -> float:
    if dof is None or dof <= 0:
        return 1.959963984540054
    from scipy.stats import t

    return float(t.ppf(0.975, dof))


@dataclass(frozen=True)
class Calibration:
    """A fitted (or the paper's) angle-width law with its uncertainty and the range it is valid over.

    Build one with :meth:`paper_default`, :meth:`load` or :func:`calibration.fit.fit_runs`; it is validated
    when built. Angles are radians, lengths mm.

    ``model`` says which law: :attr:`LawModel.LINEAR` uses ``a_rad``, ``b`` and ``covariance`` (2x2, of
    (a_rad, b)); :attr:`LawModel.MONOTONE` uses ``knots_width_mm`` and ``knots_angle_rad`` (m,), both starting at
    0 (the origin: a hinge of no width does not fold), widths increasing and angles non-decreasing, with
    ``knots_covariance`` (m x m, rad^2; row and column 0 zero). The other law's fields stay None / empty.
    """

    h_mm: float
    d_mm: float
    range_width_mm: tuple[float, float]
    a_rad: float | None = None
    b: float | None = None
    covariance: tuple[tuple[float, float], tuple[float, float]] = ((0.0, 0.0), (0.0, 0.0))
    model: LawModel = LawModel.LINEAR
    knots_width_mm: tuple[float, ...] = ()
    knots_angle_rad: tuple[float, ...] = ()
    knots_covariance: tuple[tuple[float, ...], ...] = ()
    sigma_within_rad: float = 0.0
    sigma_between_rad: float = 0.0
    dof: int | None = None
    r2: float | None = None
    n_points: int = 0
    rigid_below_rad: float = math.radians(3.0)
    label: str = ""
    source: str = "fit"
    h_measures: str = H_MEASURES_DEFAULT
    d_measures: str = D_MEASURES_DEFAULT
    materials: Materials = field(default_factory=Materials)
    runs: tuple[str, ...] = ()
    date: str = ""
    notes: str = ""

    def __post_init__(self):
        w = "calibration"
        try:
            object.__setattr__(self, "model", LawModel(self.model))
        except ValueError:
            raise CalibrationError(f"{w}: model: expected linear or monotone, found {self.model!r}") from None
        number(self.h_mm, f"{w}: h_mm", lo=0, lo_open=True, what="a thickness in mm")
        number(self.d_mm, f"{w}: d_mm", lo=0, lo_open=True, what="a thickness in mm")
        if self.model is LawModel.LINEAR:
            self._check_linear(w)
        else:
            self._check_monotone(w)
        lo, hi = self.range_width_mm
        number(lo, f"{w}: range_width_mm[0]", lo=0, what="a width in mm")
        number(hi, f"{w}: range_width_mm[1]", lo=lo, lo_open=True, what="a width in mm greater than the low end")
        number(self.rigid_below_rad, f"{w}: rigid_below_rad", what="an angle in radians")
        if not 0 <= self.rigid_below_rad <= self.range_angle_rad[0] + EDGE_TOL_RAD:
            raise CalibrationError(f"{w}: rigid_below_deg {math.degrees(self.rigid_below_rad):.2f}: expected between 0 "
                                   f"and the smallest calibrated angle, {math.degrees(self.range_angle_rad[0]):.2f}")
        # the file rounds rigid_below_deg: a threshold at the smallest calibrated angle stays there, so that angle
        # itself is a fold, not rigid
        object.__setattr__(self, "rigid_below_rad", min(float(self.rigid_below_rad), self.range_angle_rad[0]))
        number(self.sigma_within_rad, f"{w}: sigma_within_rad", lo=0)
        number(self.sigma_between_rad, f"{w}: sigma_between_rad", lo=0)
        if self.range_angle_rad[1] > math.pi + 1e-9:
            raise CalibrationError(f"{w}: range_width_mm {lo:g}-{hi:g} mm folds past 180 degrees "
                                   f"({math.degrees(self.range_angle_rad[1]):.1f}); lower the high end")
        object.__setattr__(self, "range_width_mm", (float(lo), float(hi)))
        object.__setattr__(self, "runs", tuple(self.runs))

    def _check_linear(self, w: str) -> None:
        number(self.a_rad, f"{w}: a_rad", lo=-math.pi, hi=math.pi)
        number(self.b, f"{w}: b", lo=0, lo_open=True, what="a positive slope")
        if self.knots_width_mm or self.knots_angle_rad or self.knots_covariance:
            raise CalibrationError(f"{w}: knots_width_mm, knots_angle_rad, knots_covariance belong to the monotone "
                                   f"law; this one is linear (model: linear)")
        c = np.asarray(self.covariance, dtype=float)
        if c.shape != (2, 2) or not np.all(np.isfinite(c)) or abs(c[0, 1] - c[1, 0]) > 1e-12 * (1 + abs(c).max()):
            raise CalibrationError(f"{w}: covariance must be a symmetric 2x2 matrix of (a_rad, b), found {c.tolist()}")
        if np.linalg.eigvalsh(c).min() < -1e-12 * (1 + abs(c).max()):
            raise CalibrationError(f"{w}: covariance is not positive semi-definite: {c.tolist()}")
        object.__setattr__(self, "covariance", tuple(tuple(float(x) for x in row) for row in c))

    def _check_monotone(self, w: str) -> None:
        if self.a_rad is not None or self.b is not None:
            raise CalibrationError(f"{w}: a_rad and b belong to the linear law; this one is monotone "
                                   f"(model: monotone): its law is knots_width_mm, knots_angle_rad")
        kw = tuple(number(x, f"{w}: knots_width_mm[{i}]", lo=0, what="a width in mm")
                   for i, x in enumerate(self.knots_width_mm))
        ka = tuple(number(x, f"{w}: knots_angle_rad[{i}]", lo=0, hi=2 * math.pi, what="an angle in radians")
                   for i, x in enumerate(self.knots_angle_rad))
        if len(kw) < 2 or len(ka) != len(kw):
            raise CalibrationError(f"{w}: knots_width_mm and knots_angle_rad: expected two lists of the same length, "
                                   f"2 or more, found {len(kw)} and {len(ka)}")
        if kw[0] != 0.0 or ka[0] != 0.0:
            raise CalibrationError(f"{w}: the first knot must be the origin (0 mm, 0 rad): a hinge of no width does "
                                   f"not fold; found ({kw[0]:g} mm, {ka[0]:g} rad)")
        if any(b <= a for a, b in zip(kw, kw[1:])):
            raise CalibrationError(f"{w}: knots_width_mm: expected strictly increasing widths, found {list(kw)}")
        if any(b < a for a, b in zip(ka, ka[1:])):
            i = next(i for i in range(1, len(ka)) if ka[i] < ka[i - 1])
            raise CalibrationError(f"{w}: knots_angle_rad[{i}] {ka[i]:.6g} is below knots_angle_rad[{i - 1}] "
                                   f"{ka[i - 1]:.6g}: the monotone law must not decrease")
        m = len(kw)
        c = np.zeros((m, m)) if not self.knots_covariance else np.asarray(self.knots_covariance, dtype=float)
        if (c.shape != (m, m) or not np.all(np.isfinite(c))
                or np.abs(c - c.T).max() > 1e-12 * (1 + abs(c).max())):
            raise CalibrationError(f"{w}: knots_covariance must be a symmetric {m}x{m} matrix of knots_angle_rad, "
                                   f"found shape {c.shape}")
        if np.abs(c[0]).max() > 0:
            raise CalibrationError(f"{w}: knots_covariance: row and column 0 must be 0 (the origin is not fitted)")
        if np.linalg.eigvalsh(c).min() < -1e-12 * (1 + abs(c).max()):
            raise CalibrationError(f"{w}: knots_covariance is not positive semi-definite")
        object.__setattr__(self, "knots_width_mm", kw)
        object.__setattr__(self, "knots_angle_rad", ka)
        object.__setattr__(self, "knots_covariance", tuple(tuple(float(x) for x in row) for row in c))

    # ------------------------------------------------------------------ construction
    @classmethod
    def paper_default(cls) -> "Calibration":
        """The paper's fit, a = 0.46 rad and b = 0.1 (Kwok et al., section 5), for h = d = 0.3 mm.

        The paper gives no uncertainty (covariance and scatter are zero, so intervals collapse to the width) and no
        calibrated range: 0.25-8 mm (about 31-179 degrees at h = d = 0.3 mm) is assumed. Fit your own.
        """
        return cls(a_rad=0.46, b=0.1, h_mm=0.3, d_mm=0.3, range_width_mm=(0.25, 8.0),
                   label="paper's fit (Kwok et al., 4D Printing for Freeform Surfaces, section 5)", source="paper",
                   notes="a and b from the paper; h_mm and d_mm are defaults to replace with yours; the paper reports "
                         "no uncertainty and no calibrated range: range_width_mm is assumed")

    # ------------------------------------------------------------------ the law
    @property
    def slope_rad_per_mm(self) -> float:
        """d alpha / d L = b * sqrt(h / d^3), radians per mm, of the linear law.

        Raises
        ------
        CalibrationError
            For a monotone law, whose slope changes from segment to segment.
        """
        if self.model is not LawModel.LINEAR:
            raise CalibrationError("a monotone law has no single slope; use angle_rad (it is piecewise linear)")
        return self.b * math.sqrt(self.h_mm / self.d_mm ** 3)

    def _forward(self, w):
        if self.model is LawModel.LINEAR:
            return self.a_rad + self.slope_rad_per_mm * w
        return evaluate(self.knots_width_mm, self.knots_angle_rad, w)

    @property
    def range_angle_rad(self) -> tuple[float, float]:
        """The angles (radians) the calibrated widths fold to: (angle at range_width_mm[0], at [1])."""
        lo, hi = self.range_width_mm
        return (float(self._forward(lo)), float(self._forward(hi)))

    def angle_rad(self, width_mm):
        """The fold angle (radians) of a hinge ``width_mm`` wide: float for a float, array for an array.

        The forward law is evaluated as given, also outside the calibrated range (the monotone law continues its
        first and last segments).
        """
        w = np.asarray(width_mm, dtype=float)
        out = np.asarray(self._forward(w), dtype=float)
        return float(out) if out.ndim == 0 else out

    def angle_fit_sd_rad(self, width_mm):
        """Standard deviation of the law itself at ``width_mm`` (radians): the fit's uncertainty, no scatter."""
        w = np.asarray(width_mm, dtype=float)
        out = np.sqrt(np.maximum(self._fit_var(w), 0.0))
        return float(out) if out.ndim == 0 else out

    def _fit_var(self, w: np.ndarray) -> np.ndarray:
        if self.model is LawModel.LINEAR:
            x = self.slope_rad_per_mm / self.b * w
            c = self.covariance
            return c[0][0] + 2 * c[0][1] * x + c[1][1] * x * x
        # the law at w is (1 - t) y_i + t y_i+1 on its segment: var = B C B' with B's two weights
        kw, C = np.asarray(self.knots_width_mm), np.asarray(self.knots_covariance)
        i = np.clip(np.searchsorted(kw, w, side="right") - 1, 0, len(kw) - 2)
        t = (w - kw[i]) / (kw[i + 1] - kw[i])
        return (1 - t) ** 2 * C[i, i] + 2 * t * (1 - t) * C[i, i + 1] + t ** 2 * C[i + 1, i + 1]

    def angle_sd_rad(self, width_mm):
        """Predicted standard deviation of the angle one new hinge of ``width_mm`` folds to (radians)."""
        w = np.asarray(width_mm, dtype=float)
        var = self._fit_var(w) + self.sigma_within_rad ** 2 + self.sigma_between_rad ** 2
        out = np.sqrt(np.maximum(var, 0.0))
        return float(out) if out.ndim == 0 else out

    # ------------------------------------------------------------------ the inverse
    def width_for_angle(self, angle_rad: float, *, policy: str = "error", pitch_mm: float | None = None) -> WidthResult:
        """The hinge width (mm) that folds to ``|angle_rad|``, with its 95 % interval.

        For the monotone law, where it is flat (two knots of one angle) every width of the flat stretch folds to
        that angle: the narrowest is chosen (the smallest hinge, the most panel kept), and its interval uses the
        slope of the segment that rises to it.

        Parameters
        ----------
        angle_rad : float
            The fold angle in radians; the sign (valley/mountain) does not change the width.
        policy : {"error", "snap", "rigid", "clamp"}
            For an angle between ``rigid_below_rad`` and the smallest calibrated angle: "error" refuses, "snap"
            raises it to the smallest calibrated width, "rigid" makes the edge rigid, "clamp" snaps it.
            For an angle above the calibrated range: only "clamp" accepts it (cut to the largest width).
            Below ``rigid_below_rad`` an edge is always rigid (width 0).
        pitch_mm : float, optional
            The projector's pixel pitch: also report the width as whole pixels and the angle error that causes.

        Raises
        ------
        CalibrationError
            If the angle is outside what the policy accepts, not finite, or beyond 180 degrees.
        """
        try:
            res = self._solve(np.array([angle_rad], dtype=float), policy, pitch_mm)
        except _PolicyError as e:
            raise CalibrationError(e.message) from None
        return res[0]

    def widths_for_angles(self, angles_rad, *, policy: str = "error", pitch_mm: float | None = None) -> WidthResults:
        """Vectorized :meth:`width_for_angle` for an array of shape (n,) of angles in radians.

        Raises
        ------
        CalibrationError
            Naming the first offending hinge index and its angle in degrees.
        """
        a = np.asarray(angles_rad, dtype=float)
        if a.ndim != 1:
            raise CalibrationError(f"angles: expected a 1-D array of angles in radians, found shape {a.shape}")
        try:
            return self._solve(a, policy, pitch_mm)
        except _PolicyError as e:
            raise CalibrationError(f"hinge {e.index}: {e.message}") from None

    def _solve(self, ang: np.ndarray, policy: str, pitch_mm: float | None) -> WidthResults:
        _check_policy(policy)
        if pitch_mm is not None:
            number(pitch_mm, "pitch_mm", lo=0, lo_open=True, what="a pixel pitch in mm")
        mag = np.abs(ang)
        bad = ~np.isfinite(mag) | (mag > math.pi + 1e-12)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise _PolicyError(i, f"angle {ang[i]!r} rad is not a fold angle (expected finite, |angle| <= 180 degrees)")
        alo, ahi = self.range_angle_rad
        rigid, below, above = self._bands(mag)
        status = np.full(ang.shape, "ok", dtype="<U7")
        if below.any() and policy == "error":
            i = int(np.flatnonzero(below)[0])
            raise _PolicyError(i, f"angle {math.degrees(ang[i]):.2f} degrees is below the smallest calibrated angle "
                                  f"{math.degrees(alo):.2f} (reachable {self._reach()}; rigid below "
                                  f"{math.degrees(self.rigid_below_rad):.2f}); use policy 'snap' or 'rigid'")
        if above.any() and policy != "clamp":
            i = int(np.flatnonzero(above)[0])
            raise _PolicyError(i, f"angle {math.degrees(ang[i]):.2f} degrees is above the largest calibrated angle "
                                  f"{math.degrees(ahi):.2f} (reachable {self._reach()}); use policy 'clamp' to cut it")
        if policy == "rigid":
            rigid = rigid | below
        else:
            status[below] = "snapped"
        status[rigid] = "rigid"
        status[above] = "clamped"
        target = np.clip(mag, alo, ahi)  # the angle the printed width aims at
        width, sd = (self._invert_linear if self.model is LawModel.LINEAR else self._invert_monotone)(target, rigid)
        q = _t975(self.dof)
        lo, hi = np.maximum(width - q * sd, 0.0), width + q * sd
        lo[rigid] = hi[rigid] = 0.0
        angle_sd = np.asarray(self.angle_sd_rad(width), dtype=float).reshape(width.shape)
        angle_sd[rigid] = 0.0
        extra = {}
        if pitch_mm is not None:
            qw = np.round(width / pitch_mm) * pitch_mm
            qw = np.where(rigid, 0.0, np.maximum(qw, pitch_mm))
            realized = np.where(rigid, 0.0, self._forward(qw))
            err = np.where(rigid, 0.0, realized - self._forward(width))
            extra = dict(quantized_width_mm=qw, realized_angle_rad=realized, quantization_error_rad=err)
        return WidthResults(angle_rad=ang.copy(), width_mm=width, width_lo_mm=lo, width_hi_mm=hi, status=status,
                            angle_sd_rad=angle_sd, pitch_mm=None if pitch_mm is None else float(pitch_mm), **extra)

    def _bands(self, mag: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Masks of |angles| ``mag``: rigid (below ``rigid_below_rad``), below the calibrated range (the dead
        band) and above it."""
        alo, ahi = self.range_angle_rad
        rigid = mag < self.rigid_below_rad
        return rigid, ~rigid & (mag < alo - EDGE_TOL_RAD), mag > ahi + EDGE_TOL_RAD

    def refused(self, angles_rad, policy: str) -> np.ndarray:
        """Which finite angles ``policy`` refuses (those :meth:`widths_for_angles` raises for), shape (n,) bool.

        "error" refuses the dead band (between ``rigid_below_rad`` and the smallest calibrated angle) and
        everything above the range; "snap" and "rigid" only above the range; "clamp" nothing.

        Raises
        ------
        CalibrationError
            For an unknown policy.
        """
        _check_policy(policy)
        _, below, above = self._bands(np.abs(np.asarray(angles_rad, dtype=float)))
        return {"error": below | above, "clamp": np.zeros_like(above)}.get(policy, above)

    def _invert_linear(self, target: np.ndarray, rigid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Width (n,) for target angles within the calibrated range, and its standard deviation (delta method)."""
        wlo, whi = self.range_width_mm
        k = self.slope_rad_per_mm
        width = (target - self.a_rad) / k
        width = np.clip(width, wlo, whi)
        width[rigid] = 0.0
        # delta method on L = (alpha - a) / (b s): dL/da = -1/(b s), dL/db = -L/b
        c = self.covariance
        g0, g1 = -1.0 / k, -width / self.b
        sd = np.sqrt(np.maximum(c[0][0] * g0 * g0 + 2 * c[0][1] * g0 * g1 + c[1][1] * g1 * g1, 0.0))
        return width, sd

    def _invert_monotone(self, target: np.ndarray, rigid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The narrowest width (n,) that folds to each target, and its standard deviation.

        Delta method on L = f^-1(alpha): sd_L = sd(f(L)) / f'(L), with f' the slope of the segment the width
        lies on; where the width ends a flat stretch's narrow side, the slope of the segment rising to it.
        """
        kw, ka = self.knots_width_mm, self.knots_angle_rad
        wlo, whi = self.range_width_mm
        width, seg = inverse_narrowest(kw, ka, target)
        width = np.clip(width, wlo, whi)
        width[rigid] = 0.0
        rising = segment_slope(kw, ka, seg)
        here = np.clip(np.searchsorted(np.asarray(kw), width, side="right") - 1, 0, len(kw) - 2)
        slope = segment_slope(kw, ka, here)
        slope = np.where(slope > 0, slope, rising)
        with np.errstate(divide="ignore", invalid="ignore"):
            sd = np.sqrt(np.maximum(self._fit_var(width), 0.0)) / slope
        sd = np.where(slope > 0, sd, np.inf)
        sd[rigid] = 0.0
        return width, sd

    def _reach(self) -> str:
        (wlo, whi), (alo, ahi) = self.range_width_mm, self.range_angle_rad
        return f"{math.degrees(alo):.2f}-{math.degrees(ahi):.2f} degrees with widths {wlo:g}-{whi:g} mm"

    # ------------------------------------------------------------------ what a printer can fold
    def reachable_set(self, pitch_mm: float) -> "ReachableFolds":
        """The folds this calibration can print at a pixel pitch: a :class:`calibration.ReachableFolds`.

        Parameters
        ----------
        pitch_mm : float
            Millimetres per projector pixel across the hinge (along its normal in the build plane).

        Raises
        ------
        CalibrationError
            If ``pitch_mm`` is not a positive number.
        """
        from calibration.reachable import reachable_folds

        return reachable_folds(self, pitch_mm)

    def identity(self) -> dict:
        """What :attr:`sha256` hashes: every number that changes an answer of this calibration.

        The law (model and its parameters), their covariance, the scatter and degrees of freedom, h and d, the
        calibrated range and the rigid threshold, as the calibration file stores them. Descriptive entries (label,
        source, notes, date, materials, runs, n_points, r2, h_measures, d_measures) are left out: editing a note
        does not make another calibration.
        """
        d = self.to_dict()
        keys = ["h_mm", "d_mm", "range_width_mm", "rigid_below_deg", "sigma_within_rad", "sigma_between_rad", "dof"]
        keys += (["a_rad", "b", "covariance"] if self.model is LawModel.LINEAR
                 else ["knots_width_mm", "knots_angle_rad", "knots_covariance"])
        return {"kind": KIND, "model": self.model.value, **{k: _canonical(d[k]) for k in keys}}

    @property
    def sha256(self) -> str:
        """The calibration's identity: sha256 (hex) of :meth:`identity` as canonical JSON.

        Canonical JSON: keys sorted, no spaces, every number a float in Python's shortest round-trip form (dof an
        integer or null). A calibration saved and loaded again keeps its sha256; so does the paper's default.
        """
        text_ = json.dumps(self.identity(), sort_keys=True, separators=(",", ":"), allow_nan=False)
        return hashlib.sha256(text_.encode("utf-8")).hexdigest()

    # ------------------------------------------------------------------ the file
    def to_dict(self) -> dict:
        """The YAML mapping of this calibration; degrees only where a key says _deg.

        A linear calibration is written as schema_version 1 (every version of fab4d reads it); a monotone one as
        schema_version 2, which adds ``model`` (linear/monotone) and the knots, and keeps the formula in ``formula``.
        """
        m = self.materials
        if self.model is LawModel.LINEAR:
            head = {"schema_version": SCHEMA_VERSION, "kind": KIND, "label": self.label, "source": self.source,
                    "model": MODEL, "a_rad": self.a_rad, "b": self.b,
                    "covariance": [list(r) for r in self.covariance]}
        else:
            head = {"schema_version": SCHEMA_VERSION_MODEL, "kind": KIND, "label": self.label, "source": self.source,
                    "model": self.model.value, "formula": FORMULA_MONOTONE,
                    "knots_width_mm": list(self.knots_width_mm), "knots_angle_rad": list(self.knots_angle_rad),
                    "knots_covariance": [list(r) for r in self.knots_covariance]}
        return {
            **head,
            "sigma_within_rad": self.sigma_within_rad,
            "sigma_between_rad": self.sigma_between_rad,
            "dof": self.dof,
            "r2": self.r2,
            "n_points": self.n_points,
            "h_mm": self.h_mm,
            "h_measures": self.h_measures,
            "d_mm": self.d_mm,
            "d_measures": self.d_measures,
            "range_width_mm": list(self.range_width_mm),
            "range_angle_deg": [math.degrees(x) for x in self.range_angle_rad],
            "rigid_below_deg": round(math.degrees(self.rigid_below_rad), 9),
            "materials": dataclasses.asdict(m),
            "runs": list(self.runs),
            "date": self.date,
            "notes": self.notes,
        }

    @classmethod
    def from_dict(cls, data, where: str = "calibration") -> "Calibration":
        """Validate a YAML mapping (see :meth:`to_dict`) into a Calibration.

        Raises
        ------
        CalibrationError
            Naming ``where`` and the key for any missing, unknown or out-of-range entry.
        """
        if not isinstance(data, dict):
            raise CalibrationError(f"{where}: expected a mapping, found {type(data).__name__}")
        ver = integer(data.get("schema_version"), f"{where}: schema_version", lo=1) if "schema_version" in data \
            else None
        if ver is not None and ver not in SCHEMAS:
            raise CalibrationError(f"{where}: schema_version {ver} is not supported (this version reads "
                                   f"{' and '.join(map(str, SCHEMAS))}); upgrade fab4d")
        model = LawModel.LINEAR
        if ver == SCHEMA_VERSION_MODEL:
            model = _law_model(data.get("model"), where)
        common = ["sigma_within_rad", "sigma_between_rad", "dof", "r2", "n_points", "h_measures", "d_measures",
                  "range_angle_deg", "rigid_below_deg", "materials", "runs", "date", "notes", "kind", "label",
                  "source"]
        if ver == SCHEMA_VERSION_MODEL and model is LawModel.MONOTONE:
            required = ["schema_version", "model", "knots_width_mm", "knots_angle_rad", "h_mm", "d_mm",
                        "range_width_mm"]
            optional = ["formula", "knots_covariance"] + common
        elif ver == SCHEMA_VERSION_MODEL:
            required = ["schema_version", "model", "a_rad", "b", "h_mm", "d_mm", "range_width_mm"]
            optional = ["formula", "covariance"] + common
        else:
            required = ["schema_version", "a_rad", "b", "h_mm", "d_mm", "range_width_mm"]
            optional = ["model", "covariance"] + common
        d = check_keys(data, where, required, optional)
        if d.get("kind", KIND) != KIND:
            raise CalibrationError(f"{where}: kind is {d['kind']!r}, expected {KIND!r} (is this a run file?)")
        rw = d["range_width_mm"]
        if not isinstance(rw, list) or len(rw) != 2:
            raise CalibrationError(f"{where}: range_width_mm: expected [low, high] in mm, found {rw!r}")
        law = (_linear_fields(d, where) if model is LawModel.LINEAR else _monotone_fields(d, where))
        mat = check_keys(d.get("materials") or {}, f"{where}: materials", [],
                         [f.name for f in dataclasses.fields(Materials)])
        materials = Materials(
            film=text(mat.get("film"), f"{where}: materials.film"),
            resin=text(mat.get("resin"), f"{where}: materials.resin"),
            **{k: (None if mat.get(k) is None else number(mat[k], f"{where}: materials.{k}"))
               for k in ("exposure_s", "oven_temp_c", "oven_time_s")})
        runs = d.get("runs") or []
        if not isinstance(runs, list):
            raise CalibrationError(f"{where}: runs: expected a list, found {runs!r}")
        dof = d.get("dof")
        try:
            cal = cls(
                **law,
                h_mm=number(d["h_mm"], f"{where}: h_mm", lo=0, lo_open=True, what="a thickness in mm"),
                d_mm=number(d["d_mm"], f"{where}: d_mm", lo=0, lo_open=True, what="a thickness in mm"),
                range_width_mm=(number(rw[0], f"{where}: range_width_mm[0]", lo=0, what="a width in mm"),
                                number(rw[1], f"{where}: range_width_mm[1]", lo=0, what="a width in mm")),
                sigma_within_rad=number(d.get("sigma_within_rad", 0.0), f"{where}: sigma_within_rad", lo=0),
                sigma_between_rad=number(d.get("sigma_between_rad", 0.0), f"{where}: sigma_between_rad", lo=0),
                dof=None if dof is None else integer(dof, f"{where}: dof", lo=1),
                r2=None if d.get("r2") is None else number(d["r2"], f"{where}: r2"),
                n_points=integer(d.get("n_points", 0), f"{where}: n_points", lo=0),
                rigid_below_rad=math.radians(number(d.get("rigid_below_deg", 3.0), f"{where}: rigid_below_deg",
                                                    lo=0, hi=90, what="an angle in degrees")),
                label=text(d.get("label", ""), f"{where}: label") or "",
                source=text(d.get("source", "fit"), f"{where}: source") or "fit",
                h_measures=text(d.get("h_measures", H_MEASURES_DEFAULT), f"{where}: h_measures") or "",
                d_measures=text(d.get("d_measures", D_MEASURES_DEFAULT), f"{where}: d_measures") or "",
                materials=materials,
                runs=tuple(str(r) for r in runs),
                date=text(d.get("date", ""), f"{where}: date") or "",
                notes=text(d.get("notes", ""), f"{where}: notes") or "",
            )
        except CalibrationError as e:  # the dataclass's own checks: say which file
            raise CalibrationError(str(e).replace("calibration:", f"{where}:", 1)) from None
        if "range_angle_deg" in d:  # written for people to read; must agree with the law
            ra = d["range_angle_deg"]
            want = [math.degrees(x) for x in cal.range_angle_rad]
            if (not isinstance(ra, list) or len(ra) != 2
                    or any(abs(number(x, f"{where}: range_angle_deg") - w) > 1e-6 for x, w in zip(ra, want))):
                fix = "a_rad/b" if model is LawModel.LINEAR else "the knots"
                raise CalibrationError(f"{where}: range_angle_deg {ra!r} does not match the law at range_width_mm "
                                       f"(expected [{want[0]:.6f}, {want[1]:.6f}]); delete it or fix {fix}/range")
        return cal

    @classmethod
    def load(cls, path: str | os.PathLike) -> "Calibration":
        """Read and validate a calibration YAML file.

        Raises
        ------
        CalibrationError
            If the file is missing, not YAML, or not a valid calibration (the message names file and key).
        """
        path = pathlib.Path(path)
        return cls.from_dict(load_yaml(path, "calibration file"), where=str(path))

    def save(self, path: str | os.PathLike) -> None:
        """Write this calibration as YAML, atomically (a reader never sees a half-written file)."""
        formula = MODEL if self.model is LawModel.LINEAR else FORMULA_MONOTONE
        header = (f"# fab4d hinge calibration: {formula}\n"
                  f"# angles in radians unless a key ends in _deg; lengths in mm\n")
        # a monotone law's knots and their covariance, one row a line (a linear file keeps schema 1's layout)
        flow = None if self.model is LawModel.MONOTONE else False
        atomic_write(path, header + yaml.safe_dump(self.to_dict(), sort_keys=False, allow_unicode=True,
                                                   default_flow_style=flow, width=100000 if flow is None else 80))
        log.info("wrote calibration %s", path)

    def replace(self, **changes) -> "Calibration":
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)


def _check_policy(policy: str) -> None:
    if policy not in POLICIES:
        raise CalibrationError(f"policy: expected one of {', '.join(POLICIES)}, found {policy!r}")


class _PolicyError(Exception):
    def __init__(self, index: int, message: str):
        super().__init__(message)
        self.index, self.message = index, message


def today_utc() -> str:
    return _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def _canonical(v):
    """A value of :meth:`Calibration.to_dict` for hashing: floats as floats (-0.0 as 0.0), lists of them."""
    if isinstance(v, (list, tuple)):
        return [_canonical(x) for x in v]
    if v is None or isinstance(v, bool):
        return v
    if isinstance(v, int) and not isinstance(v, bool):
        return v
    return float(v) + 0.0


def _law_model(value, where: str) -> LawModel:
    try:
        return LawModel(value)
    except ValueError:
        raise CalibrationError(f"{where}: model: expected linear or monotone, found {value!r}") from None


def _nested(value, where: str, shape: tuple[int, int]) -> tuple:
    """A nested list of numbers of the given shape, as a tuple of tuples."""
    rows = value
    if not (isinstance(rows, list) and all(isinstance(r, list) for r in rows)
            and len(rows) == shape[0] and all(len(r) == shape[1] for r in rows)):
        found = (f"{len(rows)} rows of {sorted({len(r) for r in rows if isinstance(r, list)})} entries"
                 if isinstance(rows, list) else repr(rows))
        raise CalibrationError(f"{where}: expected a {shape[0]}x{shape[1]} nested list (one row and column per "
                               f"knot), found {found}")
    return tuple(tuple(number(x, where) for x in r) for r in rows)


def _linear_fields(d: dict, where: str) -> dict:
    cov = d.get("covariance", [[0.0, 0.0], [0.0, 0.0]])
    if not (isinstance(cov, list) and len(cov) == 2 and all(isinstance(r, list) and len(r) == 2 for r in cov)):
        raise CalibrationError(f"{where}: covariance: expected a 2x2 nested list, found {cov!r}")
    return dict(model=LawModel.LINEAR,
                a_rad=number(d["a_rad"], f"{where}: a_rad"),
                b=number(d["b"], f"{where}: b", lo=0, lo_open=True, what="a positive slope"),
                covariance=tuple(tuple(number(x, f"{where}: covariance") for x in r) for r in cov))


def _monotone_fields(d: dict, where: str) -> dict:
    out = {"model": LawModel.MONOTONE}
    for key in ("knots_width_mm", "knots_angle_rad"):
        v = d[key]
        if not isinstance(v, list):
            raise CalibrationError(f"{where}: {key}: expected a list of numbers, found {v!r}")
        out[key] = tuple(number(x, f"{where}: {key}[{i}]") for i, x in enumerate(v))
    if len(out["knots_width_mm"]) != len(out["knots_angle_rad"]):
        raise CalibrationError(f"{where}: knots_width_mm and knots_angle_rad: expected lists of the same length, "
                               f"found {len(out['knots_width_mm'])} and {len(out['knots_angle_rad'])}")
    if "knots_covariance" in d:
        m = len(out["knots_width_mm"])
        out["knots_covariance"] = _nested(d["knots_covariance"], f"{where}: knots_covariance", (m, m))
    return out
