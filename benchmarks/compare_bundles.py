"""Compare two sets of design bundles: the same designs, or where they differ.

    python -m benchmarks.compare_bundles REF_DIR NEW_DIR [--rel-tol 1e-9]

REF_DIR and NEW_DIR hold one bundle per subfolder (``fab design MESH -o REF_DIR/NAME``), made by two versions of
the code from the same meshes and options (with ``FAB_SERIAL=1`` for both, so that M^(1)'s exactification does
not race the optimum's: design.background). For each bundle of REF_DIR it prints whether report.json's
``metrics`` and ``stages`` agree to ``--rel-tol`` (relative), whether the cuts and hinges.csv are identical, and
the largest vertex difference of folded.obj and pattern.obj; then every figure that differs. Exit 0 when every
bundle is the same, 1 otherwise. A refactoring that keeps the designs shows 0 everywhere.
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import sys

import numpy as np


def _leaves(obj, prefix=""):
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _leaves(v, f"{prefix}.{k}")
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _leaves(v, f"{prefix}[{i}]")
    else:
        yield prefix, obj


def compare_trees(a, b, rel_tol: float) -> tuple[list[str], float]:
    """Differences between two JSON trees (numbers within ``rel_tol`` agree), and the largest relative one."""
    la, lb = dict(_leaves(a)), dict(_leaves(b))
    out = [f"{k}: only in the reference" for k in sorted(set(la) - set(lb))]
    out += [f"{k}: only in the new one" for k in sorted(set(lb) - set(la))]
    worst = 0.0
    for k in sorted(set(la) & set(lb)):
        x, y = la[k], lb[k]
        numbers = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (x, y))
        if numbers:
            d = abs(x - y) / max(abs(x), abs(y), 1e-300)
            worst = max(worst, d if x != y else 0.0)
            if d > rel_tol and abs(x - y) > 1e-15:
                out.append(f"{k}: {x!r} -> {y!r}")
        elif x != y:
            out.append(f"{k}: {x!r} -> {y!r}")
    return out, worst


def obj_difference(a: pathlib.Path, b: pathlib.Path) -> float:
    """Largest coordinate difference of two OBJ files with the same faces (infinite if the faces differ)."""
    def read(p):
        lines = p.read_text().splitlines()
        V = np.array([[float(t) for t in ln.split()[1:4]] for ln in lines if ln.startswith("v ")]).reshape(-1, 3)
        return V, [ln for ln in lines if ln.startswith("f ")]

    (A, FA), (B, FB) = read(a), read(b)
    if A.shape != B.shape or FA != FB:
        return math.inf
    return float(np.abs(A - B).max()) if len(A) else 0.0


def compare_bundle(ref: pathlib.Path, new: pathlib.Path, rel_tol: float) -> tuple[bool, str, list[str]]:
    R = json.loads((ref / "report.json").read_text())
    N = json.loads((new / "report.json").read_text())
    bad_m, worst_m = compare_trees(R["metrics"], N["metrics"], rel_tol)
    bad_s, worst_s = compare_trees(R.get("stages") or [], N.get("stages") or [], rel_tol)
    cuts = R.get("cuts") == N.get("cuts")
    hinges = (ref / "hinges.csv").read_bytes() == (new / "hinges.csv").read_bytes()
    folded = obj_difference(ref / "folded.obj", new / "folded.obj")
    pattern = obj_difference(ref / "pattern.obj", new / "pattern.obj")
    same = not bad_m and not bad_s and cuts and hinges
    f = N["metrics"]["final"]
    line = (f"{'same' if same else 'DIFFERENT'}  H mean {100 * f['hausdorff_mean_rel']:.4f} %  "
            f"cuts {len(N.get('cuts') or [])} {'=' if cuts else '!='}  metrics rel {worst_m:.1e}  "
            f"stages rel {worst_s:.1e}  hinges.csv {'=' if hinges else '!='}  folded.obj |d| {folded:.1e}  "
            f"pattern.obj |d| {pattern:.1e}")
    return same, line, bad_m + bad_s


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("ref", type=pathlib.Path)
    ap.add_argument("new", type=pathlib.Path)
    ap.add_argument("--rel-tol", type=float, default=1e-9)
    args = ap.parse_args(argv)
    names = sorted(p.name for p in args.ref.iterdir() if (p / "report.json").exists())
    all_same = True
    for name in names:
        if not (args.new / name / "report.json").exists():
            print(f"{name:40s} missing in {args.new}")
            all_same = False
            continue
        same, line, diffs = compare_bundle(args.ref / name, args.new / name, args.rel_tol)
        all_same &= same
        print(f"{name:40s} {line}")
        for d in diffs[:10]:
            print(f"    {d}")
    return 0 if all_same else 1


if __name__ == "__main__":
    sys.exit(main())
