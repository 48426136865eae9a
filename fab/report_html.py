"""One self-contained HTML page per design (and job, and print run): pictures inlined, no network, no scripts.

Sections: the input and the folded shape side by side, the error heat map, the pattern (cuts, hinge angles),
the masks, the hinge table, the four-stage figures, the predicted as-printed error, the print run's journal.
Every part that is absent (no job, no run, an older bundle without stages) is said to be absent, not left out.
"""

from __future__ import annotations

import base64
import html
import io
import json
import pathlib
import re

import numpy as np
from PIL import Image, ImageDraw

from design.render import view_basis
from fab.errors import FabError

GREY = 200
# nothing may be fetched: pictures are data: URIs, the style is inline, there are no scripts
CSP = "default-src 'none'; img-src data:; style-src 'unsafe-inline'"


# ---------------------------------------------------------------------------------------------- pictures

def mesh_image(items, size: int = 480, footer: int = 0, basis=None) -> Image.Image:
    """Meshes side by side in one view and one scale, flat-shaded, painter's order.

    Parameters
    ----------
    items : list of (V (n, 3), F (m, 3), colors (m, 3) uint8 or None for grey)
    size : int, the side of each panel in pixels
    footer : int, white rows added below for captions
    """
    V0, F0 = items[0][0], items[0][1]
    basis = view_basis(V0, F0) if basis is None else basis
    S = np.vstack([np.asarray(V, float) for V, _, _ in items]) @ basis.T
    lo, hi = S[:, :2].min(0), S[:, :2].max(0)
    scale = 0.9 * size / max(float(max(hi - lo)), 1e-12)
    img = Image.new("RGB", (size * len(items), size + footer), "white")
    draw = ImageDraw.Draw(img)
    for k, (V, F, colors) in enumerate(items):
        T = (np.asarray(V, float) @ basis.T)[F]
        n = np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0])
        shade = 0.35 + 0.65 * np.abs(n[:, 2]) / np.maximum(np.linalg.norm(n, axis=1), 1e-300)
        cols = np.full((len(F), 3), GREY, np.uint8) if colors is None else np.asarray(colors)
        # centred in the panel: the common extent (hi - lo) is the same for every panel
        x0 = k * size + 0.5 * (size - (hi[0] - lo[0]) * scale)
        y0 = size - 0.5 * (size - (hi[1] - lo[1]) * scale)
        for f in np.argsort(T[:, :, 2].mean(1)):
            pts = [(x0 + (p[0] - lo[0]) * scale, y0 - (p[1] - lo[1]) * scale) for p in T[f]]
            draw.polygon(pts, fill=tuple(int(c * shade[f]) for c in cols[f]))
    return img


def _png_data_uri(img: Image.Image) -> str:
    buf = io.BytesIO()
    img.save(buf, format="PNG", optimize=True)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _file_data_uri(path: pathlib.Path, max_width: int = 960) -> str:
    with Image.open(path) as im:
        im.load()
        if im.width > max_width:
            im = im.resize((max_width, max(1, round(im.height * max_width / im.width))), Image.LANCZOS)
        return _png_data_uri(im.convert("L") if im.mode in ("1", "L", "I;16") else im.convert("RGB"))


def _img(uri: str, alt: str, cls: str = "") -> str:
    return f'<img src="{uri}" alt="{html.escape(alt)}" class="{cls}">'


def _scale_bar(img: Image.Image, x: int, y: int, vmax: float, label: str) -> None:
    from design.render import colormap

    d = ImageDraw.Draw(img)
    for i, c in enumerate(colormap(np.linspace(0, 1, 200))):
        d.line([(x + i, y + 16), (x + i, y + 28)], fill=tuple(int(v) for v in c))
    d.text((x, y), f"{label}: blue 0 to red {vmax:.3g}", fill="black")


# ---------------------------------------------------------------------------------------------- inputs

def _read_json(path: pathlib.Path, what: str = "report") -> dict:
    from fab.text_files import load_json_object

    return load_json_object(path, what)


def read_journal_summary(run_dir) -> dict:
    """What a print run's folder says: its start, the layers done, the exposure time, how it ended.

    The journal (drivers' ``journal.jsonl``, one JSON object per line, key ``event``) is read line by line; a
    torn last line (a crash mid-write) is counted, not fatal.
    """
    run_dir = pathlib.Path(run_dir)
    if not run_dir.is_dir():
        raise FabError(f"print run {run_dir} " + ("is a file; give the run's folder (fab print --run-dir)"
                                                   if run_dir.exists() else "does not exist"))
    out = {"run_dir": str(run_dir), "present": False}
    rj = run_dir / "run.json"
    info = _read_json(rj, "run description") if rj.exists() else {}
    jpath = run_dir / "journal.jsonl"
    if not jpath.is_file():
        out["note"] = f"no journal.jsonl in {run_dir}"
        return out
    events, bad = [], 0
    for line in jpath.read_text(errors="replace").splitlines():
        if line.strip():
            try:
                event = json.loads(line)
            except (json.JSONDecodeError, RecursionError):
                event = None
            if isinstance(event, dict):
                events.append(event)
            else:
                bad += 1
    out.update(present=True, events=len(events), unreadable_lines=bad)
    start = next((e for e in events if e.get("event") == "run_start"), {})
    out["started_utc"] = start.get("utc")
    out["layers_planned"] = start.get("layers")
    out["port"], out["projector"] = start.get("port"), start.get("projector")
    out["job_sha256"] = start.get("job_sha256")
    done = sorted({e.get("layer") for e in events if e.get("event") == "layer_done"} - {None})
    out["layers_done"] = len(done)
    out["exposure_s_total"] = round(sum(float(e.get("exposed_s", 0.0)) for e in events
                                        if e.get("event") == "layer_done"), 3)
    out["pauses"] = sum(1 for e in events if e.get("event") == "paused")
    out["resumes"] = sum(1 for e in events if e.get("event") == "resume")
    out["operator_steps"] = sum(1 for e in events if e.get("event") == "operator_step")
    if events:
        out["duration_s"] = round(float(events[-1].get("t", 0.0)) - float(events[0].get("t", 0.0)), 3)
        out["ended_utc"] = events[-1].get("utc")
    stopped = [e for e in events if e.get("event") == "stopped"]
    if any(e.get("event") == "completed" for e in events[-1:]):
        out["outcome"] = "completed"
    elif stopped:
        s = stopped[-1]
        out["outcome"] = "stopped"
        out["stopped"] = {k: s.get(k) for k in ("layer", "phase", "reason", "projector_black", "light_off",
                                                 "motion_stopped", "emergency_stop")}
    else:
        out["outcome"] = "unfinished (no completed or stopped record: the host died, or the run is going on)"
    if info:
        config = info.get("config")
        out["simulated"] = bool(config.get("sim", False)) if isinstance(config, dict) else None
        out["job_dir"] = info.get("job_dir")
    return out


def _read_job_hinges(job_dir: pathlib.Path) -> list[dict] | None:
    from fab.text_files import load_yaml

    path = job_dir / "job.yaml"
    if not path.is_file():
        return None
    doc = load_yaml(path, "job")
    hinges = (doc.get("hinges") or []) if isinstance(doc, dict) else None
    if not isinstance(hinges, list) or not all(isinstance(h, dict) for h in hinges):
        raise FabError(f"job {path}: expected a mapping with a list of hinges; is it a job.yaml written by `fab plan`?")
    return hinges


# ---------------------------------------------------------------------------------------------- sections

CSS = """
body{font-family:system-ui,sans-serif;margin:2em auto;max-width:1100px;color:#222;padding:0 1em}
h1{font-size:1.6em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}
img{max-width:100%;height:auto;border:1px solid #ddd}
table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #ccc;padding:.2em .6em;text-align:right}
th{background:#f3f3f3}td.l,th.l{text-align:left}
.masks figure{display:inline-block;width:48%;margin:.5%;vertical-align:top}.masks img{width:100%}
.svg svg{width:100%;height:auto;max-height:700px;border:1px solid #ddd}.note{color:#666}
dl{display:grid;grid-template-columns:max-content auto;gap:.2em 1em}dt{font-weight:600}
"""


def _fmt(x, digits: int = 4) -> str:
    if x is None:
        return "-"
    if isinstance(x, float):
        return f"{x:.{digits}g}"
    return html.escape(str(x))


def _table(header, rows, left=()) -> str:
    th = "".join(f'<th class="{"l" if i in left else ""}">{html.escape(h)}</th>' for i, h in enumerate(header))
    body = "".join("<tr>" + "".join(f'<td class="{"l" if i in left else ""}">{_fmt(c)}</td>'
                                     for i, c in enumerate(r)) + "</tr>" for r in rows)
    return f"<table><tr>{th}</tr>{body}</table>"


def _dl(pairs) -> str:
    return "<dl>" + "".join(f"<dt>{html.escape(k)}</dt><dd>{_fmt(v)}</dd>" for k, v in pairs) + "</dl>"


def _stage_rows(report: dict, unit_mm: float) -> tuple[str, list]:
    stages = report.get("stages") or []
    if stages:
        return "report.json stages", [(s.get("name"), s.get("hausdorff_mean"), s.get("hausdorff_max"),
                                        _mm(s.get("hausdorff_max"), unit_mm), _pct(s.get("hausdorff_max_rel")),
                                        s.get("iso_rel_max")) for s in stages]
    m = report.get("metrics", {})
    labels = {"M1_weak": "M(1), the paper's weak form (not foldable)", "M1": "M(1), one step, foldable",
              "final": "final"}
    return "report.json metrics (this bundle has no stages)", [
        (labels[k], m[k].get("hausdorff_mean"), m[k].get("hausdorff_max"), _mm(m[k].get("hausdorff_max"), unit_mm),
         _pct(m[k].get("hausdorff_max_rel")), m[k].get("iso_rel_max")) for k in labels if k in m]


def _mm(x, unit_mm):
    return None if x is None else float(x) * unit_mm


def _pct(x):
    return None if x is None else f"{100 * float(x):.3f} %"


def _inline_svg(path: pathlib.Path) -> str:
    text = path.read_text()
    text = re.sub(r"<\?xml[^>]*\?>", "", text)
    return re.sub(r"<script.*?</script>", "", text, flags=re.S)


def build_report(design_dir, job_dir=None, run_dir=None, hinge_rows: int = 40, size: int = 480) -> tuple[str, dict]:
    """The HTML page and a summary of what it shows (figures, images, absent parts).

    Raises
    ------
    FabError
        When the design bundle (or a given job) cannot be read.
    """
    from design.closest_point import ClosestPoint
    from design.render import colormap
    from fab.bundle_io import read_bundle, read_obj

    design_dir = pathlib.Path(design_dir)
    bundle = read_bundle(design_dir)
    report = bundle.report
    unit = bundle.model_unit_mm
    if not (design_dir / "input.obj").is_file():
        raise FabError(f"{design_dir}: no input.obj; is this a bundle written by `fab design`?")
    Vin, Fin = read_obj(design_dir / "input.obj")
    Vf, Ff = read_obj(design_dir / "folded.obj")
    summary = {"design_dir": str(design_dir), "images": [], "absent": []}
    parts = []

    def section(title, body):
        parts.append(f"<section><h2>{html.escape(title)}</h2>{body}</section>")

    # input and folded, side by side
    basis = view_basis(Vin, Fin)
    pair = mesh_image([(Vin, Fin, None), (Vf, Ff, None)], size=size, footer=24, basis=basis)
    d = ImageDraw.Draw(pair)
    d.text((10, size + 4), "input", fill="black")
    d.text((size + 10, size + 4), "folded (rigid panels)", fill="black")
    section("Input and folded shape", _img(_png_data_uri(pair), "input and folded shape side by side", "pair"))
    summary["images"].append("pair")

    # error heat map
    dist = ClosestPoint(Vin, Fin).query(Vf[Ff].mean(axis=1))[0] * unit
    dmax = max(float(dist.max()), 1e-12)
    heat = mesh_image([(Vf, Ff, colormap(dist / dmax))], size=size, footer=36, basis=basis)
    _scale_bar(heat, 10, size + 2, dmax, "distance to the input, mm")
    fin = report.get("metrics", {}).get("final", {})
    section("Error heat map", _img(_png_data_uri(heat), "folded shape coloured by distance to the input", "heat")
            + f"<p>Folded shape coloured by the distance of each panel's centre to the input: largest "
              f"<b>{dmax:.4g} mm</b>; final Hausdorff mean <b>{_fmt(_mm(fin.get('hausdorff_mean'), unit))} mm</b>, "
              f"max <b>{_fmt(_mm(fin.get('hausdorff_max'), unit))} mm</b> ({_pct(fin.get('hausdorff_max_rel'))} of "
              f"the bounding-box diagonal).</p>")
    summary["images"].append("heat")
    summary["heat_max_mm"] = dmax

    # pattern
    svg = design_dir / "pattern.svg"
    cuts = report.get("cuts") or []
    cut_text = (f"{len(cuts)} cut(s), total length {sum(float(c.get('length', 0)) for c in cuts) * unit:.4g} mm"
                if cuts else "no cuts")
    amax_deg = float(np.degrees(np.abs(bundle.hinge_angle_rad).max())) if len(bundle.hinge_angle_rad) else 0.0
    if svg.is_file():
        section("Pattern: cuts and hinge angles",
                f'<div class="svg">{_inline_svg(svg)}</div><p>To scale in mm. Hinges blue = valley, red = '
                f'mountain, darker = larger angle (the darkest: {amax_deg:.1f} deg); cuts thick black, the outline grey, '
                f'overlapping panels red. {html.escape(cut_text)}.</p>')
        summary["pattern_svg"] = True
    else:
        section("Pattern: cuts and hinge angles", '<p class="note">no pattern.svg in the bundle</p>')
        summary["absent"].append("pattern.svg")

    # the four stages
    source, rows = _stage_rows(report, unit)
    section("Design figures by stage", _table(["stage", "Hausdorff mean (model units)", "Hausdorff max (model units)",
                                               "Hausdorff max (mm)", "max / diagonal", "isometry error max"],
                                              rows, left=(0,)) + f'<p class="note">from {html.escape(source)}</p>')
    summary["stages"] = [r[0] for r in rows]

    # hinges (job's realized values when there is a job)
    job_dir = pathlib.Path(job_dir) if job_dir else None
    job_hinges = _read_job_hinges(job_dir) if job_dir else None
    angles = np.degrees(bundle.hinge_angle_rad)
    hs = [("hinges", len(angles)), ("valley (positive)", int((angles > 0).sum())),
          ("mountain (negative)", int((angles < 0).sum())),
          ("angle range, deg", f"{angles.min():.2f} to {angles.max():.2f}" if len(angles) else "-")]
    if job_hinges:
        hdr = ["id", "v0", "v1", "angle (deg)", "width (mm)", "realized width (mm)", "realized angle (deg)", "fold"]
        body = [(h.get("id"), h.get("v0"), h.get("v1"), _deg(h.get("angle_rad")), h.get("width_mm"),
                 h.get("realized_width_mm"), _deg(h.get("realized_angle_rad")), h.get("fold"))
                for h in job_hinges[:hinge_rows]]
        rigid = sum(1 for h in job_hinges if not h.get("realized_width_mm"))
        hs.append(("printed rigid (width 0)", rigid))
    else:
        hdr = ["id", "v0", "v1", "angle (deg)", "length (mm)"]
        P = bundle.pattern_mm
        body = [(i, int(a), int(b), float(angles[i]), float(np.linalg.norm(P[a] - P[b])))
                for i, (a, b) in enumerate(bundle.hinge_v[:hinge_rows])]
    n_all = len(job_hinges) if job_hinges else len(angles)
    section("Hinges", _dl(hs) + _table(hdr, body, left=(7,)) +
            f'<p class="note">first {min(hinge_rows, n_all)} of {n_all} rows; '
            f'{"widths and realized angles from job.yaml" if job_hinges else "angles from hinges.csv (no job)"}</p>')
    summary["hinge_rows"] = len(body)

    # masks, predicted error
    if job_dir:
        if not (job_dir / "job.yaml").is_file():
            raise FabError(f"{job_dir}: no job.yaml; is this a job directory written by `fab plan`?")
        masks = sorted((job_dir / "masks").glob("*.png"))
        if masks:
            imgs = "".join(f"<figure>{_img(_file_data_uri(m), 'mask ' + m.stem, 'mask')}"
                           f"<figcaption>{html.escape(m.name)}</figcaption></figure>" for m in masks)
            summary["images"] += [f"mask:{m.name}" for m in masks]
        elif (job_dir / "contact_sheet.png").is_file():
            imgs = _img(_file_data_uri(job_dir / "contact_sheet.png"), "contact sheet of the masks", "mask")
            summary["images"].append("contact_sheet")
        else:
            imgs = '<p class="note">the job has no masks/ and no contact_sheet.png</p>'
            summary["absent"].append("masks")
        section("Masks", f'<div class="masks">{imgs}</div><p class="note">white = cure; scaled down for the '
                         f'page</p>')
        jr = _read_json(job_dir / "report.json", "job report") if (job_dir / "report.json").is_file() else {}
        p = jr.get("predicted")
        if p:
            summary["predicted"] = {k: p.get(k) for k in ("hausdorff_max_mm", "hausdorff_mean_mm")}
            section("Predicted as-printed error",
                    f"<p>The shape the printed hinges fold to (realized widths and angles), against the design's "
                    f"folded shape: Hausdorff max <b>{_fmt(p.get('hausdorff_max_mm'))} mm</b>, mean "
                    f"<b>{_fmt(p.get('hausdorff_mean_mm'))} mm</b>.</p>"
                    + _dl([("method", p.get("method")), ("max / diagonal", _pct(p.get("hausdorff_max_rel"))),
                           ("closure error max (mm)", p.get("closure_error_max_mm")),
                           ("angle residual rms (rad)", p.get("angle_residual_rad_rms")),
                           ("policy", jr.get("policy")),
                           ("unreachable hinges", len(jr.get("hinges", {}).get("unreachable", [])))]))
        else:
            section("Predicted as-printed error", '<p class="note">the job has no report.json "predicted"</p>')
            summary["absent"].append("predicted")
    else:
        section("Masks", '<p class="note">no job given (--job JOB_DIR)</p>')
        section("Predicted as-printed error", '<p class="note">no job given (--job JOB_DIR)</p>')
        summary["absent"] += ["masks", "predicted"]

    # print run
    if run_dir:
        js = read_journal_summary(run_dir)
        summary["run"] = js
        if js["present"]:
            keys = [("outcome", js["outcome"]), ("layers done", f"{js['layers_done']} of {js['layers_planned']}"),
                    ("exposure, total (s)", js["exposure_s_total"]), ("duration (s)", js.get("duration_s")),
                    ("started (UTC)", js["started_utc"]), ("port", js["port"]), ("projector", js["projector"]),
                    ("simulated", js.get("simulated")), ("operator steps", js["operator_steps"]),
                    ("pauses", js["pauses"]), ("job sha256", js["job_sha256"])]
            if js.get("stopped"):
                keys.insert(1, ("stopped at", f"layer {js['stopped']['layer']}, {js['stopped']['phase']}: "
                                              f"{js['stopped']['reason']}"))
                st = js["stopped"]
                keys.insert(2, ("safe stop", ", ".join(f"{k.replace('_', ' ')}: {st.get(k)}" for k in
                                                       ("projector_black", "light_off", "motion_stopped",
                                                        "emergency_stop"))))
            if js["unreadable_lines"]:
                keys.append(("unreadable journal lines", js["unreadable_lines"]))
            section("Print run", _dl(keys) + f'<p class="note">from {html.escape(js["run_dir"])}/journal.jsonl</p>')
        else:
            section("Print run", f'<p class="note">{html.escape(js["note"])}</p>')
            summary["absent"].append("run")
    else:
        section("Print run", '<p class="note">no print run given (--run RUN_DIR)</p>')
        summary["absent"].append("run")

    title = f"fab report: {design_dir.resolve().name}"
    head = _dl([("design bundle", str(design_dir)), ("job", str(job_dir) if job_dir else "-"),
                ("print run", str(run_dir) if run_dir else "-"), ("model unit", f"{unit:g} mm"),
                ("input", f"{len(Vin)} vertices, {len(Fin)} faces"),
                ("software", report.get("software_version"))])
    page = (f'<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">'
            f'<meta http-equiv="Content-Security-Policy" content="{CSP}"><title>{html.escape(title)}</title>'
            f"<style>{CSS}</style></head><body><h1>{html.escape(title)}</h1>{head}{''.join(parts)}</body></html>")
    return page, summary


def _deg(x):
    return None if x is None else float(np.degrees(float(x))) + 0.0  # no -0
