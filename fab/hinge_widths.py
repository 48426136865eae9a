"""Hinge widths from the calibration, quantized to whole projector pixels across each hinge.

Written on the calibration package's API: which angles a policy refuses (``Calibration.refused``), the widths
(``Calibration.widths_for_angles``, a ``WidthResults``) and the angle a whole-pixel width folds to
(``Calibration.angle_rad``). The calibration works on the magnitude of the fold; the sign (valley or mountain)
only decides which side gets the constraining strip.

Statuses: ``rigid`` (|angle| below the calibration's rigid threshold: no gap), ``ok``, ``snapped``, ``clamped``
(outside the calibrated range, handled by the policy). With policy ``error`` any unreachable angle is a
:class:`FabError` listing every such hinge.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from calibration import POLICIES, Calibration
from fab.errors import FabError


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


def hinge_widths(cal: Calibration, angle_rad: np.ndarray, pitch_along_mm: np.ndarray, policy: str = "error",
                 hinge_ids=None) -> HingeWidths:
    """Widths for signed hinge angles, quantized to pixels.

    Parameters
    ----------
    cal : calibration.Calibration
    angle_rad : (k,) signed design angles.
    pitch_along_mm : (k,) millimetres per pixel across each hinge (along its normal in the build plane).
    policy : one of calibration.POLICIES (error, snap, rigid, clamp), for angles the calibration cannot reach.
    hinge_ids : (k,) ids used in messages (default 0..k-1).

    Raises
    ------
    FabError
        For an unknown policy, and when ``policy`` refuses an angle (:meth:`Calibration.refused`; all such hinges
        are listed).
    """
    if policy not in POLICIES:
        raise FabError(f"unknown policy {policy!r}; use one of {', '.join(POLICIES)}")
    angle_rad = np.asarray(angle_rad, float)
    k = len(angle_rad)
    if k == 0:
        z = np.zeros(0)
        return HingeWidths(z, z, z, z, z.astype(int), z.astype(str), z.astype(bool))
    refused = cal.refused(angle_rad, policy)
    if np.any(refused):
        raise FabError(_refusal(cal, policy, np.arange(k) if hinge_ids is None else np.asarray(hinge_ids),
                                angle_rad, refused))
    res = cal.widths_for_angles(np.abs(angle_rad), policy=policy)
    width = np.nan_to_num(res.width_mm.astype(float))
    rigid = (res.status == "rigid") | ~(width > 0)
    width = np.where(rigid, 0.0, width)
    p = np.asarray(pitch_along_mm, float)
    n_px = np.where(rigid, 0, np.maximum(1, np.round(width / p))).astype(int)
    realized_w = n_px * p
    realized = np.zeros(k)
    if np.any(~rigid):
        realized[~rigid] = cal.angle_rad(realized_w[~rigid])
    status = np.where(rigid, "rigid", res.status.astype(str))
    outside = cal.refused(angle_rad, "error")  # outside the calibrated range, whatever the policy did
    return HingeWidths(angle_rad=angle_rad, width_mm=width, realized_width_mm=realized_w,
                       realized_angle_rad=np.where(angle_rad < 0, -1.0, 1.0) * realized, n_px=n_px, status=status,
                       made_rigid=outside & (status == "rigid"))


def _refusal(cal: Calibration, policy: str, ids: np.ndarray, angle_rad: np.ndarray, refused: np.ndarray) -> str:
    """The one line that lists the hinges ``policy`` refuses (the first twelve, then their range)."""
    bad_ids, bad_ang = ids[refused], angle_rad[refused]
    lst = ", ".join(f"hinge {int(i)} ({np.degrees(a):.1f} deg)" for i, a in zip(bad_ids[:12], bad_ang[:12]))
    if len(bad_ids) > 12:
        lst += (f" and {len(bad_ids) - 12} more (|angle| {np.degrees(np.abs(bad_ang)).min():.1f}-"
                f"{np.degrees(np.abs(bad_ang)).max():.1f} deg)")
    lo, hi = cal.range_angle_rad
    hint = "--policy clamp" if policy != "error" else "--policy snap|rigid (below) or clamp (below and above)"
    return (f"{int(refused.sum())} hinge angle(s) outside the calibrated range under policy {policy!r}: {lst}; "
            f"reachable {np.degrees(lo):.1f}-{np.degrees(hi):.1f} deg; rigid below "
            f"{np.degrees(cal.rigid_below_rad):.1f} deg; pass {hint} to accept them")


def load_calibration(path, profile) -> Calibration:
    """The calibration from ``path``, or the paper's default fit for the profile's film and body thicknesses.

    Raises
    ------
    CalibrationError
        If the file is missing or not a valid calibration.
    """
    if path:
        return Calibration.load(path)
    # the paper's a and b with this printer's film (h) and body layer (d) thicknesses
    h_mm = profile.film_thickness_um / 1000
    d_mm = profile.layer("body_front").thickness_um / 1000
    return Calibration.paper_default().replace(h_mm=h_mm, d_mm=d_mm)
