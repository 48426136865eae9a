"""`make demo`: the main job on a bundled example, end to end. Says where every output is."""

from __future__ import annotations

import pathlib
import sys

from fab.cli import main

HERE = pathlib.Path(__file__).parent
OUT = pathlib.Path("demo-out")


def run() -> int:
    mesh = HERE / "meshes" / "cut_torus_inner_saddle.obj"
    steps = [["design", str(mesh), "-o", str(OUT / "design")]]
    for argv in steps:
        print("$ fab " + " ".join(argv), flush=True)
        rc = main(argv)
        if rc:
            return rc
    print(f"\noutputs:\n  design bundle: {OUT / 'design'} (pattern.svg, preview.png, report.json)")
    return 0


if __name__ == "__main__":
    sys.exit(run())
