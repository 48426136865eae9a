"""``fab inspect SCAN DESIGN_DIR [--json] [-o OUT_DIR]``: how close the folded part came to the design.

Aligns a 3D scan (mesh or point cloud, PLY/OBJ/STL) to the design's folded.obj by rigid registration and reports
Hausdorff mean and max, the RMS distance and the recovered transform, in millimetres; writes a heat map.
"""

from __future__ import annotations

import json

import numpy as np

from fab.arg_types import finite_float
from fab.pipeline import inspect_part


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


def run(args) -> int:
    r = inspect_part(args.scan, args.design_dir, args.out, args.scan_unit_mm, args.samples, force=args.force)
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
