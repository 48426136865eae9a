"""Write a plan as a job directory: masks, job.yaml (docs/job-format.md), cut files, predicted.obj, .sl1 per
side, contact sheet, report.json.

Layer stack and Z (integer micrometres, Z = distance of the build plate from the vat floor):

- front: the film lies on the plate, front side down; its front surface is at ``film``. Body front slices at
  ``film + k * slice`` (the last one capped at the layer's thickness), then constraining front on top.
- back: after the flip the film rests on the printed front layers, so its back surface is at
  ``film + body_front + constraining_front``; body back, then constraining back, from there.

The first slice of each layer takes ``exposure_first_s`` (bonding to the film or to the body). Layers of one kind
and side share one mask file.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import pathlib

import cv2
import numpy as np
import yaml

from drivers.job import z_problems
from fab import __version__
from design.obj import write_obj
from fab.contact_sheet import contact_sheet, cut_preview
from fab.cutfile import cut_loops, write_dxf, write_svg
from fab.errors import FabError
from fab.masks import mirror
from fab.sl1 import write_sl1

MASK_FILES = {"body_front": "masks/body_front.png", "constraining_front": "masks/constraining_front.png",
              "body_back": "masks/body_back.png", "constraining_back": "masks/constraining_back.png"}


def layer_table(profile) -> list[dict]:
    """The print order with Z, exposures and operator steps (no mask hashes yet); ``slice_um`` is internal."""
    film = profile.film_thickness_um
    axis = "left-right (about its vertical axis)" if profile.raw["flip_axis"] == "vertical" else \
        "top-bottom (about its horizontal axis)"
    steps = {"body_front": "Place the film on the build plate, front side down, its cut outline (cut.svg, OUTLINE) "
                           "on the plate's marks.",
             "body_back": f"Remove the plate, turn the film over {axis}, back side down, its outline on the same "
                          "marks (the outline is centred on the flip axis): the back fiducials must cure on top of "
                          "the front ones."}
    base = {"front": film, "back": film + profile.layer("body_front").thickness_um
            + profile.layer("constraining_front").thickness_um}
    done = {"front": 0, "back": 0}
    out = []
    for spec in profile.layers:
        side = spec.side
        for k in range(spec.n_slices):
            z = base[side] + done[side] + min((k + 1) * spec.slice_um, spec.thickness_um)
            out.append({"index": len(out), "name": f"{spec.name}_{k:03d}", "side": side, "kind": spec.kind,
                        "z_um": int(z), "exposure_s": float(spec.exposure_first_s if k == 0 else spec.exposure_s),
                        "mask": MASK_FILES[spec.name],
                        "home_before": k == 0 and spec.kind == "body",
                        "operator_step": steps.get(spec.name) if k == 0 else None,
                        "slice_um": min((k + 1) * spec.slice_um, spec.thickness_um) - min(k * spec.slice_um,
                                                                                           spec.thickness_um)})
        done[side] += spec.thickness_um
    zs = profile.raw["z_stage"]
    problems = z_problems([(f"layer {lay['name']}", lay["z_um"]) for lay in out], zs["min_um"], zs["max_um"])
    if problems:
        at, problem = problems[0]
        raise FabError(f"{profile.source}: {at}: Z {problem} (z_stage in the printer profile)")
    return out


def _sha256(path) -> str:
    return hashlib.sha256(pathlib.Path(path).read_bytes()).hexdigest()


def _r(x, nd=6):
    return float(round(float(x), nd))


def job_document(plan, layers, name: str, now) -> dict:
    """The job.yaml mapping, keys in docs/job-format.md's order."""
    pr = plan.profile.raw
    w = plan.widths
    hv = plan.bundle.hinge_v
    hinges = []
    for i in range(len(w.angle_rad)):
        a = w.angle_rad[i]
        hinges.append({"id": i, "v0": int(hv[i, 0]), "v1": int(hv[i, 1]), "angle_rad": _r(a),
                       "width_mm": _r(w.width_mm[i]), "realized_width_mm": _r(w.realized_width_mm[i]),
                       "realized_angle_rad": _r(w.realized_angle_rad[i]),
                       "fold": "valley" if a > 0 else "mountain" if a < 0 else "flat"})
    return {
        "schema_version": 1,
        "name": name,
        "created_utc": now.strftime("%Y-%m-%dT%H:%M:%SZ"),
        "software_version": __version__,
        "projector": {"width_px": plan.profile.width_px, "height_px": plan.profile.height_px,
                      "pitch_x_um": float(pr["projector"]["pitch_x_um"]),
                      "pitch_y_um": float(pr["projector"]["pitch_y_um"]),
                      "mirror_x": bool(pr["projector"]["mirror_x"]), "mirror_y": bool(pr["projector"]["mirror_y"])},
        "z_stage": dict(pr["z_stage"]),
        "light": dict(pr["light"]),
        "serial": dict(pr["serial"]),
        "limits": dict(pr["limits"]),
        "layers": [{k: v for k, v in lay.items() if k != "slice_um"} for lay in layers],
        "hinges": hinges,
    }


def _num(x) -> str:
    """A float YAML 1.1 reads back as a float (never ``1e-06``, which PyYAML takes for a string)."""
    t = f"{float(x):.6f}".rstrip("0")
    return t + "0" if t.endswith(".") else t


def dump_job(doc: dict) -> str:
    """job.yaml text: block style, the hinge table one flow mapping per line (as in docs/job-format.md).

    The hinge table of a large design has tens of thousands of rows; written by hand it takes milliseconds and
    about half the bytes of block style.
    """
    Dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
    head = {k: v for k, v in doc.items() if k != "hinges"}
    text = yaml.dump(head, Dumper=Dumper, sort_keys=False, width=120, allow_unicode=True)
    rows = [f"- {{id: {h['id']}, v0: {h['v0']}, v1: {h['v1']}, angle_rad: {_num(h['angle_rad'])}, "
            f"width_mm: {_num(h['width_mm'])}, realized_width_mm: {_num(h['realized_width_mm'])}, "
            f"realized_angle_rad: {_num(h['realized_angle_rad'])}, fold: {h['fold']}}}" for h in doc["hinges"]]
    return text + ("hinges:\n" + "\n".join(rows) + "\n" if rows else "hinges: []\n")


def is_job_dir(path) -> bool:
    """Whether ``path`` is a folder written by :func:`write_job`: job.yaml, and only the files its report.json
    lists (so a folder holding anything else is never replaced)."""
    from design.atomic import is_output_folder

    def lists_every_entry(names: set, report) -> bool:
        files = report.get("files") if isinstance(report, dict) else None
        return isinstance(files, list) and "job.yaml" in names and names <= {str(f).split("/")[0] for f in files}

    return is_output_folder(path, "report.json", lists_every_entry)


def write_job(plan, out_dir, name: str | None = None, now=None, progress=None) -> dict:
    """Write every job file into ``out_dir`` (an existing, empty directory). Returns the final report dict."""
    progress = progress or (lambda *a, **k: None)
    now = now or _dt.datetime.now(_dt.timezone.utc)
    out = pathlib.Path(out_dir)
    name = name or plan.bundle.path.name
    prof = plan.profile
    (out / "masks").mkdir()
    progress("writing masks")
    for key, rel in MASK_FILES.items():
        if not cv2.imwrite(str(out / rel), plan.masks[key], [cv2.IMWRITE_PNG_COMPRESSION, 3]):
            raise FabError(f"cannot write {out / rel}")
    layers = layer_table(prof)
    sha = {rel: _sha256(out / rel) for rel in MASK_FILES.values()}
    for lay in layers:
        lay["mask_sha256"] = sha[lay["mask"]]
    # keep docs/job-format.md's key order
    order = ["index", "name", "side", "kind", "z_um", "exposure_s", "mask", "mask_sha256", "home_before",
             "operator_step", "slice_um"]
    layers = [{k: lay[k] for k in order} for lay in layers]
    doc = job_document(plan, layers, name, now)
    (out / "job.yaml").write_text(dump_job(doc))

    progress("cut file")
    F = plan.bundle.faces
    loops = [plan.Q[L] for L in cut_loops(F, plan.topo)]
    lo, hi = plan.film_box_mm
    outline = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
    pitch = (prof.pitch_x_mm, prof.pitch_y_mm)
    size = (prof.width_px * pitch[0], prof.height_px * pitch[1])
    g = plan.geometry
    write_svg(out / "cut.svg", loops, outline, g.fiducials, g.fiducial_radius_mm, size)
    write_dxf(out / "cut.dxf", loops, outline, g.fiducials, g.fiducial_radius_mm, size)

    progress("predicted shape")
    write_obj(out / "predicted.obj", plan.predicted, F, digits=9)

    progress("sl1")
    images = {MASK_FILES[k]: plan.masks[k] for k in MASK_FILES}
    sl1_warn = []
    for side in ("front", "back"):
        side_layers = [lay for lay in layers if lay["side"] == side]
        sl1_warn += write_sl1(out / f"{side}.sl1", f"{name}_{side}", side_layers, images, prof, now)

    progress("contact sheet")
    sc = np.array([1 / pitch[0], 1 / pitch[1]])
    cut_img = cut_preview([L * sc for L in loops], outline * sc, g.fiducials * sc, g.fiducial_radius_mm * sc[0],
                          (prof.height_px, prof.width_px))
    centre = plan.Q[plan.bundle.faces[len(F) // 2]].mean(0) * sc
    sheet = contact_sheet(plan.masks, cut_img, centre)
    cv2.imwrite(str(out / "contact_sheet.png"), sheet)

    report = dict(plan.report)
    report.update({"name": name, "software_version": __version__, "created_utc": doc["created_utc"],
                   "bundle": str(plan.bundle.path), "printer_profile": prof.source,
                   "masks": {k: {"file": MASK_FILES[k], "sha256": sha[MASK_FILES[k]],
                                 "cured_area_mm2": float(plan.masks[k].sum(dtype=np.float64)) / 255 * pitch[0] * pitch[1]}
                             for k in MASK_FILES},
                   "layers": len(layers), "sl1": {"files": ["front.sl1", "back.sl1"], "warnings": sl1_warn},
                   "files": ["job.yaml", "cut.svg", "cut.dxf", "predicted.obj", "front.sl1", "back.sl1",
                             "contact_sheet.png", "report.json"] + list(MASK_FILES.values())})
    (out / "report.json").write_text(json.dumps(report, indent=1))
    return report


def back_of(plan, P):
    """Build-plane points of the front side where they land on the back-side masks (the flip)."""
    pr = plan.profile
    return mirror(P, pr.raw["flip_axis"], (pr.width_px * pr.pitch_x_mm, pr.height_px * pr.pitch_y_mm))


def job_name(design_dir, name=None) -> str:
    """The job's name: ``name``, or the design directory's; it names the .sl1 files (:mod:`fab.sl1`).

    Raises
    ------
    FabError
        If the name cannot name the .sl1 archives' files.
    """
    from fab.sl1 import job_name_problem

    chosen = name if name is not None else pathlib.Path(design_dir).resolve().name
    problem = job_name_problem(chosen)
    if problem and name is not None:
        raise FabError(f"--name {chosen!r}: {problem}; the name becomes the .sl1 archives' jobDir and layer file "
                       f"names")
    if problem:
        raise FabError(f"the design directory's name {chosen!r} cannot name the job: {problem}; pass --name NAME")
    return chosen
