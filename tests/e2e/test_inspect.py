"""`fab inspect` recovers a known rigid motion and the noise level of scans made here from a design.

The design is the face mask (468 vertices, no rotational symmetry, so the motion is unique) written as a bundle
with one model unit = 2 mm; scans are in mm. Bounds, with sigma = 0.2 % of the diagonal (about 0.1 mm):
rotation within 0.3 deg, translation within 0.2 % of the diagonal, RMS scan-to-design within 15 % of sigma
(the distance of a noisy point to the surface is the normal part of the noise, whose RMS is sigma).
"""

import json

import numpy as np
import pytest
import trimesh
from PIL import Image

from design.bundle import write_bundle_arrays
from design.hausdorff import surface_points
from design.obj import read_obj
from fab.cli import main
from fab.pipeline import inspect_part

UNIT_MM = 2.0


def rotation(axis, deg):
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    a = np.radians(deg)
    return np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * K @ K


def angle_deg(R):
    return float(np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))))


@pytest.fixture(scope="module")
def face(tmp_path_factory, ):
    import pathlib

    V, F = read_obj(pathlib.Path(__file__).parents[1] / "data" / "face_mask_mediapipe.obj")
    d = tmp_path_factory.mktemp("bundle")
    write_bundle_arrays(d, V[:, :2], F, V, np.zeros((0, 2), int), np.zeros(0), model_unit_mm=UNIT_MM)
    Vmm = V * UNIT_MM
    return d, Vmm, F, float(np.linalg.norm(Vmm.max(0) - Vmm.min(0)))


def recovered(report):
    M = np.asarray(report["registration"]["design_to_scan"])
    return M[:3, :3], M[:3, 3]


MOTIONS = [((1, 2, 0.5), 70, (30.0, -12.0, 5.0)), ((0, 0, 1), 175, (-3.0, 40.0, 0.0)),
           ((1, -1, 1), 120, (0.0, 0.0, -25.0))]


@pytest.mark.parametrize("axis,deg,t", MOTIONS)
def test_mesh_scan_motion_and_noise(face, tmp_path, axis, deg, t):
    d, V, F, diag = face
    rng = np.random.default_rng(7)
    R0, t0 = rotation(axis, deg), np.array(t)
    sigma = 0.002 * diag
    trimesh.Trimesh(V @ R0.T + t0 + rng.normal(0, sigma, V.shape), F, process=False).export(tmp_path / "scan.ply")
    r = inspect_part(tmp_path / "scan.ply", d, samples=4000)
    R, tt = recovered(r)
    assert r["scan_kind"] == "mesh"
    assert angle_deg(R.T @ R0) < 0.3
    assert np.linalg.norm(tt - t0) < 0.002 * diag
    assert 0.85 * sigma < r["rms_mm"] < 1.15 * sigma
    # mean |normal noise| = sigma sqrt(2/pi) scan to design; the max of a few hundred normal samples is under 5 sigma
    assert 0.6 * sigma < r["hausdorff_mean_mm"] < 1.1 * sigma
    assert r["hausdorff_max_mm"] < 5 * sigma


def test_point_cloud_scan(face, tmp_path):
    """A subsampled cloud (2000 surface points, no faces) in an STL-less PLY; the distance is one-sided."""
    d, V, F, diag = face
    rng = np.random.default_rng(3)
    R0, t0 = rotation((2, -1, 3), 140), np.array([5.0, 6.0, -70.0])
    P, _ = surface_points(V, F, 2000, seed=11)
    sigma = 0.002 * diag
    trimesh.PointCloud(P @ R0.T + t0 + rng.normal(0, sigma, P.shape)).export(tmp_path / "cloud.ply")
    r = inspect_part(tmp_path / "cloud.ply", d, samples=4000)
    R, tt = recovered(r)
    assert r["scan_kind"] == "point cloud" and r["scan_faces"] == 0
    assert "one-sided" in r["hausdorff"]
    assert angle_deg(R.T @ R0) < 0.3
    assert np.linalg.norm(tt - t0) < 0.002 * diag
    assert 0.85 * sigma < r["rms_mm"] < 1.15 * sigma


def test_noise_free_scan_is_exact(face, tmp_path):
    d, V, F, diag = face
    R0, t0 = rotation((0, 1, 0), 33), np.array([1.0, 2.0, 3.0])
    trimesh.Trimesh(V @ R0.T + t0, F, process=False).export(tmp_path / "scan.stl")
    r = inspect_part(tmp_path / "scan.stl", d, samples=2000)
    R, tt = recovered(r)
    assert angle_deg(R.T @ R0) < 1e-3
    assert r["hausdorff_max_mm"] < 1e-5 * diag


def test_cli_writes_report_heatmap_and_aligned_scan(face, tmp_path, capsys):
    d, V, F, diag = face
    trimesh.Trimesh(V @ rotation((1, 0, 0), 20).T, F, process=False).export(tmp_path / "scan.obj")
    rc = main(["inspect", str(tmp_path / "scan.obj"), str(d), "-o", str(tmp_path / "out"), "--json",
               "--samples", "2000"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["files"]) == {"heatmap", "aligned_scan", "report"}
    assert json.loads((tmp_path / "out" / "inspect.json").read_text())["rms_mm"] == out["rms_mm"]
    with Image.open(tmp_path / "out" / "heatmap.png") as im:
        px = np.asarray(im.convert("RGB"))
    assert (px.std(axis=2) > 40).mean() > 0.02  # coloured panels, not a blank page
    assert len(trimesh.load(tmp_path / "out" / "aligned_scan.ply", process=False).vertices) == len(V)


@pytest.mark.parametrize("name,content,needle", [
    ("missing.ply", None, "does not exist"),
    ("scan.xyz", "1 2 3\n", "unknown format"),
    ("tiny.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "at least 10"),
])
def test_bad_scans_are_user_errors(face, tmp_path, capsys, name, content, needle):
    if content is not None:
        (tmp_path / name).write_text(content)
    assert main(["inspect", str(tmp_path / name), str(face[0])]) == 1
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err


def test_predicted_shape_as_a_scan_agrees_with_the_plan(cube_run):
    """One figure two ways: the job's predicted as-printed shape, inspected as if it were a scan, is as far from
    the design as the planner says (it aligned the two with known correspondences; ICP needs none)."""
    d, j, _ = cube_run
    predicted = json.loads((j / "report.json").read_text())["predicted"]
    r = inspect_part(j / "predicted.obj", d, samples=4000)
    assert r["hausdorff_max_mm"] == pytest.approx(predicted["hausdorff_max_mm"], rel=0.25)
    assert r["hausdorff_mean_mm"] == pytest.approx(predicted["hausdorff_mean_mm"], rel=0.25)


def test_clutter_in_the_scan_does_not_move_the_fit(face, tmp_path):
    """5 % of the cloud's points scattered through the part's bounding box (dust, the fixture): the motion is
    still recovered; the clutter shows in the max, not in the transform."""
    d, V, F, diag = face
    rng = np.random.default_rng(5)
    R0, t0 = rotation((1, 1, 0), 60), np.array([3.0, -2.0, 10.0])
    P, _ = surface_points(V, F, 2000, seed=2)
    sigma = 0.002 * diag
    lo, hi = V.min(0), V.max(0)
    clutter = lo + (hi - lo) * rng.random((100, 3))
    cloud = np.vstack([P + rng.normal(0, sigma, P.shape), clutter]) @ R0.T + t0
    trimesh.PointCloud(cloud).export(tmp_path / "cloud.ply")
    r = inspect_part(tmp_path / "cloud.ply", d, samples=3000)
    R, tt = recovered(r)
    assert angle_deg(R.T @ R0) < 0.3
    assert np.linalg.norm(tt - t0) < 0.002 * diag
    assert r["hausdorff_max_mm"] > 10 * sigma
