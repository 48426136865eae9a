"""Compare a 3D scan of the folded part with the design's folded shape: rigid registration, then distances.

The scan (a triangle mesh, or a point cloud: a PLY without faces) is moved onto ``folded.obj`` (in millimetres) by a
coarse alignment (centroids and principal axes, the four proper sign choices of the axes, and the scan's own pose)
followed by point-to-plane ICP against the design's surface. The closest-point queries use design's AABB tree.

Distances are reported in millimetres: scan to design over the scan's measured points (its vertices or cloud
points), design to scan over area-weighted samples of the design (to the scan's surface for a mesh, to its nearest
point for a cloud, which adds the cloud's spacing; so only the scan-to-design direction is reported from a cloud).
"""

from __future__ import annotations

import pathlib
from dataclasses import dataclass

import numpy as np

from design.hausdorff import surface_points
from fab.errors import FabError

SCAN_SUFFIXES = (".ply", ".obj", ".stl")
# the files of fab inspect's output folder
OUT_FILES = {"heatmap": "heatmap.png", "aligned_scan": "aligned_scan.ply", "report": "inspect.json"}


@dataclass(frozen=True)
class Scan:
    """A scan in millimetres: points (n, 3) float64 and faces (m, 3) int64 (m = 0 for a point cloud)."""

    path: pathlib.Path
    points: np.ndarray
    faces: np.ndarray

    @property
    def is_mesh(self) -> bool:
        return len(self.faces) > 0


@dataclass(frozen=True)
class Registration:
    """x_design = R @ x_scan + t (millimetres); ``rms_mm`` over the trimmed correspondences at the end."""

    R: np.ndarray
    t: np.ndarray
    rms_mm: float
    iterations: int
    start: str

    def matrix(self) -> np.ndarray:
        """The 4x4 homogeneous transform from the scan's frame to the design's."""
        M = np.eye(4)
        M[:3, :3], M[:3, 3] = self.R, self.t
        return M


def load_scan(path, unit_mm: float = 1.0) -> Scan:
    """Read a PLY/OBJ/STL mesh or point cloud, scaled to millimetres.

    Raises
    ------
    FabError
        When the file is missing, of another format, unreadable, or has fewer than 10 points.
    """
    import trimesh

    path = pathlib.Path(path)
    if not path.is_file():
        raise FabError(f"scan {path} is a folder, not a mesh file" if path.is_dir() else f"scan {path} does not exist")
    if path.suffix.lower() not in SCAN_SUFFIXES:
        raise FabError(f"scan {path}: unknown format {path.suffix!r}; use a PLY, OBJ or STL file")
    try:
        obj = trimesh.load(str(path), process=False)
    except Exception as exc:  # noqa: BLE001 - any parser failure is a bad file for the operator
        raise FabError(f"cannot read scan {path}: {exc}") from exc
    if isinstance(obj, trimesh.Scene):
        geoms = list(obj.geometry.values())
        meshes = [g for g in geoms if isinstance(g, trimesh.Trimesh)]
        obj = trimesh.util.concatenate(meshes) if meshes else (geoms[0] if geoms else None)
    if isinstance(obj, trimesh.Trimesh):
        V, F = np.asarray(obj.vertices, float), np.asarray(obj.faces, np.int64).reshape(-1, 3)
    elif obj is not None and hasattr(obj, "vertices"):
        V, F = np.asarray(obj.vertices, float), np.zeros((0, 3), np.int64)
    else:
        raise FabError(f"scan {path}: no mesh or points in the file")
    V = V.reshape(-1, 3)
    V = V[np.all(np.isfinite(V), axis=1)] if not len(F) else V
    if len(V) < 10:
        raise FabError(f"scan {path}: {len(V)} points; at least 10 are needed to align it")
    P = V * unit_mm
    P.flags.writeable = False
    F = np.ascontiguousarray(F)
    F.flags.writeable = False
    return Scan(path=path, points=P, faces=F)


def _axes(P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    c = P.mean(0)
    w, E = np.linalg.eigh(np.cov((P - c).T))
    E = E[:, ::-1]  # largest spread first
    if np.linalg.det(E) < 0:
        E[:, 2] *= -1
    return c, E


def _rotation_angle(R: np.ndarray) -> float:
    return float(np.arccos(np.clip((np.trace(R) - 1) / 2, -1.0, 1.0)))


def _trim(d: np.ndarray) -> np.ndarray:
    """The correspondences kept: within 4x the median distance (for Gaussian noise about 2.7 sigma: a tighter cut
    biases the fit toward a subset), and never fewer than 90 % of them, so that a part
    that differs much from the design keeps its whole shape in the fit while scan clutter (a table) does not."""
    return d <= max(4.0 * float(np.median(d)), float(np.percentile(d, 90)), 1e-12)


def _icp(src, tree, face_normals, R, t, iterations: int, tol: float = 1e-9):
    """ICP: point-to-plane rows where the closest point lies inside a face (the residual along its normal),
    point-to-point rows where it lies on an edge of the open surface (there the plane lets a point slide off the
    boundary). The small-angle step is solved by least squares; the best pose by trimmed RMS is kept.

    Returns R, t, rms (mm, trimmed), iterations.
    """
    best = (np.inf, R, t)
    stale = 0
    for it in range(1, iterations + 1):
        X = src @ R.T + t
        d, Q, face = tree.query(X)
        keep = _trim(d)
        rms = float(np.sqrt(np.mean(d[keep] ** 2)))
        if rms < best[0] * (1 - tol):
            best, stale = (rms, R, t), 0
        else:
            stale += 1
            if stale >= 4:
                break  # no longer improving (or oscillating): the best pose so far stands
        Xk, Qk, N, dk = X[keep], Q[keep], face_normals[face[keep]], d[keep]
        r = Qk - Xk
        on_face = np.abs(np.einsum("ij,ij->i", r, N)) >= 0.99 * dk
        rows = [np.hstack([np.cross(Xk[on_face], N[on_face]), N[on_face]])]
        rhs = [np.einsum("ij,ij->i", r[on_face], N[on_face])]
        for k in range(3):
            e = np.zeros(3)
            e[k] = 1.0
            Xe = Xk[~on_face]
            rows.append(np.hstack([np.cross(Xe, e), np.tile(e, (len(Xe), 1))]))
            rhs.append(r[~on_face, k])
        x, *_ = np.linalg.lstsq(np.vstack(rows), np.concatenate(rhs), rcond=None)
        w, dt = x[:3], x[3:]
        theta = np.linalg.norm(w)
        dR = np.eye(3)
        if theta > 1e-15:
            k = w / theta
            K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
            dR = np.eye(3) + np.sin(theta) * K + (1 - np.cos(theta)) * K @ K
        R, t = dR @ R, dR @ t + dt
    return best[1], best[2], best[0], it


def register(scan: Scan, Vd, Fd, max_points: int = 3000, seed: int = 0) -> Registration:
    """Rigid transform taking the scan onto the design surface (Vd, Fd) in mm.

    Each start (the scan as it is, and the principal axes matched with the four proper sign choices) gets 15 ICP
    steps; the best continues to convergence. Starts within 2 % of the best RMS are equally good for a part with
    a symmetry; of those the one that turns the scan least is kept.
    """
    from design.closest_point import ClosestPoint

    rng = np.random.default_rng(seed)
    src = scan.points
    if len(src) > max_points:
        src = src[rng.choice(len(src), max_points, replace=False)]
    Pd, _ = surface_points(Vd, Fd, 4000, seed)
    Ps = surface_points(scan.points, scan.faces, 4000, seed)[0] if scan.is_mesh else scan.points
    cd, Ed = _axes(Pd)
    cs, Es = _axes(Ps)
    tree = ClosestPoint(Vd, Fd)
    T = Vd[Fd]
    n = np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0])
    normals = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    starts = [("as scanned", np.eye(3))]
    for s in ((1, 1, 1), (-1, -1, 1), (-1, 1, -1), (1, -1, -1)):
        starts.append((f"principal axes {s}", Ed @ np.diag(s) @ Es.T))
    tried = []
    for name, R0 in starts:
        R, t, rms, _ = _icp(src, tree, normals, R0, cd - R0 @ cs, 15)
        tried.append((rms, name, R, t))
    best = min(r[0] for r in tried)
    good = [r for r in tried if r[0] <= 1.02 * best + 1e-12]
    rms, name, R, t = min(good, key=lambda r: _rotation_angle(r[2]))
    R, t, rms, its = _icp(src, tree, normals, R, t, 100)
    return Registration(R=R, t=t, rms_mm=rms, iterations=its, start=name)


def inspect(scan: Scan, Vd, Fd, samples: int = 20000, seed: int = 0) -> tuple[dict, Registration, np.ndarray]:
    """Register the scan and measure it against the design (Vd, Fd) in mm.

    Returns
    -------
    report : dict, the figures (mm) and the transform.
    registration : Registration
    face_distance_mm : (m,) float64, the distance from the scan of each design face's centroid (the heat map).
    """
    from scipy.spatial import cKDTree

    from design.closest_point import ClosestPoint

    reg = register(scan, Vd, Fd, seed=seed)
    X = scan.points @ reg.R.T + reg.t
    d_sd = ClosestPoint(Vd, Fd).query(X)[0]
    Pd, _ = surface_points(Vd, Fd, samples, seed)
    centroids = Vd[Fd].mean(axis=1)
    if scan.is_mesh:
        scan_tree = ClosestPoint(X, scan.faces)
        d_ds = scan_tree.query(Pd)[0]
        d_face = scan_tree.query(centroids)[0]
    else:
        kd = cKDTree(X)
        d_ds = kd.query(Pd)[0]
        d_face = kd.query(centroids)[0]
    diag = float(np.linalg.norm(Vd.max(0) - Vd.min(0)))
    report = {
        "scan": str(scan.path), "scan_kind": "mesh" if scan.is_mesh else "point cloud",
        "scan_points": int(len(scan.points)), "scan_faces": int(len(scan.faces)),
        "units": "mm",
        "scan_to_design": {"mean_mm": float(d_sd.mean()), "max_mm": float(d_sd.max()),
                           "rms_mm": float(np.sqrt(np.mean(d_sd ** 2)))},
        "rms_mm": float(np.sqrt(np.mean(d_sd ** 2))),
        "design_diagonal_mm": diag,
        "registration": {"start": reg.start, "iterations": reg.iterations, "icp_rms_mm": reg.rms_mm,
                         "scan_to_design": reg.matrix().tolist(),
                         "design_to_scan": np.linalg.inv(reg.matrix()).tolist(),
                         "rotation_deg": float(np.degrees(_rotation_angle(reg.R))),
                         "translation_mm": reg.t.tolist()},
    }
    if scan.is_mesh:
        report["design_to_scan"] = {"mean_mm": float(d_ds.mean()), "max_mm": float(d_ds.max())}
        report["hausdorff_mean_mm"] = max(float(d_sd.mean()), float(d_ds.mean()))
        report["hausdorff_max_mm"] = max(float(d_sd.max()), float(d_ds.max()))
        report["hausdorff"] = "symmetric (the larger of the two directions)"
    else:
        report["hausdorff_mean_mm"] = float(d_sd.mean())
        report["hausdorff_max_mm"] = float(d_sd.max())
        report["hausdorff"] = "one-sided, scan to design (a point cloud has no surface)"
    report["hausdorff_max_rel"] = report["hausdorff_max_mm"] / diag if diag > 0 else float("nan")
    return report, reg, d_face


def write_heatmap_png(path, Vd, Fd, face_distance_mm, size: int = 640) -> float:
    """The design coloured by distance from the scan, over a colour bar in mm with labelled ticks; returns the
    largest distance (mm)."""
    from fab.report_figures import heat_image

    img, _ = heat_image([(Vd, Fd, None)], face_distance_mm, "design coloured by distance from the scan (mm)", size,
                        None)
    img.save(path)
    return float(np.max(face_distance_mm, initial=0.0))


def write_aligned_scan(path, scan: Scan, reg: Registration) -> None:
    """The scan moved onto the design (a PLY mesh, or a point cloud), in mm."""
    import trimesh

    X = scan.points @ reg.R.T + reg.t
    geom = trimesh.Trimesh(X, scan.faces, process=False) if scan.is_mesh else trimesh.PointCloud(X)
    geom.export(str(path))


def is_inspect_dir(path) -> bool:
    """Whether ``path`` is a folder fab inspect wrote: its inspect.json, and no other files."""
    from design.atomic import is_output_folder

    return is_output_folder(path, OUT_FILES["report"], lambda names, report: (
        isinstance(report, dict) and "registration" in report and names <= set(OUT_FILES.values())))
