"""The angle-width law of a hinge and its inverse: linear (the paper's) or monotone piecewise linear.

The paper (Kwok et al., section 5) fits the bending angle alpha (radians, angle between the two panels' normals,
0 = flat) against the hinge width L as ``alpha = a + b * sqrt(h / d**3) * L``, with h the active (film)
thickness and d the passive (resin) thickness; L * sqrt(h/d^3) has no unit, so h, d and L share one unit: mm.
The law's intercept (0.46 rad in the paper) means small folds are out of reach: below a small threshold a hinge is
made rigid, and between that threshold and the smallest calibrated angle the caller must choose (an error by
default). A lab whose coupons measure narrow hinges fits the monotone law instead: a non-decreasing piecewise-linear
alpha(L) through (0, 0) and knots at the measured widths (:mod:`calibration.monotone_fit`), which reaches the
small folds those hinges make. Either way the reachable folds are the law over the widths it was measured on.

This module is the law itself (:class:`Calibration`: its fields, checks, the forward law and its uncertainty);
the widths for angles and the policies are :mod:`calibration.widths`, the file and the identity
:mod:`calibration.calibration_file`.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import math
import os
import pathlib
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from calibration.config_keys import load_yaml, number
from calibration.errors import CalibrationError
from calibration.law_model import LawModel
from calibration.piecewise import evaluate
from calibration.widths import EDGE_TOL_RAD, PolicyError, WidthResult, WidthResults, bands, check_policy, solve

if TYPE_CHECKING:
    from calibration.reachable import ReachableFolds

H_MEASURES_DEFAULT = ("h: thickness of the active layer, the pre-strained polystyrene (Shrinky-Dinks) film "
                      "as printed on, before baking")
D_MEASURES_DEFAULT = ("d: thickness of the passive layer, the cured resin that bends with the hinge "
                      "(the constraining layer over the hinge gap, one side)")


@dataclass(frozen=True)
class Materials:
    """What the fit was made with; None where not recorded."""

    film: str | None = None
    resin: str | None = None
    exposure_s: float | None = None
    oven_temp_c: float | None = None
    oven_time_s: float | None = None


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
            res = solve(self, np.array([angle_rad], dtype=float), policy, pitch_mm)
        except PolicyError as e:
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
            return solve(self, a, policy, pitch_mm)
        except PolicyError as e:
            raise CalibrationError(f"hinge {e.index}: {e.message}") from None

    def refused(self, angles_rad, policy: str) -> np.ndarray:
        """Which finite angles ``policy`` refuses (those :meth:`widths_for_angles` raises for), shape (n,) bool.

        "error" refuses the dead band (between ``rigid_below_rad`` and the smallest calibrated angle) and
        everything above the range; "snap" and "rigid" only above the range; "clamp" nothing.

        Raises
        ------
        CalibrationError
            For an unknown policy.
        """
        check_policy(policy)
        _, below, above = bands(self, np.abs(np.asarray(angles_rad, dtype=float)))
        return {"error": below | above, "clamp": np.zeros_like(above)}.get(policy, above)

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
        from calibration.calibration_file import identity

        return identity(self)

    @property
    def sha256(self) -> str:
        """The calibration's identity: sha256 (hex) of :meth:`identity` as canonical JSON.

        Canonical JSON: keys sorted, no spaces, every number a float in Python's shortest round-trip form (dof an
        integer or null). A calibration saved and loaded again keeps its sha256; so does the paper's default.
        """
        from calibration.calibration_file import sha256

        return sha256(self)

    # ------------------------------------------------------------------ the file
    def to_dict(self) -> dict:
        """The YAML mapping of this calibration; degrees only where a key says _deg.

        A linear calibration is written as schema_version 1 (every version of fab4d reads it); a monotone one as
        schema_version 2, which adds ``model`` (linear/monotone) and the knots, and keeps the formula in ``formula``.
        """
        from calibration.calibration_file import to_dict

        return to_dict(self)

    @classmethod
    def from_dict(cls, data, where: str = "calibration") -> "Calibration":
        """Validate a YAML mapping (see :meth:`to_dict`) into a Calibration.

        Raises
        ------
        CalibrationError
            Naming ``where`` and the key for any missing, unknown or out-of-range entry.
        """
        from calibration.calibration_file import from_dict

        return from_dict(cls, data, where)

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
        from calibration.calibration_file import save

        save(self, path)

    def replace(self, **changes) -> "Calibration":
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)


def today_utc() -> str:
    """Now, in UTC, as the calibration files date things: ``2026-12-21T09:30:00Z``."""
    return _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
