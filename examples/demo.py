"""`make demo`: the main job on a bundled example, end to end. Says where every output is."""

from __future__ import annotations

import pathlib
import sys
import time

from fab.cli import main

HERE = pathlib.Path(__file__).parent
OUT = pathlib.Path("demo-out")


def run() -> int:
    mesh = HERE / "meshes" / "cut_torus_inner_saddle.obj"
    # a print run is a record and is never overwritten: each demo prints into a run directory of its own
    run_dir = OUT / time.strftime("run-%Y%m%d-%H%M%S")
    steps = [
        # designed for the printer, at a 95 mm diagonal: the paper's law folds 0 or 31-179 degrees, so every hinge
        # is made rigid (its two faces one flat panel) or folds by a reachable angle, and every panel keeps
        # material beside its gaps (benchmarks/results_printable.md)
        ["design", str(mesh), "-o", str(OUT / "design"), "--printer", str(HERE / "printer.yaml"),
         "--unit-mm", "49.79", "--panel-mm", "9", "--force"],
        # the default policy refuses any hinge the calibration cannot fold: this design has none, and the job's
        # report shows the predicted print against the mesh
        ["plan", str(OUT / "design"), "--printer", str(HERE / "printer.yaml"), "-o", str(OUT / "job"), "--force"],
        # the whole job against the simulated printer (virtual clock), with some line noise on the wire
        ["print", str(OUT / "job"), "--sim", "--faults", "checksum:0.02,busy:0.05", "--seed", "1", "--yes",
         "--run-dir", str(run_dir)],
        ["report", str(OUT / "design"), "--job", str(OUT / "job"), "--run", str(run_dir),
         "-o", str(OUT / "report.html")],
    ]
    for argv in steps:
        print("$ fab " + " ".join(argv), flush=True)
        rc = main(argv)
        if rc:
            return rc
    print(f"\noutputs:\n  design bundle: {OUT / 'design'} (pattern.svg, preview.png, report.json)"
          f"\n  print job:     {OUT / 'job'} (job.yaml, masks/, cut.svg, cut.dxf, front.sl1, back.sl1, "
          f"contact_sheet.png, report.json)"
          f"\n  print run:     {run_dir} (journal.jsonl, run.log, serial.log, frames/, ledger.json)"
          f"\n  report:        {OUT / 'report.html'} (open it in a browser; no network needed: the predicted print "
          f"against the mesh, the pattern as printed, hinge statuses, masks in print order)")
    return 0


if __name__ == "__main__":
    sys.exit(run())
