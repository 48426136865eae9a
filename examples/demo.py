"""`make demo`: the main job on a bundled example, end to end. Says where every output is."""

from __future__ import annotations

import pathlib
import sys

from fab.cli import main

HERE = pathlib.Path(__file__).parent
OUT = pathlib.Path("demo-out")


def run() -> int:
    mesh = HERE / "meshes" / "cut_torus_inner_saddle.obj"
    steps = [
        ["design", str(mesh), "-o", str(OUT / "design"), "--unit-mm", "40", "--cuts", "hybrid"],
        # the paper's law cannot fold less than 26 degrees: small folds are printed rigid, and the job's report
        # shows the predicted as-printed shape that results
        ["plan", str(OUT / "design"), "--printer", str(HERE / "printer.yaml"), "--policy", "rigid",
         "-o", str(OUT / "job"), "--force"],
        # the whole job against the simulated printer (virtual clock), with some line noise on the wire
        ["print", str(OUT / "job"), "--sim", "--faults", "checksum:0.02,busy:0.05", "--seed", "1", "--yes",
         "--run-dir", str(OUT / "run")],
        ["report", str(OUT / "design"), "--job", str(OUT / "job"), "--run", str(OUT / "run"),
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
          f"\n  print run:     {OUT / 'run'} (journal.jsonl, run.log, serial.log, frames/, ledger.json)"
          f"\n  report:        {OUT / 'report.html'} (open it in a browser; no network needed)")
    return 0


if __name__ == "__main__":
    sys.exit(run())
