"""Cut insertion benchmark: no cuts vs boundary cuts only (the prior practice) vs hybrid (interior, then both).

usage: PYTHONPATH=. python benchmarks/bench_cuts.py [MESH ...] [--out DIR] [--modes none,boundary,hybrid]

Modes: none, interior, hybrid, boundary (the baseline), boundary-unchecked (no undo of overlapping rounds), and
MODE@OTHER: MODE within the total cut length of the OTHER run listed before it (boundary@hybrid: the baseline
at hybrid's length; hybrid@boundary: hybrid at the baseline's).

MESH is a name in ../shared/meshes or a path. Prints one row per mesh and stage: Hausdorff mean and max (relative
to the bounding-box diagonal, %), cuts, total cut length (model units and relative), time, isometry, overlap,
flipped faces, and where the time went. The uncut design is computed once per mesh and shared by the modes (its
time is added to each mode's row). With --out, each mode's bundle is written to DIR/MESH-MODE for
../shared/tools/check_design.py.
"""

from __future__ import annotations

import argparse
import json
import pickle
import pathlib
import sys
import time

from design.intake import load_mesh
from design.kirigami import CutParameters, design_kirigami
from design.optimize import DesignParameters, design_surface

MESHES = pathlib.Path(__file__).resolve().parents[2] / "shared" / "meshes"
DEFAULT = ["face_mask_bff", "head_open_f10000", "hemisphere_open", "cut_torus_inner_saddle", "cut_sphere_cap"]


def _progress(stage, fraction, message):
    if stage in ("cuts", "measuring", "flattening"):
        print(f"[{time.strftime('%H:%M:%S')}] {stage}: {message}", file=sys.stderr, flush=True)


def rows_for(name: str, modes, out, cache=None, extra=None):
    path = pathlib.Path(name) if pathlib.Path(name).exists() else MESHES / f"{name}.obj"
    mesh, intake = load_mesh(path)
    params = DesignParameters()
    t = time.perf_counter()
    cached = pathlib.Path(cache) / f"{path.stem}-base.pickle" if cache else None
    if cached is not None and cached.exists():
        base, t_base = pickle.loads(cached.read_bytes())
    else:
        base = design_surface(mesh, params, progress=_progress)
        t_base = time.perf_counter() - t
        if cached is not None:
            cached.parent.mkdir(parents=True, exist_ok=True)
            cached.write_bytes(pickle.dumps((base, t_base)))
    lengths = {}  # total cut length of each mode run so far, model units
    for mode in modes:
        t = time.perf_counter()
        # "boundary-unchecked": boundary cuts only and no undo of overlapping rounds (what the prior practice does);
        # "MODE@OTHER": MODE within the total cut length the OTHER run before it took (equal length)
        kw = dict(extra or {})
        kind, _, budget = mode.partition("@")
        if budget:
            if budget not in lengths:
                raise SystemExit(f"mode {mode}: run {budget} before it (--modes ...,{budget},{mode})")
            kw["max_cut_length"] = max(lengths[budget], 1e-12 * mesh.bbox_diagonal)
        cut = CutParameters(mode=kind.split("-")[0], undo_overlaps=not kind.endswith("-unchecked"), **kw) \
            if mode != "none" else None
        d = base if mode == "none" else design_kirigami(mesh, params, cut, base=base, progress=_progress)
        elapsed = t_base + time.perf_counter() - t
        f = d.metrics["final"]
        length = sum(c["length"] for c in d.cuts)
        lengths[mode] = length
        tm = d.timings
        rounds = d.iterations.get("cut_rounds", [])
        screened = [r["solve"] for r in rounds if r.get("solve", {}).get("method") == "screened"]
        exact = [r["solve"] for r in rounds if r.get("solve") and r["solve"].get("method") != "screened"]
        where = (f"base {t_base:.0f}s (inner {tm.get('inner_loop_s', 0):.0f}, exact {tm.get('exact_M1_s', 0):.0f}"
                 f"+{tm.get('exact_final_s', 0):.0f}), cut solves {tm.get('cut_solve_s', 0):.0f}s "
                 f"({len(screened)} screened {sum(r['solve_s'] for r in screened):.0f}s, {len(exact)} exactified "
                 f"{sum(r['solve_s'] for r in exact):.0f}s: joint {sum(r.get('joint_s', 0) for r in exact):.0f}s), "
                 f"checks {tm.get('cut_check_s', 0):.0f}s, search {tm.get('cut_search_s', 0):.1f}s, "
                 f"polish {tm.get('polish_s', 0):.0f}s")
        stages = d.stages if mode != "none" else []
        for s in stages[2:-1]:
            yield dict(mesh=name, mode=mode, stage=s["name"], h_mean=s["hausdorff_mean_rel"],
                       h_max=s["hausdorff_max_rel"], cuts=s["cuts"], length=s["cut_length"],
                       length_rel=s["cut_length"] / mesh.bbox_diagonal, time=None, iso=s["iso_rel_max"],
                       overlap=None, flipped=None, where="")
        yield dict(mesh=name, mode=mode, stage=stages[-1]["name"] if stages else "shape optimization",
                   h_mean=f["hausdorff_mean_rel"], h_max=f["hausdorff_max_rel"], cuts=len(d.cuts), length=length,
                   length_rel=length / mesh.bbox_diagonal, time=elapsed, iso=f["iso_rel_max"],
                   overlap=f.get("overlap_area", 0.0), flipped=f["flipped_faces"], where=where)
        if out:
            from design.bundle import write_bundle
            from fab.design_report import design_report

            write_bundle(pathlib.Path(out) / f"{path.stem}-{mode}", d, design_report(d, intake, 1.0, elapsed),
                         force=True)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("meshes", nargs="*", default=DEFAULT)
    ap.add_argument("--modes", default="none,boundary,hybrid")
    ap.add_argument("--out")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--cache", help="keep each mesh's uncut design here (pickle) and reuse it")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a design.kirigami.CutParameters field, e.g. cuts_per_round=8, time_budget_s=120 or "
                         "glue_slits=false")
    a = ap.parse_args(argv)
    extra = {}
    for kv in a.set:
        k, v = kv.split("=", 1)
        extra[k] = (v.lower() == "true") if v.lower() in ("true", "false") else int(v) if v.isdigit() else float(v)
    head = (f"{'mesh':24s} {'mode':18s} {'stage':28s} {'H mean %':>9s} {'H max %':>8s} {'cuts':>5s} "
            f"{'length':>9s} {'len/diag':>8s} {'time s':>7s} {'isometry':>8s} {'overlap':>8s} {'flip':>4s}  where")
    print(head, flush=True)
    for name in a.meshes:
        for r in rows_for(name, a.modes.split(","), a.out, a.cache, extra):
            if a.json:
                print(json.dumps(r), file=sys.stderr)
            tm = f"{r['time']:7.1f}" if r["time"] is not None else f"{'':7s}"
            ov = f"{r['overlap']:8.2g}" if r["overlap"] is not None else f"{'':8s}"
            fl = f"{r['flipped']:4d}" if r["flipped"] is not None else f"{'':4s}"
            print(f"{r['mesh']:24s} {r['mode']:18s} {r['stage']:28s} {100 * r['h_mean']:9.3f} {100 * r['h_max']:8.3f} "
                  f"{r['cuts']:5d} {r['length']:9.4g} {r['length_rel']:8.3f} {tm} {r['iso']:8.1e} {ov} {fl}  "
                  f"{r['where']}", flush=True)


if __name__ == "__main__":
    main()
