"""Flattening step time per iteration: design.flatten against libigl's ARAP parameterization, same mesh, same run.

    python -m benchmarks.bench_flatten [MESH] [--iterations N]

Default mesh: ../shared/meshes/sub_mountain_loop1.obj (202k faces). libigl is a dependency of the project (for
closest points), so the reference is always available. Both start from the same LSCM; libigl's data.max_iter is
set to 1 and arap_solve is called repeatedly so each call is one local/global iteration, as ours is. Factorization
is reported separately from the per-iteration time.
"""

from __future__ import annotations

import argparse
import pathlib
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
DEFAULT = ROOT.parent / "shared" / "meshes" / "sub_mountain_loop1.obj"


def main(argv=None) -> None:
    import igl

    from design.flatten import Flattener
    from design.intake import load_mesh
    from design.lscm import lscm

    ap = argparse.ArgumentParser()
    ap.add_argument("mesh", nargs="?", default=str(DEFAULT))
    ap.add_argument("--iterations", type=int, default=10)
    a = ap.parse_args(argv)
    mesh, _ = load_mesh(a.mesh)
    V, F = mesh.V, mesh.F
    print(f"mesh {pathlib.Path(a.mesh).name}: {len(V)} vertices, {len(F)} faces; {a.iterations} iterations each")
    t = time.perf_counter()
    P0 = lscm(V, F)
    print(f"LSCM (ours)                 {time.perf_counter() - t:8.3f} s")

    t = time.perf_counter()
    fl = Flattener(V, F)
    ours_factor = time.perf_counter() - t
    P = P0.copy()
    t = time.perf_counter()
    for _ in range(a.iterations):
        P, _ = fl.step(P)
    ours_iter = (time.perf_counter() - t) / a.iterations
    e_ours = fl.energy(P)

    data = igl.ARAPData()
    data.max_iter = 1
    data.energy = igl.ARAP_ENERGY_TYPE_ELEMENTS
    b = np.array([fl.pin], dtype=np.int32)
    t = time.perf_counter()
    igl.arap_precomputation(V, F.astype(np.int64), 2, b, data)
    igl_factor = time.perf_counter() - t
    U = np.ascontiguousarray(P0)
    bc = np.ascontiguousarray(P0[b])
    t = time.perf_counter()
    for _ in range(a.iterations):
        U = igl.arap_solve(bc, data, U)
    igl_iter = (time.perf_counter() - t) / a.iterations
    e_igl = fl.energy(U)

    print(f"{'':28s}{'ours':>10s}{'libigl':>10s}{'ratio':>8s}")
    print(f"{'factorization (s)':28s}{ours_factor:10.3f}{igl_factor:10.3f}{ours_factor / igl_factor:8.2f}")
    print(f"{'per iteration (ms)':28s}{1e3 * ours_iter:10.1f}{1e3 * igl_iter:10.1f}{ours_iter / igl_iter:8.2f}")
    print(f"{'rigidity energy after':28s}{e_ours:10.4g}{e_igl:10.4g}")


if __name__ == "__main__":
    main()
