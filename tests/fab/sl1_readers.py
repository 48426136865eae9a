"""The .sl1 archive as its readers read it, rule by rule: UVtools (UVtools.Core/FileFormats/SL1File.cs), Prusa's
printer firmware (slafw: slafw/project/project.py, slafw/configs/ini.py, value.py, project.py) and PrusaSlicer's
import (src/libslic3r/Format/SL1.cpp). Written from reading those sources (2026-12), not copied: each function
applies one reader's rules and raises ``ReaderError`` where that reader would refuse or crash.

These are deliberately independent of ``fab.sl1.read_sl1``: the point is what other programs make of the file.
"""

from __future__ import annotations

import datetime as _dt
import io
import os
import re
import tomllib
import zipfile

import numpy as np
from PIL import Image


class ReaderError(Exception):
    """The reader would refuse the archive (or fail on it)."""


# ---------------------------------------------------------------------------------------------------- UVtools

# the properties UVtools' four config classes have for the keys an .sl1 carries, with their C# types
_UV_TYPES = {
    "OutputConfig": {"Action": "string", "JobDir": "string", "ExpTime": "float", "ExpTimeFirst": "float",
                     "ExpUserProfile": "float", "FileCreationTimestamp": "string", "Hollow": "byte",
                     "LayerHeight": "float", "MaterialName": "string", "NumFade": "ushort", "NumFast": "uint",
                     "NumSlow": "ushort", "PrintProfile": "string", "PrintTime": "float", "PrinterModel": "string",
                     "PrinterProfile": "string", "PrinterVariant": "string", "PrusaSlicerVersion": "string",
                     "UsedMaterial": "float"},
    "Printer": {"PrinterTechnology": "string", "PrinterModel": "string", "PrinterVariant": "string",
                "DisplayWidth": "float", "DisplayHeight": "float", "DisplayPixelsX": "uint",
                "DisplayPixelsY": "uint", "DisplayOrientation": "string", "DisplayMirrorX": "byte",
                "DisplayMirrorY": "byte", "MaxPrintHeight": "float"},
    "Material": {"InitialLayerHeight": "float", "ExposureTime": "float", "InitialExposureTime": "float"},
    "Print": {"LayerHeight": "float", "FadedLayers": "ushort"},
}
_CS_FLOAT = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")
_CS_RANGE = {"byte": 255, "ushort": 65535, "uint": 4294967295}


def _cs_parse(kind: str, text: str, key: str):
    """C#'s invariant-culture Parse for the types above: a FormatException or OverflowException is a crash."""
    if kind == "string":
        return text
    if kind == "float":
        if not _CS_FLOAT.fullmatch(text):
            raise ReaderError(f"UVtools: {key} = {text!r} is not a float")
        return float(text)
    if not re.fullmatch(r"\+?\d+", text) or int(text) > _CS_RANGE[kind]:
        raise ReaderError(f"UVtools: {key} = {text!r} is not a {kind}")
    return int(text)


def uvtools_read(path) -> dict:
    """The archive as UVtools decodes it.

    Every entry whose file name ends in ``.ini`` is read line by line; a line splits at its first ``=``, both
    sides trimmed; the key becomes a member name by capitalising each ``_``-separated part
    (``display_pixels_x`` -> ``DisplayPixelsX``, ``expTimeFirst`` -> ``ExpTimeFirst``) and is set, parsed to the
    member's type, on every config class that has it (so ``layer_height`` in prusaslicer.ini also sets the
    output config's ``LayerHeight``; later entries win). config.ini and prusaslicer.ini must both be there. The
    layer count is ``NumSlow + NumFast``; every ``.png`` entry whose file name does not start with ``thumbnail``
    is layer ``int(name[-9:-4])``. Bottom layers are ``NumFade``: layer i gets ``ExpTimeFirst`` for
    ``i < NumFade``, else ``ExpTime``.

    Returns ``exposures_s``, ``heights_mm`` (per layer), ``resolution``, ``display_mm``, ``mirror``, ``layers``
    (images by index), ``missing_keys`` (keys no member took), ``configs``.
    """
    configs = {c: {} for c in _UV_TYPES}
    ini_names, missing = [], set()
    with zipfile.ZipFile(path) as z:
        entries = z.infolist()
        for e in entries:
            name = e.filename.rsplit("/", 1)[-1]
            if not name.endswith(".ini"):
                continue
            ini_names.append(name)
            for line in z.read(e).decode("utf-8").splitlines():
                kv = line.split("=", 1)
                if len(kv) < 2:
                    continue
                key, value = kv[0].strip(), kv[1].strip()
                member = "".join(p[:1].upper() + p[1:] for p in key.split("_"))
                found = False
                for cls, props in _UV_TYPES.items():
                    if member in props:
                        configs[cls][member] = _cs_parse(props[member], value, key)
                        found = True
                if not found:
                    missing.add(key)
        for required in ("config.ini", "prusaslicer.ini"):
            if required not in ini_names:
                raise ReaderError(f"UVtools: Malformed file: {required} is missing.")
        out = configs["OutputConfig"]
        count = out.get("NumSlow", 0) + out.get("NumFast", 0)
        layers = [None] * count
        for e in entries:
            name = e.filename.rsplit("/", 1)[-1]
            if not name.endswith(".png") or name.startswith("thumbnail"):
                continue
            digits = name[-9:-4]
            if not digits.isdigit():
                raise ReaderError(f"UVtools: {e.filename}: no layer number before .png")
            i = int(digits)
            if i >= count:
                raise ReaderError(f"UVtools: {e.filename}: layer {i} but NumSlow + NumFast = {count}")
            layers[i] = np.asarray(Image.open(io.BytesIO(z.read(e))).convert("L"))
    if any(im is None for im in layers):
        raise ReaderError(f"UVtools: layers {[i for i, im in enumerate(layers) if im is None]} have no image")
    bottom = out.get("NumFade", 0)
    pr = configs["Printer"]
    return {"exposures_s": [out["ExpTimeFirst"] if i < bottom else out["ExpTime"] for i in range(count)],
            "heights_mm": [out["LayerHeight"]] * count, "resolution": (pr["DisplayPixelsX"], pr["DisplayPixelsY"]),
            "display_mm": (pr["DisplayWidth"], pr["DisplayHeight"]),
            "mirror": (pr["DisplayMirrorX"], pr["DisplayMirrorY"]), "layers": layers, "missing_keys": missing,
            "configs": configs}


# ------------------------------------------------------------------------------------------------------ slafw

# slafw's ProjectConfig: file key -> (type, default, minimum, maximum)
_SLAFW_KEYS = {
    "jobDir": ("text", "no project", None, None), "expTime": ("float", 8.0, None, None),
    "expTimeFirst": ("float", 35.0, None, None), "expUserProfile": ("int", 0, 0, 1),
    "layerHeight": ("float", -1.0, None, None), "stepnum": ("int", 40, None, None),
    "layerHeightFirst": ("float", 0.05, None, None), "numFade": ("int", 10, 2, 200),
    "usedMaterial": ("float", 0.0, None, None), "numSlow": ("int", 0, None, None), "numFast": ("int", 0, None, None),
    "action": ("text", None, None, None), "fileCreationTimestamp": ("text", None, None, None),
    "printProfile": ("text", None, None, None), "materialName": ("text", None, None, None),
    "printerProfile": ("text", None, None, None), "printerModel": ("text", "SL1", None, None),
    "printerVariant": ("text", "default", None, None), "printTime": ("float", 0.0, None, None),
    "prusaSlicerVersion": ("text", None, None, None),
}
_VAR = re.compile(r"(?P<name>\w+) *= *(?P<value>.+)")
_NOT_A_STRING = re.compile(r'\Atrue\Z|\Afalse\Z|\A[0-9.-]+\Z|\A".*"\Z|\A\[ *(?:[0-9.-]+ *, *)+[0-9.-]+ *,? *]\Z')


def _slafw_toml_text(text: str) -> tuple[str, list[str]]:
    """slafw's preprocessing of config.ini into TOML, and the lines it ignores (with a warning)."""
    lines, ignored = [], []
    for line in text.replace("\r\n", "\n").replace("\r", "\n").split("\n"):
        line = line.strip()
        if not line or re.match(r"#.*", line):
            continue
        m = _VAR.match(line)
        if not m:
            ignored.append(line)
            continue
        name, value = m.group("name").strip(), m.group("value").strip()
        kind = next((v[0] for k, v in _SLAFW_KEYS.items() if k == name or k.lower() == name), None)
        if kind == "text":
            if not re.fullmatch(r'".*"|\[ *(?:[0-9.-]+ *, *)+[0-9.-]+ *,? *]', value):
                value = f'"{value}"'
        else:
            value = re.sub(r"^(on|yes)$", "true", value)
            value = re.sub(r"^(off|no)$", "false", value)
            if not _NOT_A_STRING.search(value):
                value = f'"{value}"'
        lines.append(f"{name} = {value}")
    return "\n".join(lines), ignored


def slafw_read(path, printer_model: str) -> dict:
    """The archive as slafw opens it on a printer of ``printer_model`` (``SL1``, ``SL1S``).

    No config.json: config.ini is made TOML (every ``name = value`` line with ``name`` a word; text values quoted,
    numbers kept as they are, anything else quoted) and parsed by a TOML parser (a repeated key is an error);
    each known key must then have its type (int for ``numFade``, ``numFast``; float or int for the times and
    heights; text for the names), numbers outside a key's range are moved to its bound (``numFade`` to
    2..200). A ``printerModel`` other than the printer's is refused. Layers are the entries ending in ``.png``
    (any case) whose name without extension starts with ``jobDir``, sorted by name; layer 0 is
    ``layerHeightFirst`` (default 0.05 mm) high, the rest ``layerHeight``. Layer 0 takes ``expTimeFirst``,
    layers ``1 .. numFade - 2`` fade linearly towards ``expTime``, the rest take ``expTime`` (in whole ms).

    Returns ``config`` (the typed values), ``exposures_s``, ``heights_mm``, ``names``, ``modes`` (PIL modes of
    the layer images), ``ignored_lines``, ``created`` (the parsed timestamp).
    """
    with zipfile.ZipFile(path) as z:
        names = z.namelist()
        if "config.json" in names:
            raise ReaderError("slafw: this reader models config.ini archives only")
        text, ignored = _slafw_toml_text(z.read("config.ini").decode("utf-8"))
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ReaderError(f"slafw: Failed to decode config content: {exc}") from None
        cfg = {}
        for key, (kind, default, lo, hi) in _SLAFW_KEYS.items():
            v = next((data[k] for k in data if k == key or k == key.lower()), None)
            if v is None:
                cfg[key] = default
                continue
            ok = {"text": isinstance(v, str), "int": isinstance(v, int) and not isinstance(v, bool),
                  "float": isinstance(v, (int, float)) and not isinstance(v, bool)}[kind]
            if not ok:
                raise ReaderError(f"slafw: Setting config value {key} to {v!r} failed")
            if lo is not None and v < lo:
                v = lo
            if hi is not None and v > hi:
                v = hi
            cfg[key] = float(v) if kind == "float" else v
        if cfg["printerModel"] != printer_model:
            raise ReaderError(f"slafw: Wrong printer model '{cfg['printerModel']}', expected '{printer_model}'")
        layers = sorted(n for n in names if os.path.splitext(n)[1].lower() == ".png"
                        and os.path.splitext(n)[0].startswith(cfg["jobDir"]))
        if not layers:
            raise ReaderError("slafw: Not enough layers")
        modes = [Image.open(io.BytesIO(z.read(n))).mode for n in layers]
    first_ms, exp_ms = int(cfg["expTimeFirst"] * 1e3), int(cfg["expTime"] * 1e3)
    fade = cfg["numFade"]
    loss = (first_ms - exp_ms) / (fade - 1)
    times = [first_ms if i == 0 else int(first_ms - i * loss) if i < fade - 1 else exp_ms for i in range(len(layers))]
    h = cfg["layerHeight"] if cfg["layerHeight"] > 0.0099 else None
    if h is None:
        raise ReaderError("slafw: no layerHeight (stepnum is not modelled)")
    created = _dt.datetime.strptime(cfg["fileCreationTimestamp"], "%Y-%m-%d at %H:%M:%S %Z") \
        if cfg["fileCreationTimestamp"] else None
    return {"config": cfg, "exposures_s": [t / 1000 for t in times],
            "heights_mm": [cfg["layerHeightFirst"]] + [h] * (len(layers) - 1), "names": layers, "modes": modes,
            "ignored_lines": ignored, "created": created}


# ------------------------------------------------------------------------------------------------ PrusaSlicer

_PS_TYPES = {"display_pixels_x": "int", "display_pixels_y": "int", "display_width": "float",
             "display_height": "float", "display_mirror_x": "bool", "display_mirror_y": "bool",
             "display_orientation": ("landscape", "portrait"), "layer_height": "float",
             "initial_layer_height": "float", "exposure_time": "float", "initial_exposure_time": "float",
             "faded_layers": "int", "printer_technology": ("FFF", "SLA"), "printer_model": "string"}
_PS_REQUIRED = ("display_pixels_x", "display_pixels_y", "display_width", "display_height", "display_mirror_x",
                "display_mirror_y", "display_orientation", "layer_height", "initial_layer_height")


def _boost_ini(text: str, what: str) -> dict:
    """boost::property_tree's read_ini on a file without sections: ``;``/``#`` comments, every other non-empty
    line ``key = value`` (trimmed) with a key, each key once."""
    out = {}
    for n, line in enumerate(text.splitlines(), 1):
        line = line.strip()
        if not line or line[0] in ";#":
            continue
        if line[0] == "[":
            raise ReaderError(f"PrusaSlicer: {what}:{n}: sections are not expected here")
        if "=" not in line:
            raise ReaderError(f"PrusaSlicer: {what}:{n}: '=' character not found in line")
        key, value = line.split("=", 1)
        key = key.strip()
        if not key:
            raise ReaderError(f"PrusaSlicer: {what}:{n}: key expected")
        if key in out:
            raise ReaderError(f"PrusaSlicer: {what}:{n}: duplicate key name")
        out[key] = value.strip()
    return out


def prusaslicer_import(path) -> dict:
    """The archive as PrusaSlicer's "Import SL1 archive" reads it.

    Entry names are compared lower-cased; every entry whose name holds ``thumbnail`` is skipped; config.ini and
    prusaslicer.ini are read as INI; every ``.png`` is a slice, in name order. The profile's options are
    deserialized by type (ints, floats, ``0``/``1`` booleans, enums; unknown keys ignored, a bad value is an
    error); the display keys and ``layer_height``, ``initial_layer_height`` must be there ("Invalid SL1 file"),
    and config.ini's ``jobDir``. The pixel size is ``display_width / (display_pixels_x - 1)``.

    Returns ``profile`` (typed), ``config``, ``slices`` (images in order), ``heights_mm``, ``pixel_mm``.
    """
    config = profile = None
    images = []
    with zipfile.ZipFile(path) as z:
        for e in z.infolist():
            name = e.filename.lower()
            if "thumbnail" in name:
                continue
            if name == "config.ini":
                config = _boost_ini(z.read(e).decode("utf-8"), "config.ini")
            if name == "prusaslicer.ini":
                profile = _boost_ini(z.read(e).decode("utf-8"), "prusaslicer.ini")
            if os.path.splitext(name)[1] == ".png":
                images.append((name, np.asarray(Image.open(io.BytesIO(z.read(e))).convert("L"))))
    if config is None or profile is None:
        raise ReaderError("PrusaSlicer: config.ini or prusaslicer.ini missing")
    typed = {}
    for key, value in profile.items():
        kind = _PS_TYPES.get(key)
        if kind is None:
            continue
        if isinstance(kind, tuple):
            if value not in kind:
                raise ReaderError(f"PrusaSlicer: {key} = {value!r}: not one of {kind}")
            typed[key] = value
        elif kind == "bool":
            if value not in ("0", "1"):
                raise ReaderError(f"PrusaSlicer: {key} = {value!r}: not a boolean")
            typed[key] = value == "1"
        elif kind == "int":
            if not re.fullmatch(r"[-+]?\d+", value):
                raise ReaderError(f"PrusaSlicer: {key} = {value!r}: not an int")
            typed[key] = int(value)
        elif kind == "float":
            if not _CS_FLOAT.fullmatch(value):
                raise ReaderError(f"PrusaSlicer: {key} = {value!r}: not a float")
            typed[key] = float(value)
        else:
            typed[key] = value
    missing = [k for k in _PS_REQUIRED if k not in typed]
    if missing or "jobDir" not in config:
        raise ReaderError(f"PrusaSlicer: Invalid SL1 file (missing {missing or ['jobDir']})")
    images.sort(key=lambda t: t[0])
    n = len(images)
    return {"profile": typed, "config": config, "slices": [im for _, im in images],
            "heights_mm": [typed["initial_layer_height"]] + [typed["layer_height"]] * (n - 1),
            "pixel_mm": (typed["display_width"] / (typed["display_pixels_x"] - 1),
                         typed["display_height"] / (typed["display_pixels_y"] - 1))}
