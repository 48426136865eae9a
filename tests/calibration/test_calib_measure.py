"""measure and camera on rendered photos: angles back within 0.5 degrees at 1080p, intrinsics from ChArUco."""

import json
import math

import cv2
import numpy as np
import pytest
import yaml

import calib_render as cr
from calibration import CalibrationError
from calibration.camera import Camera, CharucoSpec, load_camera, save_camera
from calibration.measure import detect_markers, fold_angle_rad, marker_pose
from calibration.run_file import load_run

TRUE_CAM = Camera(tuple(map(tuple, cr.K_TRUE)), (0.0, 0.0, 0.0, 0.0, 0.0), cr.W, cr.H)


def two_panel_photo(hinge, angle_deg, tilt_rad, spin_rad, seed, distance_mm=120.0):
    a = math.radians(angle_deg)
    cam = cr.bisector_camera(a, distance_mm, tilt_rad=tilt_rad, spin_rad=spin_rad)
    return cr.render([p + (cam,) for p in cr.hinge_planes(hinge, a, 30.0, 20.0, spin_rad=spin_rad)], seed=seed)


# valley and mountain, near-flat to nearly closed, seen from several tilts and rotations
CASES = [(-130, 0.30, 0.2), (-60, 0.10, -0.5), (-25, 0.40, 1.0), (35, 0.25, 0.0), (70, 0.15, 2.0),
         (100, 0.35, -1.2), (140, 0.20, 0.7)]


@pytest.mark.parametrize("angle_deg, tilt, spin", CASES)
def test_rendered_hinge_angle_recovered_within_half_a_degree(angle_deg, tilt, spin):
    img = two_panel_photo(4, angle_deg, tilt, spin, seed=abs(angle_deg))
    assert img.shape == (1080, 1920)
    found = detect_markers(img)
    assert set(found) == {8, 9}
    pa, pb = (marker_pose(m, found[m], 20.0, TRUE_CAM) for m in (8, 9))
    measured = math.degrees(fold_angle_rad(pa, pb))
    assert abs(measured - angle_deg) < 0.5, measured  # sign included: + valley, - mountain
    assert pa.reprojection_px < 0.5 and pb.reprojection_px < 0.5
    assert pa.ambiguity < 0.05 and pb.ambiguity < 0.05  # oblique views: the mirrored pose is clearly worse


def test_fold_angle_sign_and_value_from_hand_made_poses():
    from calibration.measure import MarkerPose

    flip = cr.rot_axis((1, 0, 0), math.pi)  # marker normal (its +z) toward the camera: camera-frame -z
    a = MarkerPose(0, flip, np.array([-15.0, 0, 100]), 0.0, 100.0)
    # panel B at +x; its normal (-sin 50, 0, -cos 50) leans back toward A: a 50 degree valley
    valley = MarkerPose(1, cr.rot_y(math.radians(50)) @ flip, np.array([15.0, 0, 95]), 0.0, 100.0)
    mountain = MarkerPose(1, cr.rot_y(math.radians(-50)) @ flip, np.array([15.0, 0, 105]), 0.0, 100.0)
    assert valley.normal == pytest.approx([-math.sin(math.radians(50)), 0, -math.cos(math.radians(50))])
    assert fold_angle_rad(a, valley) == pytest.approx(math.radians(50))
    assert fold_angle_rad(a, mountain) == pytest.approx(-math.radians(50))
    assert fold_angle_rad(valley, a) == pytest.approx(math.radians(50))  # either panel may come first


@pytest.fixture
def planned_run(tmp_path, fab_main):
    run = tmp_path / "RUN.yaml"
    assert fab_main(["calibrate", "plan", "--widths-mm", "1,2,3", "--replicates", "1", "--film-mm", "0.3",
                     "--resin-mm", "0.3", "-o", str(run)]) == 0
    cam = tmp_path / "camera.yaml"
    save_camera(cam, TRUE_CAM)
    return run, cam


def test_measure_cli_records_each_hinge(planned_run, tmp_path, fab_main, capsys):
    run, cam = planned_run
    r = load_run(run)
    # hinge 2 is planned valley, hinge 3 mountain: one photo each
    assert r.hinges[2].direction == "valley" and r.hinges[3].direction == "mountain"
    p2, p3 = tmp_path / "h2.png", tmp_path / "h3.png"
    cv2.imwrite(str(p2), two_panel_photo(2, 75.0, 0.2, 0.4, seed=1))
    cv2.imwrite(str(p3), two_panel_photo(3, -55.0, 0.3, -0.3, seed=2))
    capsys.readouterr()
    assert fab_main(["calibrate", "measure", str(run), str(p2), str(p3), "--camera", str(cam), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    got = {m["hinge"]: m["angle_deg"] for m in out["measured"]}
    assert set(got) == {2, 3}
    assert got[2] == pytest.approx(75.0, abs=0.5) and got[3] == pytest.approx(-55.0, abs=0.5)
    assert all(m["direction_ok"] for m in out["measured"])
    recs = load_run(run).records
    assert [(x.hinge, x.source) for x in recs] == [(2, f"photo:{p2}"), (3, f"photo:{p3}")]
    assert recs[0].quality["reprojection_px"] < 0.5 and recs[0].quality["pose_ambiguity"] < 0.05
    for a in out["annotated"]:
        img = cv2.imread(a)
        assert img is not None and img.shape == (1080, 1920, 3)


def test_photo_missing_one_marker_of_a_hinge(planned_run, tmp_path, fab_main, capsys):
    run, cam = planned_run
    a = math.radians(60)
    camp = cr.bisector_camera(a, 120, tilt_rad=0.2)
    planes = cr.hinge_planes(1, a, 30.0, 20.0)[:1]  # panel B (marker 3) out of the picture
    photo = tmp_path / "half.png"
    cv2.imwrite(str(photo), cr.render([p + (camp,) for p in planes]))
    assert fab_main(["calibrate", "measure", str(run), str(photo), "--camera", str(cam)]) == 1
    err = capsys.readouterr().err
    assert f"{photo}: hinge 1: marker 3 not found (marker 2 was)" in err and err.count("\n") == 1
    assert load_run(run).records == ()


def test_photo_without_any_marker(planned_run, tmp_path, fab_main, capsys):
    run, cam = planned_run
    photo = tmp_path / "blank.png"
    cv2.imwrite(str(photo), np.full((1080, 1920), 128, np.uint8))
    assert fab_main(["calibrate", "measure", str(run), str(photo), "--camera", str(cam)]) == 1
    assert "no hinge's markers found" in capsys.readouterr().err


def test_camera_file_not_matching_the_photo(planned_run, tmp_path, fab_main, capsys):
    run, cam = planned_run
    small = tmp_path / "small.png"
    cv2.imwrite(str(small), np.full((480, 640), 128, np.uint8))
    assert fab_main(["calibrate", "measure", str(run), str(small), "--camera", str(cam)]) == 1
    assert f"{small}: image is 640x480 but camera file {cam} is for 1920x1080" in capsys.readouterr().err


@pytest.mark.parametrize("edit, message", [
    (lambda d: d.update(camera_matrx=d.pop("camera_matrix")), "did you mean 'camera_matrix'"),
    (lambda d: d.update(camera_matrix=[[1, 0], [0, 1]]), "camera_matrix: expected a 3x3 nested list"),
    (lambda d: d.update(image_width=1920.5), "image_width: expected an integer"),
])
def test_bad_camera_files(tmp_path, edit, message):
    p = tmp_path / "cam.yaml"
    save_camera(p, TRUE_CAM)
    d = yaml.safe_load(p.read_text())
    edit(d)
    p.write_text(yaml.safe_dump(d))
    with pytest.raises(CalibrationError, match=message):
        load_camera(p)


def charuco_photos(tmp_path, spec):
    board = spec.board()
    photos = []
    poses = [(0.0, 0.0, 0.0), (0.5, 0.0, 0.2), (-0.5, 0.1, -0.3), (0.0, 0.55, 0.5), (0.1, -0.5, 1.2),
             (0.4, 0.4, -0.8)]
    for i, (rx, ry, rz) in enumerate(poses):
        R = cr.rot_axis((1, 0, 0), math.pi) @ cr.rot_axis((1, 0, 0), rx) @ cr.rot_axis((0, 1, 0), ry) @ cr.rot_axis((0, 0, 1), rz)
        cam = (np.eye(3), np.array([10.0 * i - 20, 5.0 - 3 * i, 380.0]))
        img = cr.render([p + (cam,) for p in cr.charuco_planes(board, spec.square_mm, R, (0, 0, 0))], seed=i)
        path = tmp_path / f"board{i}.png"
        cv2.imwrite(str(path), img)
        photos.append(str(path))
    return photos


def test_camera_from_rendered_charuco_boards_with_lens_distortion(tmp_path, fab_main, capsys):
    spec = CharucoSpec.parse("7x5", 30.0, 22.0, "DICT_5X5_100")
    photos = charuco_photos(tmp_path, spec)
    for p in photos:  # as seen through a lens with barrel distortion
        cv2.imwrite(p, cr.distort(cv2.imread(p, cv2.IMREAD_GRAYSCALE)))
    out = tmp_path / "camera.yaml"
    capsys.readouterr()
    assert fab_main(["calibrate", "camera", *photos, "-o", str(out), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    cam = load_camera(out)
    K = cam.K
    assert (cam.image_width, cam.image_height) == (1920, 1080)
    assert K[0, 0] == pytest.approx(cr.F_PX, rel=0.01) and K[1, 1] == pytest.approx(cr.F_PX, rel=0.01)
    assert K[0, 2] == pytest.approx(cr.K_TRUE[0, 2], abs=8) and K[1, 2] == pytest.approx(cr.K_TRUE[1, 2], abs=8)
    assert res["rms_px"] < 0.5 and len(res["photos_used"]) == 6
    # the distortion model agrees with the lens's wherever the boards were seen (k1, k2 trade off, so
    # compare what they do, not the coefficients)
    xs, ys = np.meshgrid(np.linspace(560, 1360, 9), np.linspace(260, 820, 8))
    pts = np.stack([xs.ravel(), ys.ravel()], 1).reshape(-1, 1, 2)
    ours = cv2.undistortPoints(pts, K, cam.D, P=K)
    true = cv2.undistortPoints(pts, cr.K_TRUE, cr.D_TRUE, P=cr.K_TRUE)
    assert np.abs(ours - true).max() < 1.5
    # and a hinge photographed through the same lens is measured within half a degree
    img = cr.distort(two_panel_photo(0, 80.0, 0.25, 0.3, seed=9))
    found = detect_markers(img)
    pa, pb = (marker_pose(m, found[m], 20.0, cam) for m in (0, 1))
    assert math.degrees(fold_angle_rad(pa, pb)) == pytest.approx(80.0, abs=0.5)


def test_camera_needs_three_board_photos(tmp_path, fab_main, capsys):
    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), np.full((1080, 1920), 128, np.uint8))
    assert fab_main(["calibrate", "camera", str(blank), str(blank), "-o", str(tmp_path / "c.yaml")]) == 1
    assert "0 of 2 photos show the ChArUco board" in capsys.readouterr().err
