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

import base64
import html
import io
import pathlib
from dataclasses import dataclass

import numpy as np
from PIL import Image, ImageDraw

from design.render import view_basis
from fab.errors import FabError

GREY = 200
SECTIONS = ("Input and folded shape", "Error heat map: design against the mesh", "Predicted print against the mesh",
            "Pattern: cuts, folds and hinge ids", "Hinges", "Masks in print order", "Design figures by stage",
            "Print run")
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


def heat_image(items, face_distance_mm: np.ndarray, label: str, size: int, basis, captions=()) -> tuple:
    """Meshes side by side (the last one coloured by ``face_distance_mm``) over a colour bar in mm with labelled
    ticks; returns (image, the design.render.ColourBar)."""
    from design.render import colour_bar, colormap, font

    bar = colour_bar(float(np.max(face_distance_mm, initial=0.0)), label)
    V, F, _ = items[-1]
    items = list(items[:-1]) + [(V, F, colormap(np.asarray(face_distance_mm) / bar.top))]
    img = mesh_image(items, size=size, footer=bar.image.height + 24, basis=basis)
    d = ImageDraw.Draw(img)
    for k, text in enumerate(captions):
        d.text((k * size + 10, size + 4), text, fill="black", font=font(14))
    img.paste(bar.image, ((len(items) - 1) * size, size + 24))
    return img, bar


# ---------------------------------------------------------------------------------------------- inputs

def _read_json(path: pathlib.Path, what: str = "report") -> dict:
    from fab.text_files import load_json_object

    return load_json_object(path, what)


def read_journal_summary(run_dir) -> dict:
    """What a print run's folder says: its start, the layers done, the exposure time, how it ended.

    The journal (drivers' ``journal.jsonl``) is read with :func:`drivers.journal_file.scan_journal`: a line that
    is not a record (a torn last line, a crash mid-write) is counted, not fatal.
    """
    from drivers import journal as jr
    from drivers.journal_file import JOURNAL_FILE, scan_journal

    run_dir = pathlib.Path(run_dir)
    if not run_dir.is_dir():
        raise FabError(f"print run {run_dir} " + ("is a file; give the run's folder (fab print --run-dir)"
                                                   if run_dir.exists() else "does not exist"))
    out = {"run_dir": str(run_dir), "present": False}
    rj = run_dir / "run.json"
    info = _read_json(rj, "run description") if rj.exists() else {}
    jpath = run_dir / JOURNAL_FILE
    if not jpath.is_file():
        out["note"] = f"no {JOURNAL_FILE} in {run_dir}"
        return out
    scan = scan_journal(jpath)
    events = scan.records
    out.update(present=True, events=len(events), unreadable_lines=scan.unreadable_lines)
    start = next((e for e in events if isinstance(e, jr.RunStart)), None)
    out["started_utc"] = start.utc if start else None
    out["layers_planned"] = start.layers if start else None
    out["port"], out["projector"] = (start.port, start.projector) if start else (None, None)
    out["job_sha256"] = start.job_sha256 if start else None
    layers_done = [e for e in events if isinstance(e, jr.LayerDone)]
    out["layers_done"] = len({e.layer for e in layers_done})
    out["exposure_s_total"] = round(sum(float(e.exposed_s) for e in layers_done), 3)
    out["pauses"] = sum(1 for e in events if isinstance(e, jr.Paused))
    out["resumes"] = sum(1 for e in events if isinstance(e, jr.ResumeStart))
    out["operator_steps"] = sum(1 for e in events if isinstance(e, jr.OperatorStep))
    if events:
        out["duration_s"] = round(float(events[-1].t or 0.0) - float(events[0].t or 0.0), 3)
        out["ended_utc"] = events[-1].utc
    stopped = [e for e in events if isinstance(e, jr.Stopped)]
    if events and isinstance(events[-1], jr.Completed):
        out["outcome"] = "completed"
    elif stopped:
        s = stopped[-1]
        out["outcome"] = "stopped"
        out["stopped"] = {k: getattr(s, k) for k in ("layer", "phase", "reason", "projector_black", "light_off",
                                                       "motion_stopped", "emergency_stop")}
    else:
        out["outcome"] = "unfinished (no completed or stopped record: the host died, or the run is going on)"
    if info:
        config = info.get("config")
        out["simulated"] = bool(config.get("sim", False)) if isinstance(config, dict) else None
        out["job_dir"] = info.get("job_dir")
    return out


def _read_job(job_dir: pathlib.Path) -> dict:
    from fab.text_files import load_yaml

    path = job_dir / "job.yaml"
    if not path.is_file():
        raise FabError(f"{job_dir}: no job.yaml; is this a job directory written by `fab plan`?")
    doc = load_yaml(path, "job")
    if not isinstance(doc, dict):
        raise FabError(f"{path}: expected a mapping (docs/job-format.md), got {type(doc).__name__}")
    hinges = doc.get("hinges") or []
    if not isinstance(hinges, list) or not all(isinstance(h, dict) for h in hinges):
        raise FabError(f"{path}: hinges: expected a list of mappings (docs/job-format.md)")
    return doc


@dataclass(frozen=True)
class HingeRow:
    """One hinge as the job prints it: ``id`` is its hinges.csv row and job.yaml id.

    status: rigid/ok/snapped/clamped (fab/hinge_widths.py); unreachable: the calibration could not give the design
    angle (snapped, clamped, or made rigid by the policy); fold: valley/mountain by the printed angle's sign, or
    rigid (no gap, no fold).
    """

    id: int
    status: str
    unreachable: bool
    angle_rad: float
    realized_angle_rad: float
    width_mm: float
    realized_width_mm: float

    @property
    def fold(self) -> str:
        if self.status == "rigid" or self.realized_width_mm <= 0:
            return "rigid"
        return "valley" if self.realized_angle_rad > 0 else "mountain"

    @property
    def angle_error_rad(self) -> float:
        return self.realized_angle_rad - self.angle_rad

    @property
    def note(self) -> str:
        if not self.unreachable:
            return ""
        return "unreachable: made rigid" if self.status == "rigid" else f"unreachable: {self.status}"


def job_hinge_rows(job_hinges: list[dict], job_report: dict) -> list[HingeRow]:
    """The job's hinges, problems first: the unreachable ones, then the others, each by how far the printed angle
    is from the design's (largest first), then by id.

    A row's status is job.yaml's ``status`` where the job has one; otherwise ``report.json``
    ``hinges.unreachable`` gives it for the unreachable hinges, and the others are rigid (printed width 0) or ok.
    """
    unreach = {int(u["id"]): str(u.get("status", "")) for u in
               (job_report.get("hinges", {}) or {}).get("unreachable", []) or []}
    rows = []
    for h in job_hinges:
        i = int(h["id"])
        rw = float(h.get("realized_width_mm") or 0.0)
        status = str(h.get("status") or unreach.get(i) or ("rigid" if rw <= 0 else "ok"))
        rows.append(HingeRow(id=i, status=status, unreachable=i in unreach or status in ("snapped", "clamped"),
                             angle_rad=float(h.get("angle_rad") or 0.0),
                             realized_angle_rad=float(h.get("realized_angle_rad") or 0.0),
                             width_mm=float(h.get("width_mm") or 0.0), realized_width_mm=rw))
    return sorted(rows, key=lambda r: (not r.unreachable, -abs(r.angle_error_rad), r.id))


def masks_in_print_order(layers: list[dict]) -> list[dict]:
    """Each mask file once, in the order the job first projects it: ``{"mask", "side", "kind", "layers" (indices),
    "z_um" (first, last)}``."""
    out: dict[str, dict] = {}
    for lay in layers:
        m = out.setdefault(lay["mask"], {"mask": lay["mask"], "side": lay.get("side"), "kind": lay.get("kind"),
                                         "layers": [], "z_um": []})
        m["layers"].append(int(lay["index"]))
        m["z_um"].append(int(lay["z_um"]))
    return [dict(m, z_um=(min(m["z_um"]), max(m["z_um"]))) for m in out.values()]


@dataclass(frozen=True)
class MeshDistance:
    """A surface against the mesh, in mm: each face centre's distance (the heat map's colours) and the two-sided
    sampled Hausdorff figures (design.hausdorff)."""

    face_distance_mm: np.ndarray
    hausdorff_mean_mm: float
    hausdorff_max_mm: float
    hausdorff_max_rel: float


def face_centre_distance(V: np.ndarray, F: np.ndarray, tree) -> np.ndarray:
    """(m,) distance of each face's centre to the mesh of ``tree`` (a design.closest_point.ClosestPoint)."""
    return tree.query(np.asarray(V, float)[F].mean(axis=1))[0]


def distance_to_mesh(V: np.ndarray, F: np.ndarray, Vm: np.ndarray, Fm: np.ndarray, samples: int = 20000,
                     tree=None) -> MeshDistance:
    """Distances of surface (V, F) to the mesh (Vm, Fm), both in mm; vertices no face uses are ignored.
    ``tree``: a design.closest_point.ClosestPoint of the mesh, when one is at hand."""
    from design.closest_point import ClosestPoint
    from design.hausdorff import hausdorff

    used, Fc = np.unique(F, return_inverse=True)
    Vc, Fc = np.asarray(V, float)[used], Fc.reshape(-1, 3)
    tree = tree or ClosestPoint(Vm, Fm)
    d_face = face_centre_distance(Vc, Fc, tree)
    h = hausdorff(Vc, Fc, Vm, Fm, samples=samples, tree_b=tree)
    return MeshDistance(face_distance_mm=d_face, hausdorff_mean_mm=float(h.mean), hausdorff_max_mm=float(h.max),
                        hausdorff_max_rel=float(h.max_rel))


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


def _check_job_hinges(bundle, job: dict, job_dir: pathlib.Path) -> None:
    """The job's hinge table must be the bundle's hinges.csv, row for row (same ids, same vertex pairs)."""
    hinges = list(job.get("hinges") or [])
    k = len(bundle.hinge_v)
    ids = [h.get("id") for h in hinges]
    if ids != list(range(k)):
        raise FabError(f"{job_dir / 'job.yaml'}: its {len(hinges)} hinges are not the {k} rows of "
                       f"{bundle.path / 'hinges.csv'} (ids 0 to {k - 1} in order); was the job planned from "
                       f"this design?")
    for h in hinges:
        if (h.get("v0"), h.get("v1")) != tuple(int(v) for v in bundle.hinge_v[h["id"]]):
            raise FabError(f"{job_dir / 'job.yaml'}: hinge {h['id']} joins vertices {h.get('v0')}, {h.get('v1')}, "
                           f"row {h['id']} of {bundle.path / 'hinges.csv'} joins {bundle.hinge_v[h['id']].tolist()}; "
                           f"was the job planned from this design?")


def _pair_section(ctx: _Inputs, summary: dict) -> str:
    from design.render import font

    size = ctx.size
    pair = mesh_image([(ctx.Vin, ctx.Fin, None), (ctx.Vf, ctx.Ff, None)], size=size, footer=24, basis=ctx.basis)
    d = ImageDraw.Draw(pair)
    d.text((10, size + 4), "input", fill="black", font=font(14))
    d.text((size + 10, size + 4), "folded (rigid panels)", fill="black", font=font(14))
    summary["images"].append("pair")
    return _img(_png_data_uri(pair), "input and folded shape side by side", "pair")


def _heat_section(ctx: _Inputs, summary: dict) -> str:
    unit, fin = ctx.unit, ctx.final
    dist = face_centre_distance(ctx.Vf * unit, ctx.Ff, ctx.tree)
    heat, bar = heat_image([(ctx.Vf, ctx.Ff, None)], dist, "distance of each panel's centre to the mesh (mm)",
                           ctx.size, ctx.basis)
    summary["images"].append("heat")
    summary["heat_max_mm"] = float(dist.max(initial=0.0))
    summary["heat_bar_ticks_mm"] = bar.ticks.tolist()
    return (_img(_png_data_uri(heat), "folded shape coloured by distance to the mesh", "heat")
            + f"<p>The design's folded shape coloured by the distance of each panel's centre to the mesh: largest "
              f"<b>{float(dist.max(initial=0.0)):.4g} mm</b> (colour bar 0 to {bar.top:g} mm); final Hausdorff mean "
              f"<b>{_fmt(_mm(fin.get('hausdorff_mean'), unit))} mm</b>, max "
              f"<b>{_fmt(_mm(fin.get('hausdorff_max'), unit))} mm</b> ({_pct(fin.get('hausdorff_max_rel'))} of "
              f"the bounding-box diagonal).</p>")


def _predicted_section(ctx: _Inputs, summary: dict) -> str:
    from fab.bundle_io import read_obj

    path = ctx.job_dir / "predicted.obj" if ctx.job_dir else None
    if path is None or not path.is_file():
        summary["absent"].append("predicted")
        why = "no job given (--job JOB_DIR)" if path is None else f"no predicted.obj in {ctx.job_dir}"
        return f'<p class="note">{html.escape(why)}</p>'
    Vp, Fp = read_obj(path)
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
    return (_img(_png_data_uri(img), "the mesh and the predicted print coloured by distance to it", "predicted")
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
    from fab.plan import cut_side_edges
    from fab.topology import edge_map

    bundle, rows = ctx.bundle, ctx.rows
    emap = edge_map(bundle.faces)
    cut_ids = cut_side_edges(emap, bundle.report.get("vertex_source"))
    outline_ids = np.setdiff1d(np.flatnonzero(~emap.interior), cut_ids)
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
    svg = pattern_svg(bundle.pattern_mm, bundle.faces, bundle.hinge_v, angle, cut_edges=emap.edges[cut_ids],
                      outline_edges=emap.edges[outline_ids],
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
            figs.append(f"<figure>{_img(_file_data_uri(job_dir / m['mask']), 'mask ' + m['mask'], 'mask')}"
                        f"<figcaption>{html.escape(cap)}</figcaption></figure>")
        imgs = "".join(figs)
        summary["images"] += [f"mask:{pathlib.Path(m['mask']).name}" for m in present]
        summary["masks"] = [m["mask"] for m in present]
    elif (job_dir / "contact_sheet.png").is_file():
        imgs = _img(_file_data_uri(job_dir / "contact_sheet.png"), "contact sheet of the masks", "mask")
        summary["images"].append("contact_sheet")
    else:
        imgs = '<p class="note">the job has no masks/ and no contact_sheet.png</p>'
        summary["absent"].append("masks")
    return (f'<div class="masks">{imgs}</div><p class="note">in the order the job projects them (job.yaml '
            f'layers); white = cure; scaled down for the page</p>')


def _stage_section(ctx: _Inputs, summary: dict) -> str:
    source, rows = _stage_rows(ctx.bundle.report, ctx.unit)
    summary["stages"] = [r[0] for r in rows]
    return (_table(["stage", "Hausdorff mean (model units)", "Hausdorff max (model units)", "Hausdorff max (mm)",
                    "max / diagonal", "isometry error max"], rows, left=(0,))
            + f'<p class="note">from {html.escape(source)}</p>')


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
    from design.closest_point import ClosestPoint
    from fab.bundle_io import read_bundle, read_obj

    design_dir = pathlib.Path(design_dir)
    bundle = read_bundle(design_dir)
    if not (design_dir / "input.obj").is_file():
        raise FabError(f"{design_dir}: no input.obj; is this a bundle written by `fab design`?")
    Vin, Fin = read_obj(design_dir / "input.obj")
    Vf, Ff = read_obj(design_dir / "folded.obj")
    job_dir = pathlib.Path(job_dir) if job_dir else None
    job = _read_job(job_dir) if job_dir else None
    jr = _read_json(job_dir / "report.json", "job report") if job_dir and (job_dir / "report.json").is_file() else {}
    if job is not None:
        _check_job_hinges(bundle, job, job_dir)
    ctx = _Inputs(design_dir=design_dir, bundle=bundle, Vin=Vin, Fin=Fin, Vf=Vf, Ff=Ff,
                  tree=ClosestPoint(Vin * bundle.model_unit_mm, Fin), basis=view_basis(Vin, Fin), job_dir=job_dir,
                  job=job, job_report=jr, rows=job_hinge_rows(list(job.get("hinges") or []), jr) if job else None,
                  run_dir=pathlib.Path(run_dir) if run_dir else None, hinge_rows=hinge_rows, size=size)
    summary = {"design_dir": str(design_dir), "images": [], "absent": [], "sections": list(SECTIONS)}
    parts = [f"<section><h2>{html.escape(title)}</h2>{build(ctx, summary)}</section>"
             for title, build in _BUILDERS.items()]
    title = f"fab report: {design_dir.resolve().name}"
    head = _dl([("design bundle", str(design_dir)), ("job", str(job_dir) if job_dir else "-"),
                ("print run", str(run_dir) if run_dir else "-"), ("model unit", f"{bundle.model_unit_mm:g} mm"),
                ("input", f"{len(Vin)} vertices, {len(Fin)} faces"),
                ("software", bundle.report.get("software_version"))])
    page = (f'<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">'
            f'<meta http-equiv="Content-Security-Policy" content="{CSP}"><title>{html.escape(title)}</title>'
            f"<style>{CSS}</style></head><body><h1>{html.escape(title)}</h1>{head}{''.join(parts)}</body></html>")
    return page, summary


def _deg(x):
    return None if x is None else float(np.degrees(float(x))) + 0.0  # no -0
