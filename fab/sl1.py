"""Export to Prusa's ``.sl1`` (printer-notes.md): a zip of ``config.ini``, ``prusaslicer.ini``, layer PNGs named
``<jobDir>%05d.png`` (0-based, 8-bit grayscale, white = cure) and RGBA thumbnails
``thumbnail/thumbnail400x400.png`` and ``thumbnail/thumbnail800x480.png``.

An .sl1 is one uninterrupted stack with a single layer height and exposure, so a job becomes one archive per side
of the film (the flip between them is an operator step the format cannot carry). Where a side's layers differ in
slice height or exposure, the archive takes the body layer's and the difference is returned as a warning; so is
the film's Z offset, which the format cannot carry either (its first layer is cured one layer height above the
vat floor, the job's on top of the film).

The keys are written so that the archive's readers agree with the job (docs/fabrication.md, ".sl1"):

- ``numFade`` is the number of leading layers at the first exposure. UVtools takes it as the bottom layer count
  (layers ``i < numFade`` get ``expTimeFirst``); Prusa's printer firmware (slafw) cures layer 0 with
  ``expTimeFirst``, fades over layers ``1 .. numFade - 2`` and raises values below its minimum of 2 to 2. With
  the job's one first-exposure layer, ``numFade = 1`` gives layer 0 the first exposure and every later layer the
  normal one in both.
- ``printerModel`` names the Prusa printer only for that printer's display (:data:`PRUSA_DISPLAYS`); any other
  projector gets the printer profile's ``name``, so that an SL1 refuses the archive instead of printing images
  that do not fit its screen.
- Numbers are plain decimals (no exponent: slafw reads ``1e-05`` as a string), every key once (slafw parses
  config.ini as TOML, PrusaSlicer's INI reader refuses a repeated key), and the job name is one that every reader
  maps back to the layer files (:func:`job_name_problem`).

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

from fab.errors import FabError

# Prusa's MSLA printers, by the images their firmware shows: (width_px, height_px) as stored, pixel pitch in um
PRUSA_DISPLAYS = {"SL1": ((1440, 2560), 47.25), "SL1S": ((1620, 2560), 50.0)}

# layer files are <jobDir>%05d.png, which the readers sort by name
MAX_LAYERS = 100_000


def _png(img: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".png", img, [cv2.IMWRITE_PNG_COMPRESSION, 1])
    return buf.tobytes()


def _dec(x: float) -> str:
    """A plain decimal, at most 6 places, no exponent: ``0.05``, ``12``, ``0.000123``."""
    t = f"{float(x):.6f}".rstrip("0").rstrip(".")
    return "0" if t in ("", "-0") else t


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


def job_name_problem(name: str) -> str | None:
    """Why ``name`` cannot name a job's .sl1 archives (it becomes ``jobDir`` and the layer files' prefix), or None.

    Refused: an empty name, path separators (the layer files would land in a folder the readers do not look in),
    line breaks and other control characters, ``=`` and ``"`` (they break the ``key = value`` lines of config.ini,
    which slafw reads as TOML), white space at either end (every reader trims ``jobDir``, so it would no longer
    match the layer files) and ``thumbnail`` (PrusaSlicer's import skips every file whose name holds it, UVtools
    every file whose name starts with it).
    """
    if not name:
        return "it is empty"
    for ch, what in (("/", "a path separator '/'"), ("\\", "a path separator '\\'"), ("=", "'='"),
                     ('"', "a double quote")):
        if ch in name:
            return f"it holds {what}"
    if any(ord(c) < 32 or ord(c) == 127 for c in name):
        return "it holds a line break or another control character"
    if name != name.strip():
        return "it begins or ends with white space"
    if "thumbnail" in name.lower():
        return "it holds 'thumbnail' (PrusaSlicer and UVtools take such files for previews)"
    return None


def printer_model(profile) -> str:
    """The ``printerModel`` to write: the profile's ``sl1.printer_model``, else SL1/SL1S where the images are that
    printer's display (:data:`PRUSA_DISPLAYS`), else the profile's ``name``.

    Raises
    ------
    FabError
        If ``sl1.printer_model`` names a Prusa printer whose display the projector does not match.
    """
    size = (profile.width_px, profile.height_px)
    pitch_um = profile.raw["projector"]["pitch_x_um"], profile.raw["projector"]["pitch_y_um"]

    def fits(model):
        want, p = PRUSA_DISPLAYS[model]
        return size == want and all(abs(q - p) <= 0.01 * p for q in pitch_um)

    given = profile.raw["sl1"]["printer_model"]
    if given:
        if given in PRUSA_DISPLAYS and not fits(given):
            (w, h), p = PRUSA_DISPLAYS[given]
            raise FabError(f"{profile.source}: sl1.printer_model {given} is the Prusa {given} ({w} x {h} px at "
                           f"{p:g} um), but the projector is {size[0]} x {size[1]} px at {pitch_um[0]:g} um; "
                           f"its firmware would print images that do not fit its screen: remove the key (the "
                           f"archive then names the printer '{profile.raw['name']}') or give your printer's name")
        return given
    return next((m for m in PRUSA_DISPLAYS if fits(m)), profile.raw["name"])


def display_keys(profile) -> dict:
    """The prusaslicer.ini display keys for a profile."""
    pj = profile.raw["projector"]
    W, H = profile.width_px, profile.height_px
    px, py = profile.pitch_x_mm, profile.pitch_y_mm
    if pj["orientation"] == "portrait":
        dx, dy, wx, wy = H, W, H * py, W * px
    else:
        dx, dy, wx, wy = W, H, W * px, H * py
    return {"display_width": _dec(wx), "display_height": _dec(wy), "display_pixels_x": str(dx),
            "display_pixels_y": str(dy), "display_orientation": pj["orientation"],
            "display_mirror_x": str(int(pj["mirror_x"])), "display_mirror_y": str(int(pj["mirror_y"]))}


def first_exposure_layers(exposures: list[float]) -> int:
    """``numFade``: the leading layers at the first exposure, at least 1 (layer 0 always takes ``expTimeFirst``).

    Where the first exposure equals the normal one (the layer after the leading run) only layer 0 is counted.
    """
    n = 1
    while n < len(exposures) and exposures[n] == exposures[0]:
        n += 1
    return 1 if n == len(exposures) else n


def write_sl1(path, job_dir_name: str, layers: list[dict], images: dict, profile, now=None) -> list[str]:
    """Write one side's layers to an .sl1 archive.

    Parameters
    ----------
    layers : the side's job layers (dicts with ``mask``, ``exposure_s``, ``z_um``, ``slice_um``, ``kind``), in
        print order.
    images : mask path -> (H, W) uint8 image.

    Returns
    -------
    Warnings (list of str) for what the format cannot carry.

    Raises
    ------
    FabError
        If ``job_dir_name`` cannot name the archive's files (:func:`job_name_problem`), there are more layers
        than five-digit file names hold, or the profile claims a Prusa printer it does not match.
    """
    problem = job_name_problem(job_dir_name)
    if problem:
        raise FabError(f"cannot name the .sl1 files {job_dir_name!r}: {problem}")
    if not 0 < len(layers) < MAX_LAYERS:
        raise FabError(f"{job_dir_name}: {len(layers)} layers; an .sl1 holds 1 to {MAX_LAYERS - 1}")
    now = now or _dt.datetime.now(_dt.timezone.utc)
    model = printer_model(profile)
    warnings = []
    heights = np.diff([layers[0]["z_um"] - layers[0]["slice_um"]] + [lay["z_um"] for lay in layers])
    layer_h = int(layers[0]["slice_um"])
    if len(set(heights.tolist())) > 1:
        warnings.append(f"{job_dir_name}: slice heights {sorted(set(heights.tolist()))} um differ; .sl1 carries "
                        f"one layerHeight ({layer_h} um)")
    offset_um = int(layers[0]["z_um"]) - layer_h
    if offset_um:
        under = "the film and the front's layers" if layers[0].get("side") == "back" else "the film"
        warnings.append(f"{job_dir_name}: an .sl1 has no Z offset: it cures its first layer at Z {layer_h} um, "
                        f"the job at Z {layers[0]['z_um']} um, on top of {under}; a printer reading it must have "
                        f"its Z zero {offset_um} um above the vat floor")
    exps = [lay["exposure_s"] for lay in layers]
    num_fade = first_exposure_layers(exps)
    exp_first = exps[0]
    exp = exps[num_fade] if num_fade < len(exps) else exps[0]
    later = exps[num_fade:]
    if len(set(later)) > 1:
        odd = [i for i in range(num_fade, len(exps)) if exps[i] != exp]
        warnings.append(f"{job_dir_name}: exposures {sorted(set(later))} s differ after the first layer; .sl1 "
                        f"carries one expTime ({_dec(exp)} s), so layer(s) {', '.join(map(str, odd[:10]))} get "
                        f"{_dec(exp)} s instead of their own")
    if num_fade > 1:
        warnings.append(f"{job_dir_name}: layers 0-{num_fade - 1} take the first exposure ({_dec(exp_first)} s); "
                        f"UVtools reads numFade = {num_fade} so, but Prusa's firmware gives it to layer 0 alone and "
                        f"fades the next {num_fade - 2} layer(s) to {_dec(exp)} s")
    area_mm2 = {k: float(v.sum(dtype=np.float64)) / 255 * profile.pitch_x_mm * profile.pitch_y_mm
                for k, v in images.items()}
    used_ml = sum(area_mm2[lay["mask"]] * lay["slice_um"] / 1000 for lay in layers) / 1000
    cfg = {"action": "print", "jobDir": job_dir_name, "layerHeight": _dec(layer_h / 1000),
           "layerHeightFirst": _dec(layer_h / 1000),
           "expTime": _dec(exp), "expTimeFirst": _dec(exp_first),
           "numFade": str(num_fade), "numFast": str(len(layers)), "numSlow": "0",
           "printerModel": model,
           "printerProfile": profile.raw["sl1"]["printer_profile"],
           "materialName": profile.raw["sl1"]["material_name"],
           "printTime": f"{sum(exps) + 5.0 * len(layers):.1f}", "usedMaterial": f"{used_ml:.4f}",
           "fileCreationTimestamp": now.strftime("%Y-%m-%d at %H:%M:%S UTC")}
    ps = {"printer_technology": "SLA", "printer_model": model,
          "layer_height": _dec(layer_h / 1000), "initial_layer_height": _dec(layer_h / 1000),
          "exposure_time": _dec(exp), "initial_exposure_time": _dec(exp_first), "faded_layers": str(num_fade),
          **display_keys(profile)}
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
