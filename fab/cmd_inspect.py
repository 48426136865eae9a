"""``fab inspect SCAN DESIGN_DIR [--json] [-o OUT_DIR]``: how close the folded part came to the design.

Aligns a 3D scan (mesh or point cloud, PLY/OBJ/STL) to the design's folded.obj by rigid registration and reports
Hausdorff mean and max, the RMS distance and the recovered transform, in millimetres; writes a heat map.
"""

from __future__ import annotations

import json
import pathlib

import numpy as np

from fab.arg_types import finite_float


def add_parser(sub) -> None:
    p = sub.add_parser("inspect", help="align a 3D scan of the folded part to the design and measure it",
                       description=__doc__.split("\n\n")[1])
    p.add_argument("scan", metavar="SCAN", help="the scan: a mesh or point cloud (PLY, OBJ, STL)")
    p.add_argument("design_dir", metavar="DESIGN_DIR", help="the design bundle the part was printed from")
    p.add_argument("-o", "--out", metavar="OUT_DIR", help="write inspect.json, heatmap.png, aligned_scan.ply here "
                                                          "(a new or empty folder, or with --force an earlier one)")
    p.add_argument("--force", action="store_true", help="replace the output of an earlier fab inspect at OUT_DIR")
    p.add_argument("--scan-unit-mm", type=finite_float, default=1.0, metavar="MM",
                   help="size of one scan unit in millimetres (default 1: the scan is in mm)")
    p.add_argument("--samples", type=int, default=20000, help="design surface samples for the distances")
    p.add_argument("--json", action="store_true", help="print the figures as JSON on stdout")
    p.set_defaults(run=run)


OUT_FILES = {"heatmap": "heatmap.png", "aligned_scan": "aligned_scan.ply", "report": "inspect.json"}


def is_inspect_dir(path) -> bool:
    """Whether ``path`` is a folder written by :func:`inspect_to_dir`: its inspect.json, and no other files."""
    path = pathlib.Path(path)
    try:
        names = {p.name for p in path.iterdir()}
        report = json.loads((path / "inspect.json").read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):
        return False
    return isinstance(report, dict) and "registration" in report and names <= set(OUT_FILES.values())


def inspect_to_dir(scan_path, design_dir, out=None, scan_unit_mm: float = 1.0, samples: int = 20000,
                   force: bool = False) -> dict:
    """Everything ``fab inspect`` does; returns the report (and writes OUT_DIR when given, atomically: a
    new or empty folder, or with ``force`` the output of an earlier inspect; nothing else is replaced).

    Raises
    ------
    FabError
        A missing or unreadable scan or bundle, a non-positive unit, an OUT_DIR that may not be replaced.
    """
    from design.atomic import atomic_directory, check_replaceable
    from fab.bundle_io import read_bundle
    from fab.errors import FabError
    from fab.inspect_scan import inspect, load_scan, write_heatmap_png

    if not scan_unit_mm > 0:
        raise FabError(f"--scan-unit-mm must be positive, got {scan_unit_mm}")
    if samples < 100:
        raise FabError(f"--samples must be at least 100, got {samples}")
    if out:
        check_replaceable(out, force=force, is_own=is_inspect_dir, what="the output of fab inspect",
                          keep=[scan_path, design_dir], error=FabError)
    bundle = read_bundle(design_dir)
    scan = load_scan(scan_path, scan_unit_mm)
    Vd, Fd = bundle.folded_mm, bundle.faces
    used = np.unique(Fd)
    remap = np.full(len(Vd), -1)
    remap[used] = np.arange(len(used))
    Vd, Fd = Vd[used], remap[Fd]
    report, reg, d_face = inspect(scan, Vd, Fd, samples=samples)
    report["design_dir"] = str(design_dir)
    if out:
        import trimesh

        out = pathlib.Path(out)
        with atomic_directory(out) as tmp:
            report["heatmap_max_mm"] = write_heatmap_png(tmp / OUT_FILES["heatmap"], Vd, Fd, d_face)
            X = scan.points @ reg.R.T + reg.t
            geom = trimesh.Trimesh(X, scan.faces, process=False) if scan.is_mesh else trimesh.PointCloud(X)
            geom.export(str(tmp / OUT_FILES["aligned_scan"]))
            report["files"] = {k: str(out / name) for k, name in OUT_FILES.items()}
            (tmp / OUT_FILES["report"]).write_text(json.dumps(report, indent=1))
    return report


def run(args) -> int:
    r = inspect_to_dir(args.scan, args.design_dir, args.out, args.scan_unit_mm, args.samples, force=args.force)
    if args.json:
        print(json.dumps(r))
        return 0
    g = r["registration"]
    print(f"{args.scan} ({r['scan_kind']}, {r['scan_points']} points) against {args.design_dir}:")
    print(f"  Hausdorff mean {r['hausdorff_mean_mm']:.4g} mm, max {r['hausdorff_max_mm']:.4g} mm "
          f"({100 * r['hausdorff_max_rel']:.3f} % of the diagonal); {r['hausdorff']}")
    print(f"  RMS scan to design {r['rms_mm']:.4g} mm")
    print(f"  aligned by turning the scan {g['rotation_deg']:.2f} deg and moving it "
          f"{np.linalg.norm(g['translation_mm']):.4g} mm (start: {g['start']}, {g['iterations']} ICP steps)")
    print("  scan -> design transform (mm):")
    for row in g["scan_to_design"]:
        print("    " + " ".join(f"{x:11.6f}" for x in row))
    for k, v in r.get("files", {}).items():
        print(f"  {k}: {v}")
    return 0
