"""Benchmark: all masks for a ~34k-face pattern at 3840x2160.

    PYTHONPATH=. python benchmarks/bench_masks.py [BUNDLE_DIR [--unit-mm MM]] [--printer examples/printer.yaml]
        [--faces 34000] [--policy clamp]

(the face_mask_bff bundle spans about 0.21 model units: ``--unit-mm 450`` makes it about 95 x 90 mm)

Without BUNDLE_DIR a planar pattern is synthesized: a triangulated grid over most of the build area, 80 % of its
hinges nearly flat (rigid) and 20 % folding 35-50 degrees either way (the paper's law then asks 0.4-1.9 mm).
Prints the time of each stage and, for reference, the same masks at other supersampling factors, and the measured
gap-width error over a sample of hinges.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import pathlib
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

from calibration import Calibration  # noqa: E402
from design.bundle import write_bundle_arrays  # noqa: E402
from design.topology import edge_runs, topology  # noqa: E402
from fab.bundle_io import read_bundle  # noqa: E402
from fab.masks import measure_gaps, render_layers  # noqa: E402
from fab.plan import make_plan  # noqa: E402
from fab.printer_profile import load_profile, profile_from_dict  # noqa: E402


def synth_bundle(path, n_faces=34000, size_mm=(176.0, 92.0), seed=0):
    """Write a planar grid pattern of about ``n_faces`` triangles with random hinge angles."""
    aspect = size_mm[0] / size_mm[1]
    ny = int(round(np.sqrt(n_faces / 2 / aspect)))
    nx = int(round(n_faces / 2 / ny))
    xs, ys = np.meshgrid(np.linspace(0, size_mm[0], nx + 1), np.linspace(0, size_mm[1], ny + 1))
    P = np.stack([xs.ravel(), ys.ravel()], 1)
    idx = np.arange((nx + 1) * (ny + 1)).reshape(ny + 1, nx + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    F = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    topo = topology(F, len(P))
    inner = np.flatnonzero(topo.EF[:, 1] >= 0)
    rng = np.random.default_rng(seed)
    ang = rng.uniform(-0.04, 0.04, len(inner))
    big = rng.random(len(inner)) < 0.2
    ang[big] = np.radians(rng.uniform(35, 50, big.sum())) * rng.choice([-1, 1], big.sum())
    V3 = np.zeros((len(P), 3))
    V3[:, :2] = P  # folded shape: not needed for mask timing; the flat sheet stands in
    write_bundle_arrays(path, P, F, V3, edge_runs(F, topo)[inner], ang)
    return len(F)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("bundle", nargs="?")
    ap.add_argument("--printer", default=str(pathlib.Path(__file__).resolve().parents[1] / "examples/printer.yaml"))
    ap.add_argument("--faces", type=int, default=34000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--unit-mm", type=float, help="override the bundle's units.model_unit_mm (size the pattern)")
    ap.add_argument("--policy", default="clamp", help="calibration policy for unreachable angles (default clamp)")
    args = ap.parse_args(argv)
    prof = load_profile(args.printer)
    with tempfile.TemporaryDirectory() as tmp:
        bdir = args.bundle
        if bdir is None:
            bdir = os.path.join(tmp, "synth")
            synth_bundle(bdir, args.faces)
        t = time.perf_counter()
        bundle = read_bundle(bdir)
        t_read = time.perf_counter() - t
        if args.unit_mm:
            k = args.unit_mm / bundle.model_unit_mm
            bundle = dataclasses.replace(bundle, pattern_mm=bundle.pattern_mm * k, folded_mm=bundle.folded_mm * k,
                                         model_unit_mm=args.unit_mm)
        cal = Calibration.paper_default()
        t = time.perf_counter()
        plan = make_plan(bundle, prof, cal, policy=args.policy)
        t_plan = time.perf_counter() - t
        g = plan.geometry
        pitch = (prof.pitch_x_mm, prof.pitch_y_mm)
        print(f"pattern: {len(bundle.faces)} faces, {len(bundle.hinge_v)} hinges "
              f"({int((plan.widths.n_px > 0).sum())} with a gap), {int(g.panel_ok.sum())} panels printed; "
              f"projector {prof.width_px}x{prof.height_px} at {pitch[0] * 1000:g} um; {os.cpu_count()} cores")
        print(f"read bundle {t_read:6.2f} s    make_plan (everything in memory) {t_plan:6.2f} s")
        for k, v in plan.report["timings"].items():
            print(f"  {k:14s} {v:6.2f}")
        print(f"{'supersample':>12s} {'4 masks (s)':>12s} {'per mask (s)':>13s}")
        for ss in (1, 2, 4, 8):
            best = np.inf
            for _ in range(args.repeat if ss <= 4 else 1):
                t = time.perf_counter()
                masks = render_layers(g, prof.width_px, prof.height_px, pitch, ss, prof.raw["flip_axis"])
                best = min(best, time.perf_counter() - t)
            mark = "  <- profile" if ss == prof.masks["supersample"] else ""
            print(f"{ss:12d} {best:12.2f} {best / 4:13.2f}{mark}")
            if ss == prof.masks["supersample"]:
                ref = masks
        import cv2

        t = time.perf_counter()
        for m in ref.values():
            cv2.imencode(".png", m, [cv2.IMWRITE_PNG_COMPRESSION, 3])
        print(f"PNG encode, 4 masks: {time.perf_counter() - t:.2f} s")
        gm = plan.report["gap_measurement"]
        if gm:
            print(f"gap width error over {gm['hinges_measured']} hinges: max {gm['error_px_max_abs']:.3f} px, "
                  f"rms {gm['error_px_rms']:.3f} px, mean {gm['error_px_mean']:+.3f} px")
        print("reference (issue 5): all masks for the 34k-face design at 3840x2160 'in a few seconds' on 2 cores")


if __name__ == "__main__":
    main()
