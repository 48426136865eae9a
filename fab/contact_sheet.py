"""A contact sheet: every distinct mask, a 1:1 crop of the front body mask, and the cut file, on one PNG."""

from __future__ import annotations

import cv2
import numpy as np


def _tile(img, size, label):
    w, h = size
    H, W = img.shape[:2]
    s = min(w / W, (h - 24) / H)
    small = cv2.resize(img, (max(1, int(W * s)), max(1, int(H * s))), interpolation=cv2.INTER_AREA)
    if small.ndim == 2:
        small = cv2.cvtColor(small, cv2.COLOR_GRAY2BGR)
    t = np.full((h, w, 3), 40, np.uint8)
    y0, x0 = 24 + (h - 24 - small.shape[0]) // 2, (w - small.shape[1]) // 2
    t[y0:y0 + small.shape[0], x0:x0 + small.shape[1]] = small
    cv2.putText(t, label, (6, 17), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
    return t


def cut_preview(loops_px, outline_px, fid_px, fid_r_px, shape) -> np.ndarray:
    """The cut file drawn in the build-plane frame at projector resolution (BGR)."""
    img = np.zeros(shape + (3,), np.uint8)
    cv2.polylines(img, [np.round(outline_px).astype(np.int32)], True, (255, 80, 0), 3)
    cv2.polylines(img, [np.round(L).astype(np.int32) for L in loops_px], True, (0, 0, 255), 3)
    for c in fid_px:
        cv2.circle(img, tuple(int(v) for v in np.round(c)), max(2, int(fid_r_px)), (0, 200, 0), 3)
    return img


def _roi(imgs, pad=20):
    """The box (r0, r1, c0, c1) holding every non-black pixel of all images, padded."""
    acc = np.zeros(imgs[0].shape[:2], bool)
    for m in imgs:
        acc |= (m if m.ndim == 2 else m.max(2)) > 0
    rows, cols = np.nonzero(acc.any(1))[0], np.nonzero(acc.any(0))[0]
    if not len(rows):
        return 0, acc.shape[0], 0, acc.shape[1]
    return (max(0, rows[0] - pad), min(acc.shape[0], rows[-1] + pad + 1),
            max(0, cols[0] - pad), min(acc.shape[1], cols[-1] + pad + 1))


def contact_sheet(masks: dict, cut_img: np.ndarray, crop_centre_px, tile=(480, 294)) -> np.ndarray:
    """Arrange the masks (name -> gray image), a 1:1 crop and the cut preview in a 3 x 2 grid (BGR).

    Every tile shows the same region of the image (the box of everything cured or cut), so tiles compare.
    """
    r0, r1, c0, c1 = _roi(list(masks.values()) + [cut_img])
    tiles = [_tile(m[r0:r1, c0:c1], tile, n) for n, m in masks.items()]
    front = next(iter(masks.values()))
    cx, cy = (int(v) for v in crop_centre_px)
    hw, hh = tile[0] // 2, (tile[1] - 24) // 2
    x0, y0 = max(0, min(cx - hw, front.shape[1] - 2 * hw)), max(0, min(cy - hh, front.shape[0] - 2 * hh))
    tiles.append(_tile(front[y0:y0 + 2 * hh, x0:x0 + 2 * hw], tile, f"{next(iter(masks))} 1:1 crop"))
    tiles.append(_tile(cut_img[r0:r1, c0:c1], tile, "film cut (red), outline (blue), fiducials"))
    while len(tiles) % 3:
        tiles.append(np.full((tile[1], tile[0], 3), 40, np.uint8))
    rows = [np.hstack(tiles[i:i + 3]) for i in range(0, len(tiles), 3)]
    return np.vstack(rows)
