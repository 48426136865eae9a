"""The hinge widths a calibration gives for fold angles, and the policies for angles it cannot fold as asked.

:meth:`calibration.Calibration.width_for_angle` returns a :class:`WidthResult` for one angle,
:meth:`~calibration.Calibration.widths_for_angles` a :class:`WidthResults` for many: the width to print, its 95 %
interval, the status the policy gave it and, with a pixel pitch, the width in whole pixels. :data:`POLICIES` are
what an angle outside the calibrated range may become: "error" refuses it, "snap" raises an angle of the dead band
(between the rigid threshold and the smallest calibrated angle) to the smallest calibrated width, "rigid" makes
its edge rigid, "clamp" snaps it and also cuts an angle above the range to the largest width.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Generic, TypeVar

import numpy as np

from calibration.config_keys import number
from calibration.errors import CalibrationError
from calibration.law_model import LawModel
from calibration.piecewise import inverse_narrowest, segment_slope
from calibration.read_only import read_only_arrays

if TYPE_CHECKING:
    from calibration.law import Calibration

POLICIES = ("error", "snap", "rigid", "clamp")
STATUSES = ("ok", "rigid", "snapped", "clamped")
EDGE_TOL_RAD = 1e-9  # so that width_for_angle(angle_rad(range edge)) is not refused by a rounding error

N = TypeVar("N")  # a number: float for one angle, a float array (n,) for many
S = TypeVar("S")  # a status: str for one angle, a str array (n,) for many


@dataclass(frozen=True)
class _Widths(Generic[N, S]):
    """The fields of :class:`WidthResult` (one angle) and :class:`WidthResults` (arrays (n,), many angles).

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

    angle_rad: N
    width_mm: N
    width_lo_mm: N
    width_hi_mm: N
    status: S
    angle_sd_rad: N
    pitch_mm: float | None = None
    quantized_width_mm: N | None = None
    realized_angle_rad: N | None = None
    quantization_error_rad: N | None = None


@dataclass(frozen=True)
class WidthResult(_Widths[float, str]):
    """The hinge width for one requested angle (the attributes are :class:`_Widths`')."""


@dataclass(frozen=True)
class WidthResults(_Widths[np.ndarray, np.ndarray]):
    """Widths for many angles at once: the fields of :class:`WidthResult` as read-only arrays of shape (n,)."""

    def __post_init__(self):
        read_only_arrays(self)

    def __len__(self) -> int:
        return len(self.width_mm)

    def __getitem__(self, i: int) -> WidthResult:
        return WidthResult(**{f.name: _item(getattr(self, f.name), i) for f in dataclasses.fields(self)})


def _item(value, i: int):
    """Entry ``i`` of an array field as a Python float or str; a scalar field (the pitch, or None) as it is."""
    return value[i].item() if isinstance(value, np.ndarray) else value


def t975(dof: int | None) -> float:
    """The two-sided 95 % quantile of Student's t with ``dof`` degrees of freedom (the normal's without)."""
    if dof is None or dof <= 0:
        return 1.959963984540054
    from scipy.stats import t

    return float(t.ppf(0.975, dof))


def check_policy(policy: str) -> None:
    """Refuse a policy not in :data:`POLICIES` (a CalibrationError naming the known ones)."""
    if policy not in POLICIES:
        raise CalibrationError(f"policy: expected one of {', '.join(POLICIES)}, found {policy!r}")


class PolicyError(Exception):
    """An angle the policy refuses: its index among the angles asked for, and why."""

    def __init__(self, index: int, message: str):
        super().__init__(message)
        self.index, self.message = index, message


def solve(cal: Calibration, ang: np.ndarray, policy: str, pitch_mm: float | None) -> WidthResults:
    """The widths for the angles ``ang`` (n,) in radians, under ``policy`` and an optional pixel pitch.

    Raises
    ------
    PolicyError
        For the first angle the policy refuses, or that is not a fold angle (the caller words it).
    CalibrationError
        For an unknown policy or a pitch that is not a positive number.
    """
    check_policy(policy)
    if pitch_mm is not None:
        number(pitch_mm, "pitch_mm", lo=0, lo_open=True, what="a pixel pitch in mm")
    mag = np.abs(ang)
    bad = ~np.isfinite(mag) | (mag > math.pi + 1e-12)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise PolicyError(i, f"angle {ang[i]!r} rad is not a fold angle (expected finite, |angle| <= 180 degrees)")
    alo, ahi = cal.range_angle_rad
    rigid, below, above = bands(cal, mag)
    status = np.full(ang.shape, "ok", dtype="<U7")
    if below.any() and policy == "error":
        i = int(np.flatnonzero(below)[0])
        raise PolicyError(i, f"angle {math.degrees(ang[i]):.2f} degrees is below the smallest calibrated angle "
                              f"{math.degrees(alo):.2f} (reachable {_reach(cal)}; rigid below "
                              f"{math.degrees(cal.rigid_below_rad):.2f}); use policy 'snap' or 'rigid'")
    if above.any() and policy != "clamp":
        i = int(np.flatnonzero(above)[0])
        raise PolicyError(i, f"angle {math.degrees(ang[i]):.2f} degrees is above the largest calibrated angle "
                              f"{math.degrees(ahi):.2f} (reachable {_reach(cal)}); use policy 'clamp' to cut it")
    if policy == "rigid":
        rigid = rigid | below
    else:
        status[below] = "snapped"
    status[rigid] = "rigid"
    status[above] = "clamped"
    target = np.clip(mag, alo, ahi)  # the angle the printed width aims at
    width, sd = (_invert_linear if cal.model is LawModel.LINEAR else _invert_monotone)(cal, target, rigid)
    q = t975(cal.dof)
    lo, hi = np.maximum(width - q * sd, 0.0), width + q * sd
    lo[rigid] = hi[rigid] = 0.0
    angle_sd = np.asarray(cal.angle_sd_rad(width), dtype=float).reshape(width.shape)
    angle_sd[rigid] = 0.0
    extra = {}
    if pitch_mm is not None:
        qw = np.round(width / pitch_mm) * pitch_mm
        qw = np.where(rigid, 0.0, np.maximum(qw, pitch_mm))
        realized = np.where(rigid, 0.0, cal.angle_rad(qw))
        err = np.where(rigid, 0.0, realized - cal.angle_rad(width))
        extra = dict(quantized_width_mm=qw, realized_angle_rad=realized, quantization_error_rad=err)
    return WidthResults(angle_rad=ang.copy(), width_mm=width, width_lo_mm=lo, width_hi_mm=hi, status=status,
                        angle_sd_rad=angle_sd, pitch_mm=None if pitch_mm is None else float(pitch_mm), **extra)


def bands(cal: Calibration, mag: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Masks of |angles| ``mag``: rigid (below ``rigid_below_rad``), below the calibrated range (the dead
    band) and above it."""
    alo, ahi = cal.range_angle_rad
    rigid = mag < cal.rigid_below_rad
    return rigid, ~rigid & (mag < alo - EDGE_TOL_RAD), mag > ahi + EDGE_TOL_RAD


def _invert_linear(cal: Calibration, target: np.ndarray, rigid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Width (n,) for target angles within the calibrated range, and its standard deviation (delta method)."""
    wlo, whi = cal.range_width_mm
    k = cal.slope_rad_per_mm
    width = (target - cal.a_rad) / k
    width = np.clip(width, wlo, whi)
    width[rigid] = 0.0
    # delta method on L = (alpha - a) / (b s): dL/da = -1/(b s), dL/db = -L/b
    c = cal.covariance
    g0, g1 = -1.0 / k, -width / cal.b
    sd = np.sqrt(np.maximum(c[0][0] * g0 * g0 + 2 * c[0][1] * g0 * g1 + c[1][1] * g1 * g1, 0.0))
    return width, sd


def _invert_monotone(cal: Calibration, target: np.ndarray, rigid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The narrowest width (n,) that folds to each target, and its standard deviation.

    Delta method on L = f^-1(alpha): sd_L = sd(f(L)) / f'(L), with f' the slope of the segment the width
    lies on; where the width ends a flat stretch's narrow side, the slope of the segment rising to it.
    """
    kw, ka = cal.knots_width_mm, cal.knots_angle_rad
    wlo, whi = cal.range_width_mm
    width, seg = inverse_narrowest(kw, ka, target)
    width = np.clip(width, wlo, whi)
    width[rigid] = 0.0
    rising = segment_slope(kw, ka, seg)
    here = np.clip(np.searchsorted(np.asarray(kw), width, side="right") - 1, 0, len(kw) - 2)
    slope = segment_slope(kw, ka, here)
    slope = np.where(slope > 0, slope, rising)
    with np.errstate(divide="ignore", invalid="ignore"):
        sd = cal.angle_fit_sd_rad(width) / slope
    sd = np.where(slope > 0, sd, np.inf)
    sd[rigid] = 0.0
    return width, sd


def _reach(cal: Calibration) -> str:
    (wlo, whi), (alo, ahi) = cal.range_width_mm, cal.range_angle_rad
    return f"{math.degrees(alo):.2f}-{math.degrees(ahi):.2f} degrees with widths {wlo:g}-{whi:g} mm"
