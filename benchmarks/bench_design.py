"""`fab design` time and memory against size, and where the time goes.

    python -m benchmarks.bench_design [--max-faces N] [MESH ...]

Default: meshes of about 1k, 10k, 34k and 200k faces from ../shared/meshes. Each runs in its own process so the
peak resident memory is that mesh's. The paper's Table 1 is the reference: 41 faces in 0.86 s, 884 in 7.06 s (an
i7-4790, C++); the targets here are under 0.5 s of solver time below 1k faces and under 60 s and 4 GB at 200k.
A mesh above the face budget (`fab design --max-faces`, the same default) is simplified first, as fab design
does; "faces" is then the size designed, and the Hausdorff figures are against the mesh given. The total time
counts the simplification.
"""

from __future__ import annotations

import json
import pathlib
import resource
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "meshes"
DEFAULT = ["face_mask_mediapipe", "cut_sphere_cap", "disk_flat", "head_open_f10000", "face_mask_bff",
           "sub_mountain_loop1"]
PAPER = {"Face (paper)": (41, 0.86), "Wave (paper)": (884, 7.06)}


def one(path: str, max_faces: int) -> dict:
    from design.hausdorff import hausdorff
    from design.intake import load_mesh
    from design.optimize import design_surface
    from design.simplify import simplify

    t0 = time.perf_counter()
    mesh, _ = load_mesh(path)
    given = mesh
    t1 = time.perf_counter()
    if max_faces and len(mesh.F) > max_faces:
        mesh, _ = simplify(mesh, max_faces)
    d = design_surface(mesh)
    t2 = time.perf_counter()
    f = d.metrics["final"]
    final_mean, m1_mean = f["hausdorff_mean_rel"], d.metrics["M1"]["hausdorff_mean_rel"]
    if mesh is not given:
        final_mean = hausdorff(d.X, d.F, given.V, given.F).mean_rel
        m1_mean = hausdorff(*d.shapes["M1"], given.V, given.F).mean_rel
    return dict(faces=len(mesh.F), input_faces=len(given.F), load_s=t1 - t0, total_s=t2 - t1, timings=d.timings,
                solver_s=d.timings["solver_s"], in_background=d.iterations["exact_M1_in_background"],
                iso_rel_max=f["iso_rel_max"], hausdorff_mean_rel=final_mean,
                m1_mean_rel=m1_mean, method=d.iterations["exact_final"]["method"],
                rounds=d.iterations["inner_rounds"],
                # this process's peak plus that of the child that made M1 exact alongside it (forked: the pages they
                # share are counted twice, so this bounds the machine's peak from above)
                peak_rss_mb=(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
                             + resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss) / 1024)


def main(argv=None) -> None:
    from fab.pipeline import DEFAULT_MAX_FACES

    argv = sys.argv[1:] if argv is None else argv
    max_faces = DEFAULT_MAX_FACES
    if argv[:1] == ["--max-faces"]:
        max_faces, argv = int(argv[1]), argv[2:]
    if argv and argv[0] == "--one":
        print(json.dumps(one(argv[1], max_faces)))
        return
    names = argv or DEFAULT
    print(f"{'mesh':32s}{'faces':>8s}{'solver s':>10s}{'total s':>9s}{'peak MB':>9s}{'iso max':>9s}"
          f"{'H mean %':>9s}{'M1 %':>8s}  where the time goes")
    for label, (faces, secs) in PAPER.items():
        print(f"{label:32s}{faces:8d}{secs:10.2f}{'':9s}{'':9s}{'':9s}{'':9s}{'':8s}  C++, i7-4790 (reference)")
    for name in names:
        path = name if name.endswith(".obj") else str(SHARED / f"{name}.obj")
        out = subprocess.run([sys.executable, "-m", "benchmarks.bench_design", "--max-faces", str(max_faces),
                              "--one", path], cwd=ROOT,
                             capture_output=True, text=True)
        if out.returncode:
            print(f"{name:32s} failed: {out.stderr.strip().splitlines()[-1] if out.stderr else out.returncode}")
            continue
        r = json.loads(out.stdout.strip().splitlines()[-1])
        where = ", ".join(f"{k[:-2]} {v:.1f}" for k, v in r["timings"].items())
        label = pathlib.Path(path).stem + (f" ({r['input_faces'] // 1000}k given)" if r["input_faces"] > r["faces"]
                                           else "")
        print(f"{label:32s}{r['faces']:8d}{r['solver_s']:10.2f}{r['total_s']:9.2f}"
              f"{r['peak_rss_mb']:9.0f}{r['iso_rel_max']:9.1e}{100 * r['hausdorff_mean_rel']:9.3f}"
              f"{100 * r['m1_mean_rel']:8.3f}  {where}")


if __name__ == "__main__":
    main()
