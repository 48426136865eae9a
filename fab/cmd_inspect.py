"""``fab inspect SCAN DESIGN_DIR [--json] [-o OUT_DIR]``: how close the folded part came to the design.

Aligns a 3D scan (mesh or point cloud, PLY/OBJ/STL) to the design's folded.obj by rigid registration and reports
Hausdorff mean and max, the RMS distance and the recovered transform, in millimetres; writes a heat map.
"""

from __future__ import annotations

import json
import pathlib

import numpy as np


def add_parser(sub) -> None:
    p = sub.add_parser("inspect", help="align a 3D scan of the folded part to the design and measure it",
                       description=__doc__.split("\n\n")[1])
    p.add_argument("scan", metavar="SCAN", help="the scan: a mesh or point cloud (PLY, OBJ, STL)")
    p.add_argument("design_dir", metavar="DESIGN_DIR", help="the design bundle the part was printed from")
    p.add_argument("-o", "--out", metavar="OUT_DIR", help="write inspect.json, heatmap.png, aligned_scan.ply here")
    p.add_argument("--scan-unit-mm", type=float, default=1.0, metavar="MM",
                   help="size of one scan unit in millimetres (default 1: the scan is in mm)")
    p.add_argument("--samples", type=int, default=20000, help="design surface samples for the distances")
    p.add_argument("--json", action="store_true", help="print the figures as JSON on stdout")
    p.set_defaults(run=run)


def inspect_to_dir(scan_path, design_dir, out=None, scan_unit_mm: float = 1.0, samples: int = 20000) -> dict:
    """Everything ``fab inspect`` does; returns the report (and writes OUT_DIR when given).

    Raises
    ------
    FabError
        A missing or unreadable scan or bundle, a non-positive unit.
    """
    from fab.bundle_io import read_bundle
    from fab.errors import FabError
    from fab.inspect_scan import inspect, load_scan, write_heatmap_png

    if not scan_unit_mm > 0:
        raise FabError(f"--scan-unit-mm must be positive, got {scan_unit_mm}")
    if samples < 100:
        raise FabError(f"--samples must be at least 100, got {samples}")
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
        out.mkdir(parents=True, exist_ok=True)
        report["heatmap_max_mm"] = write_heatmap_png(out / "heatmap.png", Vd, Fd, d_face)
        X = scan.points @ reg.R.T + reg.t
        geom = trimesh.Trimesh(X, scan.faces, process=False) if scan.is_mesh else trimesh.PointCloud(X)
        geom.export(str(out / "aligned_scan.ply"))
        report["files"] = {"heatmap": str(out / "heatmap.png"), "aligned_scan": str(out / "aligned_scan.ply"),
                           "report": str(out / "inspect.json")}
        (out / "inspect.json").write_text(json.dumps(report, indent=1))
    return report


def run(args) -> int:
    r = inspect_to_dir(args.scan, args.design_dir, args.out, args.scan_unit_mm, args.samples)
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
