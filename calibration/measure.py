"""Fold angles from photos: detect each hinge's two ArUco markers, estimate each marker's pose, and take the
angle between the two markers' plane normals.

Pose per marker: subpixel corners, ``solvePnPGeneric`` with ``SOLVEPNP_IPPE_SQUARE`` (both planar solutions,
keeping the one with the smaller reprojection error), then ``solvePnPRefineLM``. The sign comes from the
geometry: in a valley (+, panels rising toward the marked front) the two normals lean toward each other.
"""

from __future__ import annotations

import logging
import math
import os
import pathlib
from dataclasses import dataclass

import cv2
import numpy as np

from calibration.atomic_write import atomic_write
from calibration.camera import Camera, read_gray
from calibration.errors import CalibrationError
from calibration.law import today_utc
from calibration.outputs import check_outputs
from calibration.run_file import Record, Run, append_records, load_run

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class MarkerPose:
    """Marker frame in camera coordinates: rotation R (3, 3), centre t (3,) in mm, normal = R[:, 2] (out of
    the printed face, toward the camera), RMS reprojection error of its 4 corners in px."""

    marker_id: int
    R: np.ndarray
    t: np.ndarray
    reprojection_px: float
    side_px: float
    ambiguity: float = 0.0  # IPPE's best / second-best reprojection error: near 1 = the tilt may be mirrored

    @property
    def normal(self) -> np.ndarray:
        return self.R[:, 2]


@dataclass(frozen=True)
class HingeMeasurement:
    hinge: int
    photo: str
    angle_rad: float  # signed: + valley
    reprojection_px: float  # the worse of the two markers
    side_px: float  # the smaller marker's apparent side: below ~60 px expect degrees of error
    direction_ok: bool  # sign agrees with the planned fold direction
    ambiguity: float = 0.0  # the worse marker's IPPE ambiguity (renders: < 0.01 at 15-60 degrees off-axis)


@dataclass(frozen=True)
class MeasureResult:
    measurements: tuple[HingeMeasurement, ...]
    annotated: tuple[str, ...]


def detector() -> "cv2.aruco.ArucoDetector":
    params = cv2.aruco.DetectorParameters()
    # off by default; without it single-marker angles are off by up to degrees (calibration-notes.md)
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    params.cornerRefinementWinSize = 5
    params.cornerRefinementMaxIterations = 50
    params.cornerRefinementMinAccuracy = 0.005
    return cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50), params)


def detect_markers(gray: np.ndarray) -> dict[int, np.ndarray]:
    """Marker id -> (4, 2) float64 image corners (top-left, top-right, bottom-right, bottom-left)."""
    corners, ids, _ = detector().detectMarkers(gray)
    if ids is None:
        return {}
    out = {}
    for c, i in zip(corners, ids.ravel()):
        if int(i) in out:
            log.warning("marker %d seen twice; keeping the larger", i)
            if cv2.contourArea(c.reshape(4, 2)) < cv2.contourArea(out[int(i)].astype(np.float32)):
                continue
        out[int(i)] = c.reshape(4, 2).astype(np.float64)
    return out


def marker_pose(marker_id: int, corners: np.ndarray, side_mm: float, cam: Camera) -> MarkerPose:
    """Pose of one square marker of side ``side_mm`` from its (4, 2) image corners."""
    s = side_mm / 2
    obj = np.array([[-s, s, 0], [s, s, 0], [s, -s, 0], [-s, -s, 0]], dtype=np.float64)
    img = corners.reshape(4, 1, 2).astype(np.float64)
    K, D = cam.K, cam.D
    n, rvecs, tvecs, errs = cv2.solvePnPGeneric(obj, img, K, D, flags=cv2.SOLVEPNP_IPPE_SQUARE)
    if n == 0:
        raise CalibrationError(f"marker {marker_id}: no pose found")
    e = np.ravel(errs)
    best = int(np.argmin(e))
    ambiguity = float(e[best] / e.max()) if n > 1 and e.max() > 0 else 0.0
    rvec, tvec = cv2.solvePnPRefineLM(obj, img, K, D, rvecs[best].copy(), tvecs[best].copy())
    proj, _ = cv2.projectPoints(obj, rvec, tvec, K, D)
    err = float(np.sqrt(np.mean(np.sum((proj.reshape(4, 2) - corners) ** 2, axis=1))))
    R, _ = cv2.Rodrigues(rvec)
    side_px = float(np.mean(np.linalg.norm(np.roll(corners, -1, axis=0) - corners, axis=1)))
    return MarkerPose(marker_id, R, tvec.ravel(), err, side_px, ambiguity)


def fold_angle_rad(a: MarkerPose, b: MarkerPose) -> float:
    """Signed angle between the two markers' normals: + valley (normals lean toward each other), - mountain."""
    na, nb = a.normal, b.normal
    mag = math.acos(float(np.clip(np.dot(na, nb), -1.0, 1.0)))
    lean = float(np.dot(nb - na, b.t - a.t))
    return mag if lean <= 0 else -mag


def measure_image(gray: np.ndarray, run: Run, cam: Camera, photo: str) -> tuple[list[HingeMeasurement], dict]:
    """Every hinge of ``run`` whose two markers are in ``gray``.

    Raises
    ------
    CalibrationError
        If the image size does not match the camera, a hinge shows only one of its markers, or no hinge is seen.
    """
    cam.check_image(gray.shape, photo)
    found = detect_markers(gray)
    by_marker = run.hinge_of_marker()
    unknown = sorted(set(found) - set(by_marker))
    if unknown:
        log.warning("%s: markers %s belong to no hinge of %s", photo, unknown, run.path)
    seen = sorted({by_marker[m][0].id for m in found if m in by_marker})
    out, poses = [], {}
    for hid in seen:
        h = run.hinge(hid)
        missing = [m for m in h.markers if m not in found]
        if missing:
            raise CalibrationError(f"{photo}: hinge {hid}: marker {missing[0]} not found (marker "
                                   f"{[m for m in h.markers if m in found][0]} was); retake the photo with both "
                                   f"panels of the hinge in view")
        pa, pb = (marker_pose(m, found[m], run.marker_side_mm, cam) for m in h.markers)
        poses[hid] = (pa, pb)
        ang = fold_angle_rad(pa, pb)
        if min(pa.side_px, pb.side_px) < 60:
            log.warning("%s: hinge %d: markers only %.0f px across; expect errors of degrees (get closer)",
                        photo, hid, min(pa.side_px, pb.side_px))
        amb = max(pa.ambiguity, pb.ambiguity)
        if amb > 0.5:
            log.warning("%s: hinge %d: a marker is seen almost head-on (pose ambiguity %.2f); its tilt may be "
                        "mirrored: photograph 15-40 degrees off the panels' normals", photo, hid, amb)
        ok = (ang >= 0) == (h.direction == "valley")
        if not ok:
            log.warning("%s: hinge %d folded %s but was planned %s", photo, hid,
                        "valley" if ang >= 0 else "mountain", h.direction)
        out.append(HingeMeasurement(hinge=hid, photo=photo, angle_rad=ang,
                                    reprojection_px=max(pa.reprojection_px, pb.reprojection_px),
                                    side_px=min(pa.side_px, pb.side_px), direction_ok=ok, ambiguity=amb))
    if not out:
        raise CalibrationError(f"{photo}: no hinge's markers found (DICT_4X4_50 markers seen: "
                               f"{sorted(found) or 'none'})")
    return out, {"found": found, "poses": poses}


def annotate(gray: np.ndarray, meas: list[HingeMeasurement], info: dict, cam: Camera, side_mm: float) -> np.ndarray:
    """A colour copy of the photo with the markers outlined, their axes, and each hinge's angle written on it."""
    img = cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR)
    ids = np.array(sorted(info["found"]), dtype=np.int32).reshape(-1, 1)
    corners = [info["found"][int(i)].reshape(1, 4, 2).astype(np.float32) for i in ids.ravel()]
    cv2.aruco.drawDetectedMarkers(img, corners, ids)
    scale = max(1.0, gray.shape[1] / 1280)
    for m in meas:
        pa, pb = info["poses"][m.hinge]
        for p in (pa, pb):
            rvec, _ = cv2.Rodrigues(p.R)
            cv2.drawFrameAxes(img, cam.K, cam.D, rvec, p.t, side_mm / 2, 2)
        c = np.vstack([info["found"][pa.marker_id], info["found"][pb.marker_id]]).mean(axis=0)
        label = f"H{m.hinge} {math.degrees(m.angle_rad):+.1f} deg ({m.reprojection_px:.2f}px)"
        org = (int(c[0] - 120 * scale), int(c[1]))
        cv2.putText(img, label, org, cv2.FONT_HERSHEY_SIMPLEX, 0.7 * scale, (0, 0, 0), int(4 * scale), cv2.LINE_AA)
        cv2.putText(img, label, org, cv2.FONT_HERSHEY_SIMPLEX, 0.7 * scale,
                    (0, 200, 0) if m.direction_ok else (0, 0, 255), int(2 * scale), cv2.LINE_AA)
    return img


def measure_photos(run_path: str | os.PathLike, photos, cam: Camera, *, out_dir: str | os.PathLike | None = None,
                   record: bool = True) -> MeasureResult:
    """Measure every photo, write annotated images to ``out_dir`` (default RUN.measure/), and append all the
    measurements to the run file in one atomic write (all photos or none).

    Raises
    ------
    CalibrationError
        From :func:`measure_image` for any photo (nothing is recorded then).
    """
    run_path = pathlib.Path(run_path)
    run = load_run(run_path)
    out_dir = pathlib.Path(out_dir) if out_dir else run_path.with_name(run_path.stem + ".measure")
    if out_dir.exists() and not out_dir.is_dir():
        raise CalibrationError(f"--out-dir {out_dir}: is a file; the annotated photos go in a folder")
    dests = [out_dir / (pathlib.Path(photo).stem + ".annotated.png") for photo in photos]
    check_outputs({f"annotated photo of {photo}": d for photo, d in zip(photos, dests)},
                  [run_path, *([cam.path] if cam.path else []), *photos], folders_made=True)
    all_meas, annotated, images = [], [], []
    for photo in photos:
        gray = read_gray(photo)
        meas, info = measure_image(gray, run, cam, str(photo))
        all_meas += meas
        images.append((photo, annotate(gray, meas, info, cam, run.marker_side_mm)))
        for m in meas:
            log.info("%s: hinge %d %.2f degrees (reprojection %.2f px)", photo, m.hinge, math.degrees(m.angle_rad),
                     m.reprojection_px)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise CalibrationError(f"--out-dir {out_dir}: cannot make the folder ({e.strerror}: {e.filename})") from None
    for (photo, img), dest in zip(images, dests):
        ok, png = cv2.imencode(".png", img)
        atomic_write(dest, png.tobytes())
        annotated.append(str(dest))
    if record:
        now = today_utc()
        append_records(run_path, [Record(hinge=m.hinge, angle_rad=m.angle_rad, source=f"photo:{m.photo}", time=now,
                                         quality={"reprojection_px": round(m.reprojection_px, 4),
                                                  "marker_side_px": round(m.side_px, 1),
                                                  "pose_ambiguity": round(m.ambiguity, 4),
                                                  "direction_ok": m.direction_ok, "camera": cam.path})
                                  for m in all_meas])
    return MeasureResult(measurements=tuple(all_meas), annotated=tuple(annotated))
