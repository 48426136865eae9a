"""What the report page reads besides the design bundle: a job's job.yaml and report.json, a print run's journal,
and the hinge rows and mask order it shows them in.
"""

from __future__ import annotations

import pathlib
from dataclasses import dataclass

from fab.errors import FabError


def read_json(path: pathlib.Path, what: str = "report") -> dict:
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
    info = read_json(rj, "run description") if rj.exists() else {}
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


def read_job(job_dir: pathlib.Path) -> dict:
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



def check_job_hinges(bundle, job: dict, job_dir: pathlib.Path) -> None:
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
