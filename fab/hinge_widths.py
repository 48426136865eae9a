"""Hinge widths from the calibration, quantized to whole projector pixels across each hinge.

Written against the calibration package's API (``width_for_angle`` / ``widths_for_angles`` with a policy,
``angle_rad``, ``rigid_below_rad``). The calibration works on the magnitude of the fold; the sign (valley or
mountain) only decides which side gets the constraining strip.

Statuses: ``rigid`` (|angle| below the calibration's rigid threshold: no gap), ``ok``, ``snapped``, ``clamped``
(outside the calibrated range, handled by the policy). With policy ``error`` any unreachable angle is a
:class:`FabError` listing every such hinge.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fab.errors import FabError

POLICIES = ("error", "snap", "rigid", "clamp")


@dataclass(frozen=True)
class HingeWidths:
    """Per-hinge widths (all arrays (k,)).

    width_mm: the calibration's width for the design angle (0 for rigid); realized_width_mm: quantized to an
    integer number ``n_px`` of pixels along the hinge normal; realized_angle_rad: the signed angle that width gives
    (0 for rigid); status: rigid/ok/snapped/clamped.
    """

    angle_rad: np.ndarray
    width_mm: np.ndarray
    realized_width_mm: np.ndarray
    realized_angle_rad: np.ndarray
    n_px: np.ndarray
    status: np.ndarray
    made_rigid: np.ndarray  # (k,) bool: outside the calibrated range and made rigid by policy "rigid"

    @property
    def unreachable(self) -> np.ndarray:
        """Hinges the calibration could not give their design angle (snapped, clamped or made rigid)."""
        return np.isin(self.status, ("snapped", "clamped")) | self.made_rigid


def _field(results, name, n):
    """One field of the calibration's vectorized result, whether it is a list of results or arrays."""
    if hasattr(results, name):
        v = getattr(results, name)
        return np.broadcast_to(np.asarray(v), (n,)).copy()
    return np.array([getattr(r, name) for r in results])


def _angle_of_width(cal, w: np.ndarray) -> np.ndarray:
    try:
        return np.asarray(cal.angle_rad(w), float).reshape(w.shape)
    except (TypeError, ValueError):
        return np.array([float(cal.angle_rad(float(x))) for x in w])


def hinge_widths(cal, angle_rad: np.ndarray, pitch_along_mm: np.ndarray, policy: str = "error",
                 hinge_ids=None) -> HingeWidths:
    """Widths for signed hinge angles, quantized to pixels.

    Parameters
    ----------
    cal : a ``calibration.Calibration``.
    angle_rad : (k,) signed design angles.
    pitch_along_mm : (k,) millimetres per pixel across each hinge (along its normal in the build plane).
    policy : error | snap | rigid | clamp, for angles the calibration cannot reach.
    hinge_ids : (k,) ids used in messages (default 0..k-1).

    Raises
    ------
    FabError
        With policy ``error``, when any non-rigid angle is outside the calibrated range (all are listed).
    """
    if policy not in POLICIES:
        raise FabError(f"unknown policy {policy!r}; use one of {', '.join(POLICIES)}")
    angle_rad = np.asarray(angle_rad, float)
    k = len(angle_rad)
    ids = np.arange(k) if hinge_ids is None else np.asarray(hinge_ids)
    mag = np.abs(angle_rad)
    sign = np.where(angle_rad < 0, -1.0, 1.0)
    if k == 0:
        z = np.zeros(0)
        return HingeWidths(z, z, z, z, z.astype(int), z.astype(str), z.astype(bool))
    probe = cal.widths_for_angles(mag, policy="clamp")
    probe_status = _field(probe, "status", k).astype(str)
    below, above = probe_status == "snapped", probe_status == "clamped"
    refused = (below | above) if policy == "error" else above if policy in ("snap", "rigid") else np.zeros(k, bool)
    if np.any(refused):
        bad_ids, bad_ang = ids[refused], angle_rad[refused]
        lst = ", ".join(f"hinge {int(i)} ({np.degrees(a):.1f} deg)" for i, a in zip(bad_ids[:12], bad_ang[:12]))
        if len(bad_ids) > 12:
            lst += (f" and {len(bad_ids) - 12} more (|angle| {np.degrees(np.abs(bad_ang)).min():.1f}-"
                    f"{np.degrees(np.abs(bad_ang)).max():.1f} deg)")
        reach = getattr(cal, "range_angle_rad", None)
        rng = (f"; reachable {np.degrees(reach[0]):.1f}-{np.degrees(reach[1]):.1f} deg" if reach else "")
        lo = float(getattr(cal, "rigid_below_rad", 0.0))
        hint = "--policy clamp" if policy != "error" else "--policy snap|rigid (below) or clamp (below and above)"
        raise FabError(f"{int(refused.sum())} hinge angle(s) outside the calibrated range under policy {policy!r}: "
                       f"{lst}{rng}; rigid below {np.degrees(lo):.1f} deg; pass {hint} to accept them")
    bad = below | above
    res = probe if policy == "clamp" else cal.widths_for_angles(mag, policy=policy)
    status = _field(res, "status", k).astype(str)
    width = np.nan_to_num(_field(res, "width_mm", k).astype(float))
    rigid = (status == "rigid") | ~(width > 0)
    width = np.where(rigid, 0.0, width)
    p = np.asarray(pitch_along_mm, float)
    n_px = np.where(rigid, 0, np.maximum(1, np.round(width / p))).astype(int)
    realized_w = n_px * p
    realized = np.zeros(k)
    if np.any(~rigid):
        realized[~rigid] = _angle_of_width(cal, realized_w[~rigid])
    status = np.where(rigid, "rigid", status)
    return HingeWidths(angle_rad=angle_rad, width_mm=width, realized_width_mm=realized_w,
                       realized_angle_rad=sign * realized, n_px=n_px, status=status,
                       made_rigid=bad & (status == "rigid"))
