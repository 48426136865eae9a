"""One self-contained HTML page per design (and job, and print run): pictures inlined, no network, no scripts.

Sections, in the order of :data:`SECTIONS`: the input and the folded shape side by side; the design's heat map
against the mesh; the predicted print (the job's ``predicted.obj``) beside the mesh, coloured by its distance to
it; the pattern as the job prints it (design/render.py's conventions: valley dashed, mountain dash-dot, rigid
dotted, hinge ids of hinges.csv and the job); the hinge table with each hinge's status, problems first; the masks
in print order; the four-stage figures; the print run's journal. Distances are in mm: ``input.obj`` times
``report.json`` ``units.model_unit_mm`` is the mesh. Every part that is absent (no job, no run, an older bundle
without stages) is said to be absent, not left out.
"""

from __future__ import annotations

import html
import pathlib
from dataclasses import dataclass

import numpy as np
from PIL import ImageDraw

from design.preview import view_basis
from fab.design_report import printable_stage_table
from fab.errors import FabError
from fab.report_figures import (distance_to_mesh, face_centre_distance, file_data_uri, heat_image, mesh_image,
                                png_data_uri)
from fab.report_inputs import (check_job_hinges, job_hinge_rows, masks_in_print_order, read_job,
                               read_journal_summary, read_json)

SECTIONS = ("Input and folded shape", "Error heat map: design against the mesh", "Predicted print against the mesh",
            "Pattern: cuts, folds and hinge ids", "Hinges", "Masks in print order", "Design figures by stage",
            "Print run")
# nothing may be fetched: pictures are data: URIs, the style is inline, there are no scripts
CSP = "default-src 'none'; img-src data:; style-src 'unsafe-inline'"


# ---------------------------------------------------------------------------------------------- sections

CSS = """
body{font-family:system-ui,sans-serif;margin:2em auto;max-width:1100px;color:#222;padding:0 1em}
h1{font-size:1.6em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}
img{max-width:100%;height:auto;border:1px solid #ddd}
table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #ccc;padding:.2em .6em;text-align:right}
th{background:#f3f3f3}td.l,th.l{text-align:left}
.masks figure{display:inline-block;width:48%;margin:.5%;vertical-align:top}.masks img{width:100%}
.svg svg{width:100%;height:auto;max-height:90vh;border:1px solid #ddd}.note{color:#666}
dl{display:grid;grid-template-columns:max-content auto;gap:.2em 1em}dt{font-weight:600}
"""


def _img(uri: str, alt: str, cls: str = "") -> str:
    return f'<img src="{uri}" alt="{html.escape(alt)}" class="{cls}">'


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


@dataclass(frozen=True)
class _Inputs:
    """What the sections of one page draw from: the bundle and its meshes (the mesh in mm), the job, the run."""

    design_dir: pathlib.Path
    bundle: object                  # fab.bundle_io.Bundle
    Vin: np.ndarray                 # input.obj, model units
    Fin: np.ndarray
    Vf: np.ndarray                  # folded.obj, model units
    Ff: np.ndarray
    tree: object                    # design.closest_point.ClosestPoint of the mesh in mm
    basis: np.ndarray               # the view of every 3D picture
    job_dir: pathlib.Path | None
    job: dict | None                # job.yaml
    job_report: dict                # the job's report.json ({} without one)
    rows: list | None               # HingeRow, problems first
    run_dir: pathlib.Path | None
    hinge_rows: int
    size: int

    @property
    def unit(self) -> float:
        return self.bundle.model_unit_mm

    @property
    def final(self) -> dict:
        return self.bundle.report.get("metrics", {}).get("final", {})


def _pair_section(ctx: _Inputs, summary: dict) -> str:
    from design.preview import font

    size = ctx.size
    pair = mesh_image([(ctx.Vin, ctx.Fin, None), (ctx.Vf, ctx.Ff, None)], size=size, footer=24, basis=ctx.basis)
    d = ImageDraw.Draw(pair)
    d.text((10, size + 4), "input", fill="black", font=font(14))
    d.text((size + 10, size + 4), "folded (rigid panels)", fill="black", font=font(14))
    summary["images"].append("pair")
    return _img(png_data_uri(pair), "input and folded shape side by side", "pair")


def _heat_section(ctx: _Inputs, summary: dict) -> str:
    unit, fin = ctx.unit, ctx.final
    dist = face_centre_distance(ctx.Vf * unit, ctx.Ff, ctx.tree)
    heat, bar = heat_image([(ctx.Vf, ctx.Ff, None)], dist, "distance of each panel's centre to the mesh (mm)",
                           ctx.size, ctx.basis)
    summary["images"].append("heat")
    summary["heat_max_mm"] = float(dist.max(initial=0.0))
    summary["heat_bar_ticks_mm"] = bar.ticks.tolist()
    return (_img(png_data_uri(heat), "folded shape coloured by distance to the mesh", "heat")
            + f"<p>The design's folded shape coloured by the distance of each panel's centre to the mesh: largest "
              f"<b>{float(dist.max(initial=0.0)):.4g} mm</b> (colour bar 0 to {bar.top:g} mm); final Hausdorff mean "
              f"<b>{_fmt(_mm(fin.get('hausdorff_mean'), unit))} mm</b>, max "
              f"<b>{_fmt(_mm(fin.get('hausdorff_max'), unit))} mm</b> ({_pct(fin.get('hausdorff_max_rel'))} of "
              f"the bounding-box diagonal).</p>")


def _predicted_section(ctx: _Inputs, summary: dict) -> str:
    from fab.bundle_io import obj_arrays

    path = ctx.job_dir / "predicted.obj" if ctx.job_dir else None
    if path is None or not path.is_file():
        summary["absent"].append("predicted")
        why = "no job given (--job JOB_DIR)" if path is None else f"no predicted.obj in {ctx.job_dir}"
        return f'<p class="note">{html.escape(why)}</p>'
    Vp, Fp = obj_arrays(path)
    if not np.array_equal(Fp, ctx.bundle.faces):
        raise FabError(f"{path}: its faces are not the design's ({len(Fp)} against {len(ctx.bundle.faces)}); was "
                       f"the job planned from this design?")
    unit, fin, jr = ctx.unit, ctx.final, ctx.job_report
    md = distance_to_mesh(Vp, Fp, ctx.tree.V, ctx.tree.F, tree=ctx.tree)
    used = np.unique(Fp)
    remap = np.zeros(len(Vp), dtype=np.int64)
    remap[used] = np.arange(len(used))
    img, bar = heat_image([(ctx.tree.V, ctx.tree.F, None), (Vp[used], remap[Fp], None)], md.face_distance_mm,
                          "predicted print: distance of each panel's centre to the mesh (mm)", ctx.size, ctx.basis,
                          captions=("mesh given (input.obj, mm)", "predicted print (predicted.obj)"))
    p = jr.get("predicted") or {}
    dmax = float(md.face_distance_mm.max(initial=0.0))
    summary["images"].append("predicted")
    summary["predicted_vs_mesh"] = {"hausdorff_mean_mm": md.hausdorff_mean_mm, "hausdorff_max_mm": md.hausdorff_max_mm,
                                    "hausdorff_max_rel": md.hausdorff_max_rel, "face_distance_max_mm": dmax,
                                    "face_distance_mean_mm": float(md.face_distance_mm.mean()),
                                    "bar_ticks_mm": bar.ticks.tolist()}
    summary["predicted"] = {k: p.get(k) for k in ("hausdorff_max_mm", "hausdorff_mean_mm")}
    return (_img(png_data_uri(img), "the mesh and the predicted print coloured by distance to it", "predicted")
            + f"<p>The shape the printed hinges fold to (their realized widths and angles), placed as the plan "
              f"placed it (best fit to the design's folded shape), against the mesh: Hausdorff mean "
              f"<b>{md.hausdorff_mean_mm:.4g} mm</b>, max <b>{md.hausdorff_max_mm:.4g} mm</b> "
              f"({_pct(md.hausdorff_max_rel)} of the mesh's diagonal); each panel's centre at most "
              f"<b>{dmax:.4g} mm</b> from the mesh (colour bar 0 to {bar.top:g} mm). The design itself: mean "
              f"{_fmt(_mm(fin.get('hausdorff_mean'), unit))} mm, max {_fmt(_mm(fin.get('hausdorff_max'), unit))} "
              f"mm.</p>"
            + _dl([("against the design's folded shape (fab plan)",
                    f"Hausdorff max {_fmt(p.get('hausdorff_max_mm'))} mm, mean {_fmt(p.get('hausdorff_mean_mm'))} mm"),
                   ("method", p.get("method")), ("closure error max (mm)", p.get("closure_error_max_mm")),
                   ("angle residual rms (rad)", p.get("angle_residual_rad_rms")), ("policy", jr.get("policy")),
                   ("unreachable hinges", len(jr.get("hinges", {}).get("unreachable", [])))]))


def _pattern_section(ctx: _Inputs, summary: dict) -> str:
    """The pattern as SVG (design.render.pattern_svg), folds as the job prints them when there is a job."""
    from design.render import LABEL_MAX, overlap_faces, pattern_svg
    from design.topology import edge_runs
    from fab.bundle_io import pattern_topology
    from fab.plan import cut_side_edges

    bundle, rows = ctx.bundle, ctx.rows
    topo = pattern_topology(bundle)
    runs = edge_runs(bundle.faces, topo)
    cut_ids = cut_side_edges(topo, bundle.report.get("vertex_source"))
    outline_ids = np.setdiff1d(np.flatnonzero(topo.boundary_edge), cut_ids)
    k = len(bundle.hinge_angle_rad)
    if rows is not None:
        ordered = sorted(rows, key=lambda r: r.id)
        angle = np.array([r.realized_angle_rad for r in ordered])
        rigid = np.array([r.fold == "rigid" for r in ordered], dtype=bool)
        notes = [f"design {np.degrees(r.angle_rad):.1f} deg, {r.status}" + (f" ({r.note})" if r.note else "")
                 for r in ordered]
        labels = None if k <= LABEL_MAX else [r.id for r in rows[:ctx.hinge_rows]]
    else:
        angle, rigid, notes, labels = bundle.hinge_angle_rad, None, None, None
    svg = pattern_svg(bundle.pattern_mm, bundle.faces, bundle.hinge_v, angle, cut_edges=runs[cut_ids],
                      outline_edges=runs[outline_ids],
                      overlap_faces=overlap_faces(bundle.report.get("metrics", {})), rigid=rigid, labels=labels,
                      status=notes, title="fold pattern, seen from the front (+z)")
    n_lab = (k if k <= LABEL_MAX else 0) if labels is None else len(labels)
    summary["pattern"] = {"hinges": k, "labelled": n_lab, "cut_edges": len(cut_ids), "printed_folds": rows is not None}
    cuts = bundle.report.get("cuts") or []
    cut_text = (f"{len(cuts)} cut(s), total length {sum(float(c.get('length', 0)) for c in cuts) * ctx.unit:.4g} mm"
                if cuts else "No cuts")
    lab = ("every hinge carries its number" if n_lab == k else
           f"the {n_lab} hinges of the table below carry their number (more than {LABEL_MAX} hinges: the others "
           f"only in their tooltips)" if n_lab else "hinge numbers are in the tooltips")
    folds = ("Folds as the job prints them: a hinge printed without a gap is rigid (dotted grey), neither valley "
             "nor mountain. " if rows is not None else "Folds of the design (no job given). ")
    return (f'<div class="svg">{svg}</div><p>To scale in mm (scale bar below the legend), seen from the front. '
            f"{folds}Valley dashed blue, mountain dash-dot red, darker = larger angle; cuts solid black, the "
            f"outline grey, overlapping panels red. Hinge N is row N of hinges.csv and id N of the job; {lab}; "
            f"hover a hinge for its angle. {html.escape(cut_text)}.</p>")


def _hinge_section(ctx: _Inputs, summary: dict) -> str:
    bundle, rows, n_rows = ctx.bundle, ctx.rows, ctx.hinge_rows
    if rows is not None:
        st = [r.status for r in rows]
        folds = [r.fold for r in rows]
        hs = [("hinges", len(rows))] + [(f"status {s}", st.count(s)) for s in ("rigid", "ok", "snapped", "clamped")]
        hs += [("unreachable (design angle not printed)", sum(r.unreachable for r in rows)),
               ("printed valley / mountain / rigid",
                f"{folds.count('valley')} / {folds.count('mountain')} / {folds.count('rigid')}")]
        hdr = ["id", "status", "printed fold", "design angle (deg)", "printed angle (deg)", "angle error (deg)",
               "width (mm)", "printed width (mm)", "note"]
        body = [(r.id, r.status, r.fold, _deg(r.angle_rad), _deg(r.realized_angle_rad), _deg(r.angle_error_rad),
                 r.width_mm, r.realized_width_mm, r.note) for r in rows[:n_rows]]
        left = (1, 2, 8)
        note = ("problems first (the unreachable hinges), then by the printed angle's error; widths and angles from "
                "job.yaml, statuses from the job")
        summary["hinge_order"] = [r.id for r in rows]
    else:
        from design.render import hinge_kinds

        angles = np.degrees(bundle.hinge_angle_rad)
        kinds = hinge_kinds(bundle.hinge_angle_rad)
        hs = [("hinges", len(angles)), ("valley (positive)", int((kinds == "valley").sum())),
              ("mountain (negative)", int((kinds == "mountain").sum())),
              ("rigid (flat)", int((kinds == "rigid").sum())),
              ("angle range, deg", f"{angles.min():.2f} to {angles.max():.2f}" if len(angles) else "-")]
        hdr = ["id", "v0", "v1", "fold", "angle (deg)", "length (mm)"]
        P = bundle.pattern_mm
        body = [(i, int(a), int(b), str(kinds[i]), float(angles[i]), float(np.linalg.norm(P[a] - P[b])))
                for i, (a, b) in enumerate(bundle.hinge_v[:n_rows])]
        left = (3,)
        note = "angles from hinges.csv (no job)"
    n_all = len(bundle.hinge_angle_rad)
    summary["hinge_rows"] = len(body)
    return (_dl(hs) + _table(hdr, body, left=left)
            + f'<p class="note">first {min(n_rows, n_all)} of {n_all} rows; {note}</p>')


def _mask_section(ctx: _Inputs, summary: dict) -> str:
    if ctx.job is None:
        summary["absent"].append("masks")
        return '<p class="note">no job given (--job JOB_DIR)</p>'
    job_dir = ctx.job_dir
    present = [m for m in masks_in_print_order(list(ctx.job.get("layers") or [])) if (job_dir / m["mask"]).is_file()]
    if present:
        figs = []
        for n, m in enumerate(present, 1):
            lay = m["layers"]
            span = f"layer {lay[0]}" if len(lay) == 1 else f"layers {lay[0]}-{lay[-1]}"
            cap = (f"{n}. {m['side']} {m['kind']} ({pathlib.Path(m['mask']).name}): {span}, "
                   f"Z {m['z_um'][0]}-{m['z_um'][1]} um")
            figs.append(f"<figure>{_img(file_data_uri(job_dir / m['mask']), 'mask ' + m['mask'], 'mask')}"
                        f"<figcaption>{html.escape(cap)}</figcaption></figure>")
        imgs = "".join(figs)
        summary["images"] += [f"mask:{pathlib.Path(m['mask']).name}" for m in present]
        summary["masks"] = [m["mask"] for m in present]
    elif (job_dir / "contact_sheet.png").is_file():
        imgs = _img(file_data_uri(job_dir / "contact_sheet.png"), "contact sheet of the masks", "mask")
        summary["images"].append("contact_sheet")
    else:
        imgs = '<p class="note">the job has no masks/ and no contact_sheet.png</p>'
        summary["absent"].append("masks")
    return (f'<div class="masks">{imgs}</div><p class="note">in the order the job projects them (job.yaml '
            f'layers); white = cure; scaled down for the page</p>')


def _stage_section(ctx: _Inputs, summary: dict) -> str:
    source, rows = _stage_rows(ctx.bundle.report, ctx.unit)
    summary["stages"] = [r[0] for r in rows]
    printed = printable_stage_table(ctx.bundle.report)  # fab design --stages
    summary["printable_stages"] = [r[0] for r in printed[1]] if printed else []
    return (_table(["stage", "Hausdorff mean (model units)", "Hausdorff max (model units)", "Hausdorff max (mm)",
                    "max / diagonal", "isometry error max"], rows, left=(0,))
            + f'<p class="note">from {html.escape(source)}</p>'
            + ("" if not printed else "<h3>The four stages as printed</h3>" + _table(*printed[:2], left=(0, 6))
               + f'<p class="note">{html.escape(printed[2])}</p>'))


def _run_section(ctx: _Inputs, summary: dict) -> str:
    if not ctx.run_dir:
        summary["absent"].append("run")
        return '<p class="note">no print run given (--run RUN_DIR)</p>'
    js = read_journal_summary(ctx.run_dir)
    summary["run"] = js
    if not js["present"]:
        summary["absent"].append("run")
        return f'<p class="note">{html.escape(js["note"])}</p>'
    keys = [("outcome", js["outcome"]), ("layers done", f"{js['layers_done']} of {js['layers_planned']}"),
            ("exposure, total (s)", js["exposure_s_total"]), ("duration (s)", js.get("duration_s")),
            ("started (UTC)", js["started_utc"]), ("port", js["port"]), ("projector", js["projector"]),
            ("simulated", js.get("simulated")), ("operator steps", js["operator_steps"]),
            ("pauses", js["pauses"]), ("job sha256", js["job_sha256"])]
    if js.get("stopped"):
        st = js["stopped"]
        keys.insert(1, ("stopped at", f"layer {st['layer']}, {st['phase']}: {st['reason']}"))
        keys.insert(2, ("safe stop", ", ".join(f"{k.replace('_', ' ')}: {st.get(k)}" for k in
                                               ("projector_black", "light_off", "motion_stopped", "emergency_stop"))))
    if js["unreadable_lines"]:
        keys.append(("unreadable journal lines", js["unreadable_lines"]))
    return _dl(keys) + f'<p class="note">from {html.escape(js["run_dir"])}/journal.jsonl</p>'


_BUILDERS = dict(zip(SECTIONS, (_pair_section, _heat_section, _predicted_section, _pattern_section, _hinge_section,
                                _mask_section, _stage_section, _run_section)))


def build_report(design_dir, job_dir=None, run_dir=None, hinge_rows: int = 40, size: int = 480) -> tuple[str, dict]:
    """The HTML page and a summary of what it shows (sections in order, figures, images, absent parts).

    Raises
    ------
    FabError
        When the design bundle (or a given job) cannot be read, or the job is not of this design.
    """
    ctx = _read_inputs(design_dir, job_dir, run_dir, hinge_rows, size)
    summary = {"design_dir": str(ctx.design_dir), "images": [], "absent": [], "sections": list(SECTIONS)}
    parts = [f"<section><h2>{html.escape(title)}</h2>{build(ctx, summary)}</section>"
             for title, build in _BUILDERS.items()]
    return _page(ctx, parts, run_dir), summary


def _read_inputs(design_dir, job_dir, run_dir, hinge_rows: int, size: int) -> _Inputs:
    """Read the bundle with its meshes, the job (checked to be of this bundle) and the run folder's path.

    Raises
    ------
    FabError
        When the bundle has no input.obj, a file cannot be read, or the job's hinges are not the bundle's.
    """
    from design.closest_point import ClosestPoint
    from fab.bundle_io import obj_arrays, read_bundle

    design_dir = pathlib.Path(design_dir)
    bundle = read_bundle(design_dir)
    if not (design_dir / "input.obj").is_file():
        raise FabError(f"{design_dir}: no input.obj; is this a bundle written by `fab design`?")
    Vin, Fin = obj_arrays(design_dir / "input.obj")
    Vf, Ff = obj_arrays(design_dir / "folded.obj")
    job_dir = pathlib.Path(job_dir) if job_dir else None
    job = read_job(job_dir) if job_dir else None
    jr = read_json(job_dir / "report.json", "job report") if job_dir and (job_dir / "report.json").is_file() else {}
    if job is not None:
        check_job_hinges(bundle, job, job_dir)
    return _Inputs(design_dir=design_dir, bundle=bundle, Vin=Vin, Fin=Fin, Vf=Vf, Ff=Ff,
                   tree=ClosestPoint(Vin * bundle.model_unit_mm, Fin), basis=view_basis(Vin, Fin), job_dir=job_dir,
                   job=job, job_report=jr, rows=job_hinge_rows(list(job.get("hinges") or []), jr) if job else None,
                   run_dir=pathlib.Path(run_dir) if run_dir else None, hinge_rows=hinge_rows, size=size)


def _page(ctx: _Inputs, parts: list[str], run_dir) -> str:
    """The whole page: its head (the inputs' names, ``run_dir`` as given), then the sections."""
    title = f"fab report: {ctx.design_dir.resolve().name}"
    head = _dl([("design bundle", str(ctx.design_dir)), ("job", str(ctx.job_dir) if ctx.job_dir else "-"),
                ("print run", str(run_dir) if run_dir else "-"),
                ("model unit", f"{ctx.unit:g} mm"), ("input", f"{len(ctx.Vin)} vertices, {len(ctx.Fin)} faces"),
                ("software", ctx.bundle.report.get("software_version"))])
    return (f'<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">'
            f'<meta http-equiv="Content-Security-Policy" content="{CSP}"><title>{html.escape(title)}</title>'
            f"<style>{CSS}</style></head><body><h1>{html.escape(title)}</h1>{head}{''.join(parts)}</body></html>")


def _deg(x):
    return None if x is None else float(np.degrees(float(x))) + 0.0  # no -0
