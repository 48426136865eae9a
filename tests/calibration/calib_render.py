"""Synthetic photos for the measurement tests: textured planar panels seen by a pinhole camera, drawn with
cv2.warpPerspective (the image of a plane under a pinhole camera is a homography), rendered at 2x and
area-averaged for anti-aliased edges, plus a little sensor noise."""

import math

import cv2
import numpy as np

W, H = 1920, 1080
F_PX = 1400.0
K_TRUE = np.array([[F_PX, 0, W / 2 - 7.5], [0, F_PX, H / 2 + 4.25], [0, 0, 1]])


def rot_y(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_axis(axis, a):
    R, _ = cv2.Rodrigues(np.asarray(axis, float) / np.linalg.norm(axis) * a)
    return R


def look_at(eye, target, up=(0, 1, 0)):
    """World -> camera (R, t) of a camera at ``eye`` looking at ``target`` (camera y down in the image)."""
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, np.asarray(up, float))
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.stack([x, y, z])
    return R, -R @ eye


def marker_panel(marker_id, panel_mm, marker_mm, px_per_mm=20, dictionary=cv2.aruco.DICT_4X4_50):
    """Texture (uint8) of a white panel with the marker centred, and its mm per texture pixel."""
    n = int(round(panel_mm * px_per_mm))
    tex = np.full((n, n), 235, np.uint8)
    m = int(round(marker_mm * px_per_mm))
    img = cv2.aruco.generateImageMarker(cv2.aruco.getPredefinedDictionary(dictionary), marker_id, 6)
    img = cv2.resize(img, (m, m), interpolation=cv2.INTER_NEAREST)
    o = (n - m) // 2
    tex[o:o + m, o:o + m] = np.where(img > 0, 235, 20).astype(np.uint8)
    return tex, 1.0 / px_per_mm


def render(planes, K=K_TRUE, size=(W, H), background=110, noise=2.0, seed=0, ss=2):
    """Draw textured planes. Each plane is (texture, mm_per_px, R_world, center_world, (Rc, tc)): the
    texture's centre at ``center_world``, its +u along R_world[:, 0] and its -v (image up) along R_world[:, 1]."""
    Wb, Hb = size[0] * ss, size[1] * ss
    S = np.diag([ss, ss, 1.0])
    out = np.full((Hb, Wb), float(background))
    depth_order = sorted(planes, key=lambda p: -(p[4][0] @ p[3] + p[4][1])[2])
    for tex, mmpp, Rw, cw, (Rc, tc) in depth_order:
        h, w = tex.shape
        A = np.array([[mmpp, 0, -w / 2 * mmpp], [0, -mmpp, h / 2 * mmpp], [0, 0, 1]])
        R = Rc @ Rw
        t = Rc @ cw + tc
        Hm = S @ K @ np.column_stack([R[:, 0], R[:, 1], t]) @ A
        img = cv2.warpPerspective(tex.astype(np.float32), Hm, (Wb, Hb), flags=cv2.INTER_LINEAR)
        mask = cv2.warpPerspective(np.ones_like(tex, np.float32), Hm, (Wb, Hb), flags=cv2.INTER_LINEAR)
        out = out * (1 - mask) + img
    out = cv2.resize(out, size, interpolation=cv2.INTER_AREA)
    rng = np.random.default_rng(seed)
    out = out + rng.normal(0, noise, out.shape)
    return np.clip(np.round(out), 0, 255).astype(np.uint8)


def hinge_planes(hinge_id, angle_rad, panel_mm, marker_mm, origin=(0.0, 0.0, 0.0), spin_rad=0.0):
    """Panels A (marker 2k, x < 0) and B (marker 2k+1) joined along the y axis through ``origin``, B folded by
    ``angle_rad`` (+ valley: rising toward +z, the marked front). Returns [(tex, mmpp, R, centre), ...]."""
    spin = rot_axis((0, 0, 1), spin_rad)
    o = np.asarray(origin, float)
    ta, mm = marker_panel(2 * hinge_id, panel_mm, marker_mm)
    tb, _ = marker_panel(2 * hinge_id + 1, panel_mm, marker_mm)
    RA = spin
    RB = spin @ rot_y(-angle_rad)
    cA = o + spin @ np.array([-panel_mm / 2, 0, 0])
    cB = o + RB @ np.array([panel_mm / 2, 0, 0])
    return [(ta, mm, RA, cA), (tb, mm, RB, cB)]


def bisector_camera(angle_rad, distance_mm, tilt_rad=0.0, spin_rad=0.0, target=(0, 0, 0)):
    """A camera looking at the hinge along the bisector of the two panels' normals, tipped by ``tilt_rad``
    about the hinge-perpendicular axis (so both markers are seen obliquely, not head-on)."""
    spin = rot_axis((0, 0, 1), spin_rad)
    d = spin @ rot_y(-angle_rad / 2) @ rot_axis((1, 0, 0), tilt_rad) @ np.array([0, 0, 1.0])
    tgt = np.asarray(target, float)
    return look_at(tgt + distance_mm * d, tgt, up=spin @ np.array([0, 1.0, 0]))


def charuco_planes(board, square_mm, R_world, center):
    sx, sy = board.getChessboardSize()
    ppm = 8
    img = board.generateImage((int(sx * square_mm * ppm), int(sy * square_mm * ppm)), marginSize=0, borderBits=1)
    return [(img, 1.0 / ppm, R_world, np.asarray(center, float))]


D_TRUE = np.array([-0.12, 0.05, 0.0005, -0.0003, 0.0])
_MAPS = {}


def distort(img, K=K_TRUE, D=D_TRUE):
    """The image a lens with distortion ``D`` would have made of the ideal pinhole image ``img``."""
    key = (img.shape, tuple(np.ravel(K)), tuple(D))
    if key not in _MAPS:
        h, w = img.shape
        xs, ys = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
        pts = np.stack([xs.ravel(), ys.ravel()], axis=1).reshape(-1, 1, 2)
        und = cv2.undistortPoints(pts, K, D, P=K, criteria=(cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 30, 1e-7))
        und = und.reshape(h, w, 2)
        _MAPS[key] = (und[..., 0].astype(np.float32), und[..., 1].astype(np.float32))
    mx, my = _MAPS[key]
    return cv2.remap(img, mx, my, interpolation=cv2.INTER_LINEAR, borderValue=110)
