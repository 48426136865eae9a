"""Camera intrinsics: the camera YAML file, and making one from photos of a ChArUco board (OpenCV 5 API).

The file holds camera_matrix (3x3 nested list, pixels), dist_coeffs (list, OpenCV order k1 k2 p1 p2 k3),
image_width and image_height (pixels); a photo measured with it must have exactly that size.
"""

from __future__ import annotations

import logging
import os
import pathlib
from dataclasses import dataclass

import cv2
import numpy as np
import yaml

from calibration.atomic_write import atomic_write
from calibration.config_keys import check_keys, integer, load_yaml, number, text
from calibration.errors import CalibrationError

log = logging.getLogger(__name__)

_REQUIRED = ["camera_matrix", "dist_coeffs", "image_width", "image_height"]
_OPTIONAL = ["rms_px", "photos_used", "board", "date", "notes"]
MIN_PHOTOS = 3
MIN_CORNERS = 8


@dataclass(frozen=True)
class Camera:
    """Pinhole intrinsics with OpenCV distortion, for images of exactly image_width x image_height pixels."""

    camera_matrix: tuple[tuple[float, float, float], ...]
    dist_coeffs: tuple[float, ...]
    image_width: int
    image_height: int
    path: str = ""

    def __post_init__(self):
        object.__setattr__(self, "camera_matrix", tuple(tuple(float(x) for x in r) for r in self.camera_matrix))
        object.__setattr__(self, "dist_coeffs", tuple(float(x) for x in self.dist_coeffs))

    @property
    def K(self) -> np.ndarray:
        """(3, 3) float64 camera matrix."""
        return np.array(self.camera_matrix, dtype=np.float64)

    @property
    def D(self) -> np.ndarray:
        """(n,) float64 distortion coefficients."""
        return np.array(self.dist_coeffs, dtype=np.float64)

    def check_image(self, shape, photo: str) -> None:
        """Raise CalibrationError unless an image of ``shape`` (h, w[, c]) matches this camera's size."""
        h, w = int(shape[0]), int(shape[1])
        if (w, h) != (self.image_width, self.image_height):
            raise CalibrationError(f"{photo}: image is {w}x{h} but camera file {self.path or '(camera)'} is for "
                                   f"{self.image_width}x{self.image_height}; calibrate this camera at this size")


def load_camera(path: str | os.PathLike) -> Camera:
    """Read and validate a camera YAML file.

    Raises
    ------
    CalibrationError
        Missing/unknown keys (did-you-mean), a camera_matrix that is not 3x3, sizes that are not positive integers.
    """
    path = pathlib.Path(path)
    d = check_keys(load_yaml(path, "camera file"), str(path), _REQUIRED, _OPTIONAL)
    K = d["camera_matrix"]
    if not (isinstance(K, list) and len(K) == 3 and all(isinstance(r, list) and len(r) == 3 for r in K)):
        raise CalibrationError(f"{path}: camera_matrix: expected a 3x3 nested list, found {K!r}")
    K = tuple(tuple(number(x, f"{path}: camera_matrix") for x in r) for r in K)
    if K[0][0] <= 0 or K[1][1] <= 0 or K[2] != (0.0, 0.0, 1.0):
        raise CalibrationError(f"{path}: camera_matrix: expected [[fx,0,cx],[0,fy,cy],[0,0,1]] with fx, fy > 0, "
                               f"found {[list(r) for r in K]}")
    D = d["dist_coeffs"]
    if not isinstance(D, list) or len(D) not in (0, 4, 5, 8, 12, 14):
        raise CalibrationError(f"{path}: dist_coeffs: expected a list of 4, 5, 8, 12 or 14 numbers, found {D!r}")
    D = tuple(number(x, f"{path}: dist_coeffs") for x in D)
    text(d.get("notes"), f"{path}: notes")
    return Camera(camera_matrix=K, dist_coeffs=D,
                  image_width=integer(d["image_width"], f"{path}: image_width", lo=1),
                  image_height=integer(d["image_height"], f"{path}: image_height", lo=1), path=str(path))


def save_camera(path: str | os.PathLike, cam: Camera, extra: dict | None = None) -> None:
    """Write ``cam`` (and ``extra`` keys among rms_px, photos_used, board, date, notes) atomically."""
    doc = {"camera_matrix": [list(r) for r in cam.camera_matrix], "dist_coeffs": list(cam.dist_coeffs),
           "image_width": cam.image_width, "image_height": cam.image_height}
    doc.update(extra or {})
    check_keys(doc, str(path), _REQUIRED, _OPTIONAL)
    atomic_write(path, "# camera intrinsics (pixels); OpenCV distortion k1 k2 p1 p2 k3\n"
                 + yaml.safe_dump(doc, sort_keys=False))


@dataclass(frozen=True)
class CharucoSpec:
    """A ChArUco board: squares_x by squares_y chessboard squares of square_mm, markers of marker_mm inside."""

    squares_x: int
    squares_y: int
    square_mm: float
    marker_mm: float
    dictionary: str = "DICT_5X5_100"

    @classmethod
    def parse(cls, squares: str, square_mm: float, marker_mm: float, dictionary: str) -> "CharucoSpec":
        try:
            sx, sy = (int(v) for v in squares.lower().split("x"))
        except ValueError:
            raise CalibrationError(f"--squares: expected COLSxROWS such as 7x5, found {squares!r}") from None
        if sx < 3 or sy < 3:
            raise CalibrationError(f"--squares: expected at least 3x3 squares, found {squares}")
        number(square_mm, "--square-mm", lo=0, lo_open=True, what="a square side in mm")
        number(marker_mm, "--marker-mm", lo=0, lo_open=True, hi=square_mm, what="a marker side in mm")
        if not hasattr(cv2.aruco, dictionary) or not dictionary.startswith("DICT_"):
            raise CalibrationError(f"--dictionary: unknown ArUco dictionary {dictionary!r} (e.g. DICT_5X5_100)")
        # a ChArUco board has a marker in every other square, each a different one of the dictionary's
        held = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, dictionary)).bytesList.shape[0]
        if sx * sy // 2 > held:
            raise CalibrationError(f"--squares {squares}: the board needs {sx * sy // 2} markers, and {dictionary} "
                                   f"holds {held}; use fewer squares or a larger dictionary (e.g. DICT_5X5_1000)")
        return cls(sx, sy, float(square_mm), float(marker_mm), dictionary)

    def board(self):
        d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))
        return cv2.aruco.CharucoBoard((self.squares_x, self.squares_y), self.square_mm, self.marker_mm, d)

    def as_dict(self) -> dict:
        return {"squares": f"{self.squares_x}x{self.squares_y}", "square_mm": self.square_mm,
                "marker_mm": self.marker_mm, "dictionary": self.dictionary}


# the largest board image written: 1.69 m a side at 300 dpi, beyond any printer's page (A0 is 841 x 1189 mm)
MAX_BOARD_PX = 20000


def write_board_png(path: str | os.PathLike, spec: CharucoSpec, dpi: int = 300) -> None:
    """The board as a PNG at scale (``dpi`` recorded in the file) with a 1-square white margin.

    Raises
    ------
    CalibrationError
        If the image would be more than :data:`MAX_BOARD_PX` pixels a side.
    """
    from PIL import Image
    import io

    px_per_mm = dpi / 25.4
    w = int(round(spec.squares_x * spec.square_mm * px_per_mm))
    h = int(round(spec.squares_y * spec.square_mm * px_per_mm))
    margin = int(round(spec.square_mm * px_per_mm))
    if max(w, h) + 2 * margin > MAX_BOARD_PX:
        side_mm = [(x + 2 * margin) / px_per_mm for x in (w, h)]
        raise CalibrationError(f"--board-png: a {spec.squares_x}x{spec.squares_y} board of {spec.square_mm:g} mm "
                               f"squares is {side_mm[0]:.0f} x {side_mm[1]:.0f} mm, more than {MAX_BOARD_PX} px a "
                               f"side at {dpi} dpi; use fewer or smaller squares")
    img = spec.board().generateImage((w + 2 * margin, h + 2 * margin), marginSize=margin, borderBits=1)
    buf = io.BytesIO()
    Image.fromarray(img).save(buf, format="PNG", dpi=(dpi, dpi))
    atomic_write(path, buf.getvalue())


def read_gray(photo: str | os.PathLike) -> np.ndarray:
    """A photo as an 8-bit grayscale array; CalibrationError naming the file if it cannot be read."""
    img = cv2.imread(str(photo), cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise CalibrationError(f"{photo}: cannot read image (missing, or not an image format OpenCV reads)")
    return img


def calibrate_from_photos(photos, spec: CharucoSpec) -> tuple[Camera, dict]:
    """Intrinsics from photos of a ChArUco board (all photos the same size; at least 3 usable, varied tilts).

    Raises
    ------
    CalibrationError
        For unreadable photos, photos of different sizes, or fewer than 3 photos showing the board.
    """
    board = spec.board()
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    detector = cv2.aruco.CharucoDetector(board, cv2.aruco.CharucoParameters(), params)
    obj_pts, img_pts, used, size = [], [], [], None
    for photo in photos:
        gray = read_gray(photo)
        if size is None:
            size = gray.shape[::-1]
        elif gray.shape[::-1] != size:
            raise CalibrationError(f"{photo}: image is {gray.shape[1]}x{gray.shape[0]}, the first photo is "
                                   f"{size[0]}x{size[1]}: calibrate one size at a time")
        ch_corners, ch_ids, _, _ = detector.detectBoard(gray)
        n = 0 if ch_ids is None else len(ch_ids)
        if n < MIN_CORNERS:
            log.warning("%s: %d ChArUco corners found, need %d: skipped", photo, n, MIN_CORNERS)
            continue
        op, ip = board.matchImagePoints(ch_corners, ch_ids)
        obj_pts.append(op.astype(np.float32))
        img_pts.append(ip.astype(np.float32))
        used.append(str(photo))
        log.info("%s: %d corners", photo, n)
    if len(used) < MIN_PHOTOS:
        raise CalibrationError(f"{len(used)} of {len(list(photos))} photos show the ChArUco board "
                               f"({spec.squares_x}x{spec.squares_y}, {spec.dictionary}); need at least {MIN_PHOTOS}, "
                               f"taken at different tilts")
    rms, K, D, _, _ = cv2.calibrateCamera(obj_pts, img_pts, size, None, None, flags=cv2.CALIB_FIX_K3)
    cam = Camera(camera_matrix=tuple(tuple(float(x) for x in r) for r in K),
                 dist_coeffs=tuple(float(x) for x in np.ravel(D)), image_width=int(size[0]),
                 image_height=int(size[1]))
    return cam, {"rms_px": float(rms), "photos_used": used, "board": spec.as_dict()}
