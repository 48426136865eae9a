"""The printability verdict of a plan, its limit (``--max-predicted-error``) and the figures ``--json`` prints.

The rule (docs/fabrication.md, "The verdict"): a plan **prints as designed** when every hinge gets a width the
calibration gives its design angle (no hinge made rigid, snapped or clamped by ``--policy``), no panel vanishes
under its hinges, and the predicted as-printed shape is within :data:`AS_DESIGNED_REL` of its diagonal of the
design's folded shape (quantization to whole pixels moves it a little). Otherwise the verdict says what changed,
in shares of the hinges, and how far the part will be off the design (Hausdorff max of the predicted shape to
folded.obj, as a share of folded.obj's bounding-box diagonal and in mm).
"""

from __future__ import annotations

import argparse
import pathlib
from dataclasses import dataclass

import numpy as np

# the predicted part within 1 % of its diagonal of the design counts as "as designed" (fab design's default
# cut tolerance is the same 1 %)
AS_DESIGNED_REL = 0.01


@dataclass(frozen=True)
class ErrorLimit:
    """``--max-predicted-error``: a length in mm or a share of the design's diagonal (exactly one is set)."""

    text: str
    mm: float | None = None
    rel: float | None = None

    def limit_mm(self, diagonal_mm: float) -> float:
        return self.mm if self.mm is not None else self.rel * diagonal_mm


def parse_error_limit(text: str) -> ErrorLimit:
    """``'0.5'`` (mm) or ``'1.5%'`` (of the diagonal), for argparse's ``type=``.

    Raises
    ------
    argparse.ArgumentTypeError
        Unless ``text`` is a positive number, optionally followed by ``%``.
    """
    s = str(text).strip()
    try:
        v = float(s[:-1]) / 100.0 if s.endswith("%") else float(s)
    except ValueError:
        v = float("nan")
    if not (v > 0 and np.isfinite(v)):
        raise argparse.ArgumentTypeError(f"must be a length in mm like 0.5 or a percentage of the diagonal like "
                                         f"1.5%, got {text!r}")
    return ErrorLimit(text=s, rel=v) if s.endswith("%") else ErrorLimit(text=s, mm=v)


@dataclass(frozen=True)
class Verdict:
    """What the plan will print: ``as_designed`` and the one line that says so (or what changed)."""

    as_designed: bool
    text: str
    error_mm: float
    error_rel: float
    diagonal_mm: float
    changes: str = ""  # what --policy and the panels changed ("57 % of hinges rigid (32 of 56)"), "" for nothing

    def as_dict(self) -> dict:
        return {"as_designed": self.as_designed, "text": self.text, "error_mm": self.error_mm,
                "error_rel": self.error_rel, "diagonal_mm": self.diagonal_mm}


def _pct(x: float) -> str:
    """A share as a percentage, two significant figures below 10 %: ``86 %``, ``5.0 %``, ``0.21 %``."""
    p = 100 * x
    return f"{p:.0f} %" if p >= 9.95 else f"{p:.1f} %" if p >= 0.995 else f"{p:.2f} %"


def changed_hinges(report: dict) -> dict:
    """Hinges whose printed angle is not the calibration's for their design angle, by what ``--policy`` did."""
    h = report["hinges"]
    made_rigid = sum(1 for u in h.get("unreachable", []) if u.get("status") == "rigid")
    return {"rigid": made_rigid, "snapped": int(h.get("snapped", 0)), "clamped": int(h.get("clamped", 0))}


def verdict(report: dict) -> Verdict:
    """The verdict of a plan's report (``fab.plan.make_plan``'s ``report``): see the module doc for the rule."""
    h, p = report["hinges"], report["predicted"]
    n = int(h["count"])
    err_mm, err_rel = float(p["hausdorff_max_mm"]), float(p["hausdorff_max_rel"])
    diag = float(p["diagonal_mm"]) if "diagonal_mm" in p else err_mm / err_rel if err_rel > 0 else 0.0
    changed = changed_hinges(report)
    vanished = int(report.get("panels_vanished", 0))
    off = f"{_pct(err_rel)} of its diagonal ({err_mm:.3g} mm)"
    if not any(changed.values()) and not vanished and err_rel <= AS_DESIGNED_REL:
        text = f"prints as designed: every hinge within the calibration, the part within {off} of the design"
        return Verdict(True, text, err_mm, err_rel, diag)
    what = {"rigid": "rigid", "snapped": "snapped up to the smallest calibrated width",
            "clamped": "clamped to the largest calibrated width"}
    parts = [f"{_pct(k / n)} of hinges {what[s]} ({k} of {n})" for s, k in changed.items() if k]
    if vanished:
        parts.append(f"{vanished} panel(s) vanish under their hinges")
    head = ", ".join(parts) if parts else "every hinge within the calibration"
    text = f"prints {head}: the part will be {off} off the design"
    return Verdict(False, text, err_mm, err_rel, diag, ", ".join(parts))


def check_limit(v: Verdict, limit: ErrorLimit | None) -> str | None:
    """The error line when the predicted error is past ``limit``, or None within it."""
    if limit is None:
        return None
    lim_mm = limit.limit_mm(v.diagonal_mm)
    if v.error_mm <= lim_mm:
        return None
    shown = f"{limit.text} ({lim_mm:.3g} mm)" if limit.rel is not None else f"{limit.text} mm"
    why = f" ({v.changes})" if v.changes else ""
    return (f"the predicted part is {v.error_mm:.3g} mm ({_pct(v.error_rel)} of its diagonal) off the design{why}, "
            f"past --max-predicted-error {shown}")


def distance_to_input(bundle, predicted_mm: np.ndarray) -> dict | None:
    """Hausdorff distance of the predicted shape (n, 3) mm, on the bundle's faces, to the bundle's input.obj.

    Returns None when the bundle has no input.obj. ``hausdorff_max_rel`` is relative to input.obj's bounding-box
    diagonal; ``simplified_from_faces`` says when input.obj is a simplification of the mesh given to ``fab design``
    (``--max-faces``), the mesh these figures then stand for.
    """
    from design.hausdorff import grid_hausdorff
    from fab.bundle_io import obj_arrays

    path = pathlib.Path(bundle.path) / "input.obj"
    if not path.is_file():
        return None
    V, F = obj_arrays(path)
    if not len(F):
        return None
    h = grid_hausdorff(predicted_mm, bundle.faces, V * bundle.model_unit_mm, F)
    simp = (bundle.report.get("input") or {}).get("simplified") or {}
    return {"mesh": "input.obj", "simplified_from_faces": simp.get("from_faces"),
            "hausdorff_max_mm": h.max, "hausdorff_mean_mm": h.mean,
            "hausdorff_max_rel": h.max / h.diagonal if h.diagonal else 0.0, "diagonal_mm": h.diagonal,
            "sampling_resolution_mm": h.resolution}


def plan_summary(report: dict, job_dir=None) -> dict:
    """The decisive figures of a plan (``fab plan --json``; ``fab print --json`` under ``"plan"``).

    Keys: ``job_dir``, ``name``, ``layers``, ``policy``, ``hinges`` (``count``, ``ok``, ``rigid``, ``snapped``,
    ``clamped``, ``made_rigid``, ``unreachable``, ``valley``, ``mountain``), ``panels_vanished``, ``predicted``
    (``to_design`` and ``to_input``: ``hausdorff_max_mm``, ``hausdorff_mean_mm``, ``hausdorff_max_rel``,
    ``diagonal_mm``; ``to_input`` is null without input.obj), ``gap_error_px_max`` (null when no hinge could be
    measured) and ``gap_hinges_measured``, ``verdict`` (``as_designed``, ``text``, ``error_mm``, ``error_rel``,
    ``diagonal_mm``), ``max_predicted_error`` (null, or ``limit``, ``limit_mm``, ``passed``), ``warnings``.
    """
    h, p, g = report["hinges"], report["predicted"], report.get("gap_measurement") or {}
    v = report.get("verdict") or verdict(report).as_dict()
    to_design = {"hausdorff_max_mm": p["hausdorff_max_mm"], "hausdorff_mean_mm": p["hausdorff_mean_mm"],
                 "hausdorff_max_rel": p["hausdorff_max_rel"], "diagonal_mm": v["diagonal_mm"]}
    ti = p.get("to_input")
    to_input = None if not ti else {k: ti[k] for k in ("hausdorff_max_mm", "hausdorff_mean_mm",
                                                       "hausdorff_max_rel", "diagonal_mm", "mesh",
                                                       "simplified_from_faces")}
    return {
        "job_dir": None if job_dir is None else str(job_dir),
        "name": report.get("name"),
        "layers": report.get("layers"),
        "policy": report.get("policy"),
        "hinges": {"count": h["count"], "ok": h["ok"], "rigid": h["rigid"], "snapped": h["snapped"],
                   "clamped": h["clamped"], "made_rigid": changed_hinges(report)["rigid"],
                   "unreachable": len(h.get("unreachable", [])), "valley": h["valley"], "mountain": h["mountain"]},
        "panels_vanished": int(report.get("panels_vanished", 0)),
        "predicted": {"to_design": to_design, "to_input": to_input},
        "gap_error_px_max": g.get("error_px_max_abs"),
        "gap_hinges_measured": int(g.get("hinges_measured", 0)),
        "verdict": {k: v[k] for k in ("as_designed", "text", "error_mm", "error_rel", "diagonal_mm")},
        "max_predicted_error": report.get("max_predicted_error"),
        "warnings": list(report.get("warnings", [])) + list((report.get("sl1") or {}).get("warnings", [])),
    }
