"""The angle-width law of a hinge and its inverse: ``alpha = a + b * sqrt(h / d**3) * L``.

The paper (Kwok et al., section 5) fits the bending angle alpha (radians, angle between the two panels' normals,
0 = flat) against the hinge width L, with h the active (film) thickness and d the passive (resin) thickness;
L * sqrt(h/d^3) has no unit, so h, d and L share one unit: mm. The law's intercept (0.46 rad in the paper) means
small folds are out of reach: below a small threshold a hinge is made rigid, and between that threshold and the
smallest calibrated angle the caller must choose (an error by default).
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import logging
import math
import os
import pathlib
from dataclasses import dataclass, field

import numpy as np
import yaml

from calibration.atomic_write import atomic_write
from calibration.errors import CalibrationError
from calibration.keys import check_keys, integer, load_yaml, number, text

log = logging.getLogger(__name__)

SCHEMA_VERSION = 1
KIND = "fab4d-calibration"
MODEL = "alpha_rad = a_rad + b * sqrt(h_mm / d_mm**3) * width_mm"
POLICIES = ("error", "snap", "rigid", "clamp")
STATUSES = ("ok", "rigid", "snapped", "clamped")
_EDGE_TOL_RAD = 1e-9  # so that width_for_angle(angle_rad(range edge)) is not refused by a rounding error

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
    """

    a_rad: float
    b: float
    h_mm: float
    d_mm: float
    range_width_mm: tuple[float, float]
    covariance: tuple[tuple[float, float], tuple[float, float]] = ((0.0, 0.0), (0.0, 0.0))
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
        number(self.h_mm, f"{w}: h_mm", lo=0, lo_open=True, what="a thickness in mm")
        number(self.d_mm, f"{w}: d_mm", lo=0, lo_open=True, what="a thickness in mm")
        number(self.a_rad, f"{w}: a_rad", lo=-math.pi, hi=math.pi)
        number(self.b, f"{w}: b", lo=0, lo_open=True, what="a positive slope")
        lo, hi = self.range_width_mm
        number(lo, f"{w}: range_width_mm[0]", lo=0, what="a width in mm")
        number(hi, f"{w}: range_width_mm[1]", lo=lo, lo_open=True, what="a width in mm greater than the low end")
        number(self.rigid_below_rad, f"{w}: rigid_below_rad", what="an angle in radians")
        if not 0 <= self.rigid_below_rad <= self.range_angle_rad[0]:
            raise CalibrationError(f"{w}: rigid_below_deg {math.degrees(self.rigid_below_rad):.2f}: expected between 0 "
                                   f"and the smallest calibrated angle, {math.degrees(self.range_angle_rad[0]):.2f}")
        c = np.asarray(self.covariance, dtype=float)
        if c.shape != (2, 2) or not np.all(np.isfinite(c)) or abs(c[0, 1] - c[1, 0]) > 1e-12 * (1 + abs(c).max()):
            raise CalibrationError(f"{w}: covariance must be a symmetric 2x2 matrix of (a_rad, b), found {c.tolist()}")
        if np.linalg.eigvalsh(c).min() < -1e-12 * (1 + abs(c).max()):
            raise CalibrationError(f"{w}: covariance is not positive semi-definite: {c.tolist()}")
        number(self.sigma_within_rad, f"{w}: sigma_within_rad", lo=0)
        number(self.sigma_between_rad, f"{w}: sigma_between_rad", lo=0)
        if self.range_angle_rad[1] > math.pi + 1e-9:
            raise CalibrationError(f"{w}: range_width_mm {lo:g}-{hi:g} mm folds past 180 degrees "
                                   f"({math.degrees(self.range_angle_rad[1]):.1f}); lower the high end")
        object.__setattr__(self, "range_width_mm", (float(lo), float(hi)))
        object.__setattr__(self, "covariance", tuple(tuple(float(x) for x in row) for row in c))
        object.__setattr__(self, "runs", tuple(self.runs))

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
        """d alpha / d L = b * sqrt(h / d^3), radians per mm."""
        return self.b * math.sqrt(self.h_mm / self.d_mm ** 3)

    @property
    def range_angle_rad(self) -> tuple[float, float]:
        """The angles (radians) the calibrated widths fold to: (angle at range_width_mm[0], at [1])."""
        lo, hi = self.range_width_mm
        return (self.a_rad + self.slope_rad_per_mm * lo, self.a_rad + self.slope_rad_per_mm * hi)

    def angle_rad(self, width_mm):
        """The fold angle (radians) of a hinge ``width_mm`` wide: float for a float, array for an array.

        The forward law is evaluated as given, also outside the calibrated range.
        """
        w = np.asarray(width_mm, dtype=float)
        out = self.a_rad + self.slope_rad_per_mm * w
        return float(out) if out.ndim == 0 else out

    def angle_sd_rad(self, width_mm):
        """Predicted standard deviation of the angle one new hinge of ``width_mm`` folds to (radians)."""
        x = self.slope_rad_per_mm / self.b * np.asarray(width_mm, dtype=float)
        c = self.covariance
        var = c[0][0] + 2 * c[0][1] * x + c[1][1] * x * x + self.sigma_within_rad ** 2 + self.sigma_between_rad ** 2
        out = np.sqrt(np.maximum(var, 0.0))
        return float(out) if out.ndim == 0 else out

    # ------------------------------------------------------------------ the inverse
    def width_for_angle(self, angle_rad: float, *, policy: str = "error", pitch_mm: float | None = None) -> WidthResult:
        """The hinge width (mm) that folds to ``|angle_rad|``, with its 95 % interval.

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
        if policy not in POLICIES:
            raise CalibrationError(f"policy: expected one of {', '.join(POLICIES)}, found {policy!r}")
        if pitch_mm is not None:
            number(pitch_mm, "pitch_mm", lo=0, lo_open=True, what="a pixel pitch in mm")
        mag = np.abs(ang)
        bad = ~np.isfinite(mag) | (mag > math.pi + 1e-12)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise _PolicyError(i, f"angle {ang[i]!r} rad is not a fold angle (expected finite, |angle| <= 180 degrees)")
        (wlo, whi), (alo, ahi) = self.range_width_mm, self.range_angle_rad
        k = self.slope_rad_per_mm
        rigid = mag < self.rigid_below_rad
        below = ~rigid & (mag < alo - _EDGE_TOL_RAD)
        above = mag > ahi + _EDGE_TOL_RAD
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
        width = (target - self.a_rad) / k
        width = np.clip(width, wlo, whi)
        width[rigid] = 0.0
        # delta method on L = (alpha - a) / (b s): dL/da = -1/(b s), dL/db = -L/b
        c = self.covariance
        g0, g1 = -1.0 / k, -width / self.b
        sd = np.sqrt(np.maximum(c[0][0] * g0 * g0 + 2 * c[0][1] * g0 * g1 + c[1][1] * g1 * g1, 0.0))
        q = _t975(self.dof)
        lo, hi = np.maximum(width - q * sd, 0.0), width + q * sd
        lo[rigid] = hi[rigid] = 0.0
        angle_sd = np.asarray(self.angle_sd_rad(width), dtype=float).reshape(width.shape)
        angle_sd[rigid] = 0.0
        extra = {}
        if pitch_mm is not None:
            qw = np.round(width / pitch_mm) * pitch_mm
            qw = np.where(rigid, 0.0, np.maximum(qw, pitch_mm))
            realized = np.where(rigid, 0.0, self.a_rad + k * qw)
            err = np.where(rigid, 0.0, realized - (self.a_rad + k * width))
            extra = dict(quantized_width_mm=qw, realized_angle_rad=realized, quantization_error_rad=err)
        return WidthResults(angle_rad=ang.copy(), width_mm=width, width_lo_mm=lo, width_hi_mm=hi, status=status,
                            angle_sd_rad=angle_sd, pitch_mm=None if pitch_mm is None else float(pitch_mm), **extra)

    def _reach(self) -> str:
        (wlo, whi), (alo, ahi) = self.range_width_mm, self.range_angle_rad
        return f"{math.degrees(alo):.2f}-{math.degrees(ahi):.2f} degrees with widths {wlo:g}-{whi:g} mm"

    # ------------------------------------------------------------------ the file
    def to_dict(self) -> dict:
        """The YAML mapping of this calibration (schema_version 1); degrees only where a key says _deg."""
        m = self.materials
        return {
            "schema_version": SCHEMA_VERSION,
            "kind": KIND,
            "label": self.label,
            "source": self.source,
            "model": MODEL,
            "a_rad": self.a_rad,
            "b": self.b,
            "covariance": [list(r) for r in self.covariance],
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
        keys = list(cls.paper_default().to_dict())
        required = ["schema_version", "a_rad", "b", "h_mm", "d_mm", "range_width_mm"]
        d = check_keys(data, where, required, [k for k in keys if k not in required])
        ver = integer(d["schema_version"], f"{where}: schema_version", lo=1)
        if ver != SCHEMA_VERSION:
            raise CalibrationError(f"{where}: schema_version {ver} is not supported (this version reads "
                                   f"{SCHEMA_VERSION}); upgrade fab4d")
        if d.get("kind", KIND) != KIND:
            raise CalibrationError(f"{where}: kind is {d['kind']!r}, expected {KIND!r} (is this a run file?)")
        rw = d["range_width_mm"]
        if not isinstance(rw, list) or len(rw) != 2:
            raise CalibrationError(f"{where}: range_width_mm: expected [low, high] in mm, found {rw!r}")
        cov = d.get("covariance", [[0.0, 0.0], [0.0, 0.0]])
        if not (isinstance(cov, list) and len(cov) == 2 and all(isinstance(r, list) and len(r) == 2 for r in cov)):
            raise CalibrationError(f"{where}: covariance: expected a 2x2 nested list, found {cov!r}")
        cov = tuple(tuple(number(x, f"{where}: covariance") for x in r) for r in cov)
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
                a_rad=number(d["a_rad"], f"{where}: a_rad"),
                b=number(d["b"], f"{where}: b", lo=0, lo_open=True, what="a positive slope"),
                h_mm=number(d["h_mm"], f"{where}: h_mm", lo=0, lo_open=True, what="a thickness in mm"),
                d_mm=number(d["d_mm"], f"{where}: d_mm", lo=0, lo_open=True, what="a thickness in mm"),
                range_width_mm=(number(rw[0], f"{where}: range_width_mm[0]", lo=0, what="a width in mm"),
                                number(rw[1], f"{where}: range_width_mm[1]", lo=0, what="a width in mm")),
                covariance=cov,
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
                raise CalibrationError(f"{where}: range_angle_deg {ra!r} does not match the law at range_width_mm "
                                       f"(expected [{want[0]:.6f}, {want[1]:.6f}]); delete it or fix a_rad/b/range")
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
        header = (f"# fab4d hinge calibration: {MODEL}\n"
                  f"# angles in radians unless a key ends in _deg; lengths in mm\n")
        atomic_write(path, header + yaml.safe_dump(self.to_dict(), sort_keys=False, allow_unicode=True))
        log.info("wrote calibration %s", path)

    def replace(self, **changes) -> "Calibration":
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)


class _PolicyError(Exception):
    def __init__(self, index: int, message: str):
        super().__init__(message)
        self.index, self.message = index, message


def today_utc() -> str:
    return _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
