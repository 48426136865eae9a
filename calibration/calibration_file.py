"""The calibration file (YAML) and a calibration's identity: what :class:`calibration.Calibration` writes, reads
and hashes.

Schema 1 is the linear law (every fab4d reads it); schema 2 adds ``model`` (linear or monotone) and the monotone
law's knots. Every entry is checked when read, with a message naming the file and the key; the identity is the
sha256 of the numbers that change an answer (docs/calibration.md).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import math
import os

import yaml

from calibration.atomic_write import atomic_write
from calibration.config_keys import check_keys, integer, number, text
from calibration.errors import CalibrationError
from calibration.law import D_MEASURES_DEFAULT, H_MEASURES_DEFAULT, Calibration, Materials
from calibration.law_model import LawModel

log = logging.getLogger(__name__)

SCHEMA_VERSION = 1  # what a linear calibration is written as: every fab4d reads it
SCHEMA_VERSION_MODEL = 2  # schema 1 + the key `model` (linear or monotone) and the monotone law's knots
SCHEMAS = (SCHEMA_VERSION, SCHEMA_VERSION_MODEL)
KIND = "fab4d-calibration"
MODEL = "alpha_rad = a_rad + b * sqrt(h_mm / d_mm**3) * width_mm"
FORMULA_MONOTONE = ("alpha_rad = the straight segments through (knots_width_mm, knots_angle_rad), from (0, 0), "
                    "non-decreasing")


def identity(cal: Calibration) -> dict:
    """:meth:`calibration.Calibration.identity`."""
    d = to_dict(cal)
    keys = ["h_mm", "d_mm", "range_width_mm", "rigid_below_deg", "sigma_within_rad", "sigma_between_rad", "dof"]
    keys += (["a_rad", "b", "covariance"] if cal.model is LawModel.LINEAR
             else ["knots_width_mm", "knots_angle_rad", "knots_covariance"])
    return {"kind": KIND, "model": cal.model.value, **{k: _canonical(d[k]) for k in keys}}


def sha256(cal: Calibration) -> str:
    """:attr:`calibration.Calibration.sha256`."""
    text_ = json.dumps(identity(cal), sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text_.encode("utf-8")).hexdigest()


def to_dict(cal: Calibration) -> dict:
    """:meth:`calibration.Calibration.to_dict`."""
    m = cal.materials
    if cal.model is LawModel.LINEAR:
        head = {"schema_version": SCHEMA_VERSION, "kind": KIND, "label": cal.label, "source": cal.source,
                "model": MODEL, "a_rad": cal.a_rad, "b": cal.b,
                "covariance": [list(r) for r in cal.covariance]}
    else:
        head = {"schema_version": SCHEMA_VERSION_MODEL, "kind": KIND, "label": cal.label, "source": cal.source,
                "model": cal.model.value, "formula": FORMULA_MONOTONE,
                "knots_width_mm": list(cal.knots_width_mm), "knots_angle_rad": list(cal.knots_angle_rad),
                "knots_covariance": [list(r) for r in cal.knots_covariance]}
    return {
        **head,
        "sigma_within_rad": cal.sigma_within_rad,
        "sigma_between_rad": cal.sigma_between_rad,
        "dof": cal.dof,
        "r2": cal.r2,
        "n_points": cal.n_points,
        "h_mm": cal.h_mm,
        "h_measures": cal.h_measures,
        "d_mm": cal.d_mm,
        "d_measures": cal.d_measures,
        "range_width_mm": list(cal.range_width_mm),
        "range_angle_deg": [math.degrees(x) for x in cal.range_angle_rad],
        "rigid_below_deg": round(math.degrees(cal.rigid_below_rad), 9),
        "materials": dataclasses.asdict(m),
        "runs": list(cal.runs),
        "date": cal.date,
        "notes": cal.notes,
    }



def from_dict(cls: type[Calibration], data, where: str) -> Calibration:
    """:meth:`calibration.Calibration.from_dict`: ``data`` checked and built into a ``cls``."""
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



def save(cal: Calibration, path: str | os.PathLike) -> None:
    """:meth:`calibration.Calibration.save`."""
    formula = MODEL if cal.model is LawModel.LINEAR else FORMULA_MONOTONE
    header = (f"# fab4d hinge calibration: {formula}\n"
              f"# angles in radians unless a key ends in _deg; lengths in mm\n")
    # a monotone law's knots and their covariance, one row a line (a linear file keeps schema 1's layout)
    flow = None if cal.model is LawModel.MONOTONE else False
    atomic_write(path, header + yaml.safe_dump(to_dict(cal), sort_keys=False, allow_unicode=True,
                                               default_flow_style=flow, width=100000 if flow is None else 80))
    log.info("wrote calibration %s", path)



def _canonical(v):
    """A value of :func:`to_dict` for hashing: floats as floats (-0.0 as 0.0), lists of them."""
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
