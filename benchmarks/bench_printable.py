"""Designing for the printer against today's geometric pipeline, in one run: error of the part printed, and time.

    python -m benchmarks.bench_printable [--cuts none,hybrid] [--panel-mm auto] [--no-reference] [--stages]
                                         [MESH ...]

Each mesh of ../shared/meshes is scaled to a 95 mm bounding-box diagonal and made twice, each step in a process
of its own (the fab command line):

- the reference, today's geometric pipeline: `fab design --cuts MODE`, then `fab plan --policy rigid` (the
  default policy refuses these designs; where rigid cannot plan it, clamp);
- the printable design: `fab design --printer examples/printer.yaml --panel-mm P --cuts MODE`, then `fab plan`
  with the default policy.

Both are measured by ../shared/tools/check_printed.py (the design's folded shape and the job's predicted print
against the mesh given, mean and max in % of its diagonal), which shares no code with the project. The table
gives each pair side by side, the printable plan's unreachable hinges and vanished panels, and the printable
design's time over the reference design's (the same run, the same machine; run it with nothing else running).

``--stages``: after the timed runs, the paper's four stages (before optimization, shape optimization, interior
cuts, both) of each mesh at the panel size its hybrid printable design kept (`fab design --printer --panel-mm P
--cuts hybrid --stages`, design.printable_stages): each stage's exact pair and its predicted print against the
mesh given, as design.printable_stages measures them (not check_printed: these designs are not planned).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
PRINTER = ROOT / "examples" / "printer.yaml"
DEFAULT = ["face_mask_mediapipe", "cut_sphere_cap", "hemisphere_open", "cut_torus_inner_saddle", "face_mask_bff"]
DIAGONAL_MM = 95.0


def fab(*argv) -> tuple[int, float, str]:
    """Run ``fab ARGV`` in a process of its own: exit code, wall time (s), the last line of stderr."""
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "fab", *map(str, argv)], cwd=ROOT, capture_output=True, text=True)
    lines = [ln for ln in p.stderr.strip().splitlines() if ln.strip()]
    return p.returncode, time.perf_counter() - t0, lines[-1] if lines else ""


def checked(mesh: pathlib.Path, unit_mm: float, design: pathlib.Path, job: pathlib.Path) -> dict:
    p = subprocess.run([sys.executable, str(SHARED / "tools" / "check_printed.py"), str(mesh), repr(unit_mm),
                        str(design), str(job)], capture_output=True, text=True, check=True)
    return json.loads(p.stdout.strip().splitlines()[-1])


def unit_for(mesh: pathlib.Path) -> float:
    import trimesh

    m = trimesh.load(mesh, process=False, force="mesh")
    return DIAGONAL_MM / float(np.linalg.norm(np.ptp(np.asarray(m.vertices), axis=0)))


def one(mesh: pathlib.Path, cuts: str, panel: str, work: pathlib.Path, reference: bool) -> dict:
    unit = unit_for(mesh)
    row = {"mesh": mesh.stem, "cuts": cuts}
    for kind in (("reference", "printable") if reference else ("printable",)):
        d, j = work / f"{mesh.stem}-{cuts}-{kind}", work / f"{mesh.stem}-{cuts}-{kind}-job"
        extra = ["--printer", PRINTER, "--panel-mm", panel] if kind == "printable" else []
        rc, t, last = fab("design", mesh, "-o", d, "--unit-mm", repr(unit), "--cuts", cuts, "--force", "-q", *extra)
        out = {"design_s": t}
        if rc:
            out["outcome"] = last
            row[kind] = out
            continue
        policies = ["error"] if kind == "printable" else ["rigid", "clamp"]
        for policy in policies:
            rc, _, last = fab("plan", d, "--printer", PRINTER, "--policy", policy, "-o", j, "--force", "-q")
            if rc == 0:
                out["policy"] = policy
                break
        if rc:
            out["outcome"] = f"no plan: {last}"
            row[kind] = out
            continue
        rep = json.loads((j / "report.json").read_text())
        out.update(checked(mesh, unit, d, j), outcome="planned", unreachable=len(rep["hinges"]["unreachable"]),
                   vanished=rep["panels_vanished"], hinges=rep["hinges"]["count"], rigid=rep["hinges"]["rigid"])
        if kind == "printable":
            pr = json.loads((d / "report.json").read_text())["printable"]
            out["panel_mm"] = pr["parameters"]["panel_edge_mm"]
        row[kind] = out
    return row


def figures(r: dict | None) -> str:
    if not r:
        return "-"
    if r.get("outcome") != "planned":
        return r.get("outcome", "-")[:60]
    return (f"{100 * r['design_mean_rel']:.2f} / {100 * r['design_max_rel']:.1f} | "
            f"{100 * r['printed_mean_rel']:.2f} / {100 * r['printed_max_rel']:.1f}")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("meshes", nargs="*", default=DEFAULT)
    ap.add_argument("--cuts", default="none,hybrid")
    ap.add_argument("--panel-mm", default="auto")
    ap.add_argument("--no-reference", action="store_true", help="the printable designs only")
    ap.add_argument("--stages", action="store_true", help="then the four stages at each hybrid design's panel size")
    args = ap.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.meshes:
            mesh = pathlib.Path(name) if name.endswith(".obj") else SHARED / "meshes" / f"{name}.obj"
            for cuts in args.cuts.split(","):
                row = one(mesh, cuts, args.panel_mm, pathlib.Path(tmp), not args.no_reference)
                rows.append(row)
                print(json.dumps(row), flush=True)
    print("\n| mesh | cuts | today: design / print (mean / max %) | printable: design / print | panel mm | "
          "unreachable | vanished | time / today's |")
    print("|---|---|---|---|---:|---:|---:|---:|")
    for row in rows:
        ref, new = row.get("reference"), row["printable"]
        ratio = f"{new['design_s'] / ref['design_s']:.2f}" if ref else "-"
        ok = new.get("outcome") == "planned"
        print(f"| {row['mesh']} | {row['cuts']} | {figures(ref)} | {figures(new)} | "
              f"{new.get('panel_mm', '-') if ok else '-'} | {new.get('unreachable', '-')} | "
              f"{new.get('vanished', '-')} | {ratio} ({new['design_s']:.0f} s) |")
    if args.stages:
        stage_table(rows)


def stage_table(rows: list[dict]) -> None:
    """The four stages of each mesh at its hybrid printable design's panel size (module docstring)."""
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        for row in rows:
            new = row["printable"]
            if row["cuts"] != "hybrid" or new.get("outcome") != "planned":
                continue
            mesh = SHARED / "meshes" / f"{row['mesh']}.obj"
            d = pathlib.Path(tmp) / row["mesh"]
            rc, t, last = fab("design", mesh, "-o", d, "--unit-mm", repr(unit_for(mesh)), "--cuts", "hybrid", "-q",
                              "--printer", PRINTER, "--panel-mm", repr(new["panel_mm"]), "--stages")
            if rc:
                print(f"{row['mesh']}: stages failed: {last}", flush=True)
                continue
            stages = json.loads((d / "report.json").read_text())["printable"]["stages"]
            print(json.dumps({"mesh": row["mesh"], "seconds": t, "stages": stages}), flush=True)
            out.append((row["mesh"], new["panel_mm"], stages))
    print("\n| mesh | panel mm | stage | cuts | exact pair (mean / max %) | printable design | predicted print | "
          "folding hinges |")
    print("|---|---:|---|---:|---|---|---|---:|")
    pct = lambda f: f"{100 * f['mean_rel']:.2f} / {100 * f['max_rel']:.1f}"  # noqa: E731
    for mesh, panel, stages in out:
        for s in stages:
            if s["outcome"] != "printable":
                print(f"| {mesh} | {panel:g} | {s['name']} | {s['cuts']} | {pct(s['exact'])} | "
                      f"{s['outcome'][:50]} | | |")
                continue
            same = f" (as {s['same_as']})" if s.get("same_as") else ""
            print(f"| {mesh} | {panel:g} | {s['name']}{same} | {s['cuts']} | {pct(s['exact'])} | "
                  f"{pct(s['printable'])} | {pct(s['predicted'])} | {s['folding_hinges']} |")


if __name__ == "__main__":
    main()
