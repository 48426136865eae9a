"""Export to Prusa's ``.sl1`` (printer-notes.md): a zip of ``config.ini``, ``prusaslicer.ini``, layer PNGs named
``<jobDir>%05d.png`` (0-based, 8-bit grayscale, white = cure) and RGBA thumbnails
``thumbnail/thumbnail400x400.png`` and ``thumbnail/thumbnail800x480.png``.

An .sl1 is one uninterrupted stack with a single layer height and exposure, so a job becomes one archive per side
of the film (the flip between them is an operator step the format cannot carry). Where a side's layers differ in
slice height or exposure, the archive takes the body layer's and the difference is returned as a warning.
Display geometry: ``display_pixels_x/_y`` and ``display_width/_height`` describe the image as stored (landscape) or,
for ``portrait``, the PrusaSlicer way: x along the display's long side, the images stored ``pixels_y`` wide.
"""

from __future__ import annotations

import datetime as _dt
import io
import zipfile

import cv2
import numpy as np
from PIL import Image


def _png(img: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".png", img, [cv2.IMWRITE_PNG_COMPRESSION, 1])
    return buf.tobytes()


def thumbnail(img: np.ndarray, size: tuple[int, int]) -> bytes:
    """An RGBA PNG of ``size`` (w, h): the mask letterboxed, cured pixels in orange on black."""
    w, h = size
    H, W = img.shape
    s = min(w / W, h / H)
    small = cv2.resize(img, (max(1, int(W * s)), max(1, int(H * s))), interpolation=cv2.INTER_AREA)
    rgba = np.zeros((h, w, 4), np.uint8)
    rgba[..., 3] = 255
    y0, x0 = (h - small.shape[0]) // 2, (w - small.shape[1]) // 2
    v = small.astype(np.float32) / 255
    tile = rgba[y0:y0 + small.shape[0], x0:x0 + small.shape[1]]
    tile[..., 0] = (255 * v).astype(np.uint8)
    tile[..., 1] = (140 * v).astype(np.uint8)
    tile[..., 2] = (30 * v).astype(np.uint8)
    bio = io.BytesIO()
    Image.fromarray(rgba, "RGBA").save(bio, format="PNG")
    return bio.getvalue()


def display_keys(profile) -> dict:
    """The prusaslicer.ini display keys for a profile."""
    pj = profile.raw["projector"]
    W, H = profile.width_px, profile.height_px
    px, py = profile.pitch_x_mm, profile.pitch_y_mm
    if pj["orientation"] == "portrait":
        dx, dy, wx, wy = H, W, H * py, W * px
    else:
        dx, dy, wx, wy = W, H, W * px, H * py
    return {"display_width": f"{wx:.6g}", "display_height": f"{wy:.6g}", "display_pixels_x": str(dx),
            "display_pixels_y": str(dy), "display_orientation": pj["orientation"],
            "display_mirror_x": str(int(pj["mirror_x"])), "display_mirror_y": str(int(pj["mirror_y"]))}


def write_sl1(path, job_dir_name: str, layers: list[dict], images: dict, profile, now=None) -> list[str]:
    """Write one side's layers to an .sl1 archive.

    Parameters
    ----------
    layers : the side's job layers (dicts with ``mask``, ``exposure_s``, ``z_um``, ``kind``), in print order.
    images : mask path -> (H, W) uint8 image.

    Returns
    -------
    Warnings (list of str) for what the format cannot carry.
    """
    now = now or _dt.datetime.now(_dt.timezone.utc)
    warnings = []
    heights = np.diff([layers[0]["z_um"] - layers[0]["slice_um"]] + [lay["z_um"] for lay in layers])
    layer_h = int(layers[0]["slice_um"])
    if len(set(heights.tolist())) > 1:
        warnings.append(f"{job_dir_name}: slice heights {sorted(set(heights.tolist()))} um differ; .sl1 carries "
                        f"one layerHeight ({layer_h} um)")
    exps = [lay["exposure_s"] for lay in layers]
    exp, exp_first = exps[1] if len(exps) > 1 else exps[0], exps[0]
    if len(set(exps[1:])) > 1:
        warnings.append(f"{job_dir_name}: exposures {sorted(set(exps[1:]))} s differ; .sl1 carries one expTime "
                        f"({exp} s)")
    area_mm2 = {k: float(v.sum(dtype=np.float64)) / 255 * profile.pitch_x_mm * profile.pitch_y_mm
                for k, v in images.items()}
    used_ml = sum(area_mm2[lay["mask"]] * lay["slice_um"] / 1000 for lay in layers) / 1000
    cfg = {"action": "print", "jobDir": job_dir_name, "layerHeight": f"{layer_h / 1000:.6g}",
           "expTime": f"{exp:.6g}", "expTimeFirst": f"{exp_first:.6g}",
           "numFade": str(profile.raw["sl1"]["num_fade"]), "numFast": str(len(layers)), "numSlow": "0",
           "printerModel": profile.raw["sl1"]["printer_model"],
           "printerProfile": profile.raw["sl1"]["printer_profile"],
           "materialName": profile.raw["sl1"]["material_name"],
           "printTime": f"{sum(exps) + 5.0 * len(layers):.1f}", "usedMaterial": f"{used_ml:.4f}",
           "fileCreationTimestamp": now.strftime("%Y-%m-%d at %H:%M:%S UTC")}
    ps = {"printer_technology": "SLA", "printer_model": profile.raw["sl1"]["printer_model"],
          "layer_height": f"{layer_h / 1000:.6g}", "exposure_time": f"{exp:.6g}",
          "initial_exposure_time": f"{exp_first:.6g}", **display_keys(profile)}
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED, compresslevel=1) as z:
        z.writestr("config.ini", "".join(f"{k} = {v}\n" for k, v in cfg.items()))
        z.writestr("prusaslicer.ini", "".join(f"{k} = {v}\n" for k, v in ps.items()))
        png_cache = {}
        for i, lay in enumerate(layers):
            if lay["mask"] not in png_cache:
                png_cache[lay["mask"]] = _png(images[lay["mask"]])
            z.writestr(f"{job_dir_name}{i:05d}.png", png_cache[lay["mask"]], compress_type=zipfile.ZIP_STORED)
        first = images[layers[0]["mask"]]
        z.writestr("thumbnail/thumbnail400x400.png", thumbnail(first, (400, 400)))
        z.writestr("thumbnail/thumbnail800x480.png", thumbnail(first, (800, 480)))
    return warnings


def read_sl1(path) -> dict:
    """Read an .sl1 back: ``config`` and ``prusaslicer`` dicts, ``layers`` (list of (H, W) uint8 in name order),
    ``thumbnails`` (name -> PIL image)."""
    def ini(text):
        return {k.strip(): v.strip() for k, v in (ln.split("=", 1) for ln in text.splitlines() if "=" in ln)}

    with zipfile.ZipFile(path) as z:
        cfg = ini(z.read("config.ini").decode())
        ps = ini(z.read("prusaslicer.ini").decode())
        names = sorted(n for n in z.namelist() if n.startswith(cfg["jobDir"]) and n.endswith(".png")
                       and "/" not in n)
        layers = []
        for n in names:
            im = Image.open(io.BytesIO(z.read(n)))
            if im.mode != "L":
                raise ValueError(f"{path}: {n} is {im.mode}, not 8-bit grayscale")
            layers.append(np.asarray(im))
        thumbs = {n: Image.open(io.BytesIO(z.read(n))) for n in z.namelist() if n.startswith("thumbnail/")}
    return {"config": cfg, "prusaslicer": ps, "layers": layers, "names": names, "thumbnails": thumbs}
