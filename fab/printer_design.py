"""What a design made for a printer needs to know of it, and the record that ties a bundle to that printer.

``fab design --printer P.yaml [--calibration C.yaml]`` designs for the folds the printer can make
(design.printable): :func:`printer_folds` turns the printer profile and the calibration's reachable set
(calibration.Calibration.reachable_set at the profile's pixel pitch) into a design.printable.PrinterFolds. The
bundle's report.json keeps :func:`printer_identity` under ``printer``; ``fab plan`` refuses a bundle made for
another printer or calibration (:func:`check_made_for`).
"""

from __future__ import annotations

import hashlib
import math
import pathlib

from fab.errors import FabError


def file_sha256(path) -> str:
    """sha256 of a file's bytes (hex)."""
    return hashlib.sha256(pathlib.Path(path).read_bytes()).hexdigest()


def printer_identity(profile_path, profile, cal, unit_mm: float) -> dict:
    """What the bundle records of the printer it was made for: the profile's name and file sha256, the
    calibration's sha256 (calibration.Calibration.sha256) and model, and the size of a model unit."""
    return {"name": profile.raw.get("name", ""), "profile_sha256": file_sha256(profile_path),
            "calibration_sha256": cal.sha256, "calibration_model": str(getattr(cal.model, "value", cal.model)),
            "model_unit_mm": unit_mm}


def printer_folds(profile, cal, identity: dict):
    """The design.printable.PrinterFolds of ``profile`` (fab.printer_profile.PrinterProfile) with calibration
    ``cal``: the reachable folds at the profile's pixel pitch (the smaller of its two pitches), capped at the
    profile's ``masks.max_fold_deg``, its usable build area and panel margin."""
    from design.printable import PrinterFolds

    pitch = min(profile.pitch_x_mm, profile.pitch_y_mm)
    reach = cal.reachable_set(pitch)
    top = min(reach.alpha_max_rad, math.radians(profile.masks["max_fold_deg"]))
    keep = reach.quantized_angles_rad <= top + 1e-12
    if reach.alpha_min_rad >= top:
        raise FabError(f"the calibration's smallest fold ({math.degrees(reach.alpha_min_rad):.1f} deg) is not below "
                       f"the printer's masks.max_fold_deg ({profile.masks['max_fold_deg']:g} deg): nothing to design")
    return PrinterFolds(rigid_below_rad=reach.rigid_below_rad, alpha_min_rad=reach.alpha_min_rad,
                        alpha_max_rad=float(top), quantized_angles_rad=reach.quantized_angles_rad[keep],
                        quantized_widths_mm=reach.width_mm[keep], build_area_mm=profile.usable_area_mm(),
                        panel_margin_mm=profile.masks["min_panel_inradius_mm"], identity=dict(identity))


def check_made_for(bundle_report: dict, profile_path, cal, bundle_dir, force: bool) -> None:
    """Refuse (FabError) a bundle designed for another printer profile or calibration than the plan's, unless
    ``force``. A bundle made without ``--printer`` (a geometric design) is not refused: it says so itself.
    """
    made = bundle_report.get("printer")
    if not made or force:
        return
    why = []
    if made.get("profile_sha256") != file_sha256(profile_path):
        why.append(f"printer profile {made.get('name')!r} (sha256 {str(made.get('profile_sha256'))[:12]}), not "
                   f"{pathlib.Path(profile_path).name} ({file_sha256(profile_path)[:12]})")
    if made.get("calibration_sha256") != cal.sha256:
        why.append(f"calibration {str(made.get('calibration_sha256'))[:12]}, not {cal.sha256[:12]}")
    if why:
        raise FabError(f"{bundle_dir}: designed for {' and '.join(why)}; design it again for this printer "
                       f"(fab design --printer) or pass --force to plan it anyway")
