"""The printer profile (``printer.yaml``): projector, build area, the five-layer stack, Z stage, light, serial.

Every key is checked against a schema with ranges; an unknown key is an error naming the file and the key with a
did-you-mean, Klipper style ("unknown key 'expsoure_s' in printer.yaml: stack.body_front; did you mean
'exposure_s'?"). Lengths in the YAML carry their unit in the key (``_um``, ``_mm``), times ``_s``.
"""

from __future__ import annotations

import difflib
import math
import pathlib
from dataclasses import dataclass, field

from drivers.gcode import command_problem
from drivers.job import EXPOSURE_CEILING_S
from fab.errors import FabError

LAYER_NAMES = ("body_front", "constraining_front", "body_back", "constraining_back")
GCODE_KEYS = (("z_stage", "home_gcode"), ("light", "on_gcode"), ("light", "off_gcode"))  # sent to the printer

class SameAs:
    """A default that copies another key of the same section."""

    def __init__(self, key: str):
        self.key = key


# key -> (type, lo, hi, default); default None = required. Nested dicts are sub-schemas.
_LAYER = {
    "thickness_um": (int, 1, 5000, None),
    "slice_um": (int, 1, 1000, None),
    "exposure_s": (float, 0.01, 600.0, None),
    "exposure_first_s": (float, 0.01, 600.0, SameAs("exposure_s")),
}
SCHEMA = {
    "name": (str, None, None, "printer"),
    "projector": {
        "width_px": (int, 16, 16384, None),
        "height_px": (int, 16, 16384, None),
        "pitch_x_um": (float, 1.0, 1000.0, None),
        "pitch_y_um": (float, 1.0, 1000.0, None),
        "orientation": (("landscape", "portrait"), None, None, "landscape"),
        "mirror_x": (bool, None, None, False),
        "mirror_y": (bool, None, None, False),
    },
    "build_area": {
        "width_mm": (float, 1.0, 2000.0, None),
        "height_mm": (float, 1.0, 2000.0, None),
        "edge_margin_mm": (float, 0.0, 100.0, 2.0),
    },
    "flip_axis": (("vertical", "horizontal"), None, None, "vertical"),
    "stack": {
        "film": {"thickness_um": (int, 1, 5000, None)},
        "body_front": _LAYER,
        "constraining_front": _LAYER,
        "body_back": _LAYER,
        "constraining_back": _LAYER,
    },
    "masks": {
        "supersample": (int, 1, 16, 4),
        "constraining_margin_mm": (float, 0.001, 20.0, 0.3),
        "fiducial_diameter_mm": (float, 0.1, 50.0, 2.0),
        "fiducial_inset_mm": (float, 0.0, 100.0, 3.0),
        "film_margin_mm": (float, 0.0, 100.0, 6.0),
        "min_panel_inradius_mm": (float, 0.0, 10.0, 0.0),
        "cut_clearance_mm": (float, 0.0, 10.0, 0.2),
    },
    "z_stage": {
        "min_um": (int, 0, 10_000_000, 0),
        "max_um": (int, 1, 10_000_000, None),
        "feed_mm_min": (float, 0.1, 10000.0, None),
        "home_gcode": (str, None, None, "G28 Z"),
    },
    "light": {
        "mode": (("gcode", "projector"), None, None, "gcode"),
        "on_gcode": (str, None, None, "M106 S255"),
        "off_gcode": (str, None, None, "M107"),
    },
    "serial": {"baud": (int, 300, 10_000_000, 115200)},
    "limits": {"max_exposure_s": (float, 0.01, EXPOSURE_CEILING_S, 120.0)},
    "sl1": {
        # "": SL1/SL1S where the projector is that printer's display, else the profile's name (fab.sl1)
        "printer_model": (str, None, None, ""),
        "printer_profile": (str, None, None, "fab4d"),
        "material_name": (str, None, None, "resin"),
    },
}


def _check(data, schema, where: str, source: str) -> dict:
    if not isinstance(data, dict):
        raise FabError(f"{source}: {where or 'top level'} must be a mapping, got {type(data).__name__}")
    for key in data:
        if key not in schema:
            near = difflib.get_close_matches(str(key), list(schema), n=1)
            hint = f"; did you mean '{near[0]}'?" if near else f"; known keys: {', '.join(schema)}"
            raise FabError(f"unknown key '{key}' in {source}" + (f": {where}" if where else "") + hint)
    out = {}
    for key, spec in schema.items():
        path = f"{where}.{key}" if where else key
        if isinstance(spec, dict):
            if key not in data:
                if all(not isinstance(v, dict) and v[3] is not None for v in spec.values()):
                    out[key] = _check({}, spec, path, source)
                    continue
                raise FabError(f"{source}: missing section '{path}'")
            out[key] = _check(data[key], spec, path, source)
            continue
        typ, lo, hi, default = spec
        if key not in data:
            if default is None:
                raise FabError(f"{source}: missing key '{path}'")
            out[key] = out[default.key] if isinstance(default, SameAs) else default
            continue
        out[key] = _value(data[key], typ, lo, hi, path, source)
    return out


def _value(v, typ, lo, hi, path, source):
    if isinstance(typ, tuple):
        if v not in typ:
            raise FabError(f"{source}: {path} must be one of {', '.join(typ)}, got {v!r}")
        return v
    if typ is bool:
        if not isinstance(v, bool):
            raise FabError(f"{source}: {path} must be true or false, got {v!r}")
        return v
    if typ is str:
        if not isinstance(v, str):
            raise FabError(f"{source}: {path} must be a string, got {v!r}")
        return v
    if (isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
            or (typ is int and float(v) != int(v))):
        raise FabError(f"{source}: {path} must be {'an integer' if typ is int else 'a finite number'}, got {v!r}")
    v = typ(v)
    if not (lo <= v <= hi):
        raise FabError(f"{source}: {path} = {v} is out of range [{lo}, {hi}]")
    return v


@dataclass(frozen=True)
class LayerSpec:
    """One printed layer of the stack: thickness, slice height (integer micrometres) and exposures (s)."""

    name: str
    thickness_um: int
    slice_um: int
    exposure_s: float
    exposure_first_s: float

    @property
    def n_slices(self) -> int:
        return -(-self.thickness_um // self.slice_um)

    @property
    def side(self) -> str:
        return self.name.split("_")[1]

    @property
    def kind(self) -> str:
        return self.name.split("_")[0]


@dataclass(frozen=True)
class PrinterProfile:
    """A checked printer profile. ``raw`` keeps every section as a dict with defaults filled in."""

    raw: dict
    source: str = "printer.yaml"
    layers: tuple = field(default=())

    @property
    def width_px(self) -> int:
        return self.raw["projector"]["width_px"]

    @property
    def height_px(self) -> int:
        return self.raw["projector"]["height_px"]

    @property
    def pitch_x_mm(self) -> float:
        return self.raw["projector"]["pitch_x_um"] / 1000.0

    @property
    def pitch_y_mm(self) -> float:
        return self.raw["projector"]["pitch_y_um"] / 1000.0

    @property
    def masks(self) -> dict:
        return self.raw["masks"]

    @property
    def film_thickness_um(self) -> int:
        return self.raw["stack"]["film"]["thickness_um"]

    def layer(self, name: str) -> LayerSpec:
        return next(lay for lay in self.layers if lay.name == name)

    def usable_area_mm(self) -> tuple[float, float]:
        """The area the pattern may occupy: the build area within the projected image, less the edge margin."""
        ba = self.raw["build_area"]
        w = min(ba["width_mm"], self.width_px * self.pitch_x_mm) - 2 * ba["edge_margin_mm"]
        h = min(ba["height_mm"], self.height_px * self.pitch_y_mm) - 2 * ba["edge_margin_mm"]
        return w, h


def profile_from_dict(data: dict, source: str = "printer.yaml") -> PrinterProfile:
    """Check ``data`` against the schema and build a :class:`PrinterProfile`.

    Raises
    ------
    FabError
        On an unknown key (with a did-you-mean), a missing key, a wrong type or a value out of range, a G-code
        string that cannot go on the line protocol (:func:`drivers.gcode.command_problem`), or an
        ``sl1.printer_model`` that names a Prusa printer whose display the projector is not
        (:func:`fab.sl1.printer_model`).
    """
    raw = _check(data, SCHEMA, "", source)
    layers = []
    for name in LAYER_NAMES:
        d = raw["stack"][name]
        if d["slice_um"] > d["thickness_um"]:
            raise FabError(f"{source}: stack.{name}.slice_um ({d['slice_um']}) exceeds its thickness_um "
                           f"({d['thickness_um']})")
        for k in ("exposure_s", "exposure_first_s"):
            if d[k] > raw["limits"]["max_exposure_s"]:
                raise FabError(f"{source}: stack.{name}.{k} = {d[k]} exceeds limits.max_exposure_s "
                               f"({raw['limits']['max_exposure_s']})")
        layers.append(LayerSpec(name, d["thickness_um"], d["slice_um"], d["exposure_s"], d["exposure_first_s"]))
    if raw["z_stage"]["min_um"] >= raw["z_stage"]["max_um"]:
        raise FabError(f"{source}: z_stage.min_um must be below z_stage.max_um")
    for section, key in GCODE_KEYS:
        command = raw[section][key]
        if section == "light" and raw["light"]["mode"] == "projector" and not command.strip():
            continue  # the image is the light: no command needed
        problem = command_problem(command)
        if problem:
            raise FabError(f"{source}: {section}.{key}: {command!r} {problem}")
    # these become `key = value` lines of the .sl1's config.ini and prusaslicer.ini
    for path, value in (("name", raw["name"]), *((f"sl1.{k}", v) for k, v in raw["sl1"].items())):
        if any(ord(c) < 32 or ord(c) == 127 for c in value):
            raise FabError(f"{source}: {path} must be one line without control characters, got {value!r}")
    profile = PrinterProfile(raw=raw, source=source, layers=tuple(layers))
    from fab.sl1 import printer_model

    printer_model(profile)  # a profile that claims a Prusa printer it does not match is refused here
    return profile


def load_profile(path) -> PrinterProfile:
    """Read and check a printer profile YAML file.

    Raises
    ------
    FabError
        If the file cannot be read or parsed, or fails the schema (see :func:`profile_from_dict`).
    """
    from fab.text_files import load_yaml

    path = pathlib.Path(path)
    data = load_yaml(path, "printer profile")
    return profile_from_dict(data or {}, source=str(path))
