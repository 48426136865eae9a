"""The printer profile (``printer.yaml``): projector, build area, the five-layer stack, Z stage, light, serial.

Every key is checked against a schema with ranges; an unknown key is an error naming the file and the key with a
did-you-mean, Klipper style ("unknown key 'expsoure_s' in printer.yaml: stack.body_front; did you mean
'exposure_s'?"). Lengths in the YAML carry their unit in the key (``_um``, ``_mm``), times ``_s``.
"""

from __future__ import annotations

import json
import pathlib
from dataclasses import dataclass, field

from drivers.gcode import command_problem
from drivers.job import EXPOSURE_CEILING_S
from fab.config_keys import Key, SameAs, Section, check, json_schema
from fab.errors import FabError

LAYER_NAMES = ("body_front", "constraining_front", "body_back", "constraining_back")
GCODE_KEYS = (("z_stage", "home_gcode"), ("light", "on_gcode"), ("light", "off_gcode"))  # sent to the printer


def _layer(doc: str) -> Section:
    return Section(doc, {
        "thickness_um": Key(int, "the layer's thickness", 1, 5000),
        "slice_um": Key(int, "the height of one slice, at most thickness_um (the last slice is capped at it)",
                        1, 1000),
        "exposure_s": Key(float, "the exposure of every slice but the first; at most limits.max_exposure_s",
                          0.01, 600.0),
        "exposure_first_s": Key(float, "the first slice's exposure (it bonds to the film or to the body); at most "
                                       "limits.max_exposure_s", 0.01, 600.0, SameAs("exposure_s")),
    })


# fab.config_keys.check reads profiles with this table; docs/printer-profile.schema.json is made from it
SCHEMA = {
    "name": Key(str, "the printer's name, one line (the .sl1's printerModel unless sl1.printer_model names "
                     "another)", default="printer"),
    "projector": Section("the projector, measured at the build plane", {
        "width_px": Key(int, "the image's width at the native mode, which masks are drawn at", 16, 16384),
        "height_px": Key(int, "the image's height at the native mode", 16, 16384),
        "pitch_x_um": Key(float, "one pixel's width at the build plane, measured, not nominal", 1.0, 1000.0),
        "pitch_y_um": Key(float, "one pixel's height at the build plane, measured, not nominal", 1.0, 1000.0),
        "orientation": Key(("landscape", "portrait"), "written to the .sl1's display_orientation",
                           default="landscape"),
        "mirror_x": Key(bool, "the optics mirror the image left-right: masks are mirrored before writing",
                        default=False),
        "mirror_y": Key(bool, "the optics mirror the image top-bottom: masks are mirrored before writing",
                        default=False),
    }),
    "build_area": Section("the build plate", {
        "width_mm": Key(float, "the plate's width; the usable area is the plate within the projected image",
                        1.0, 2000.0),
        "height_mm": Key(float, "the plate's height", 1.0, 2000.0),
        "edge_margin_mm": Key(float, "kept clear along every edge of the usable area", 0.0, 100.0, 2.0),
    }),
    "flip_axis": Key(("vertical", "horizontal"), "the image axis the film is turned over about between the front "
                                                 "and the back layers", default="vertical"),
    "stack": Section("the paper's five layers around the film, in print order", {
        "film": Section("the pre-strained polystyrene film", {
            "thickness_um": Key(int, "the film's thickness (h in the calibration law)", 1, 5000),
        }),
        "body_front": _layer("the front body layer (the panels), printed on the film"),
        "constraining_front": _layer("the front constraining layer, printed on the front body"),
        "body_back": _layer("the back body layer, printed after the film is turned over"),
        "constraining_back": _layer("the back constraining layer, printed on the back body"),
    }),
    "masks": Section("how the masks and the film cut file are drawn", {
        "supersample": Key(int, "anti-aliasing: a pixel's gray is its covered area on a canvas this many times "
                                "finer", 1, 16, 4),
        "constraining_margin_mm": Key(float, "a constraining strip is the hinge's gap plus this much on each side",
                                      0.001, 20.0, 0.3),
        "fiducial_diameter_mm": Key(float, "the diameter of the three alignment discs", 0.1, 50.0, 2.0),
        "fiducial_inset_mm": Key(float, "the fiducials sit this far outside the pattern's box", 0.0, 100.0, 3.0),
        "film_margin_mm": Key(float, "the film piece's outline lies this far outside the pattern's box",
                              0.0, 100.0, 6.0),
        "min_panel_inradius_mm": Key(float, "solid material a panel designed for this printer keeps beside its "
                                            "hinge gaps (fab design --printer)", 0.0, 10.0, 0.3),
        "max_fold_deg": Key(float, "the largest fold a hinge may be designed for: beyond it the panels' resin "
                                   "(body thickness) meets across the hinge (fab design --printer)", 30.0, 180.0,
                            150.0),
        "cut_clearance_mm": Key(float, "bare film between the panels on the two sides of a cut", 0.0, 10.0, 0.2),
    }),
    "z_stage": Section("the Z stage: heights of the build plate above the vat floor", {
        "min_um": Key(int, "the lowest the plate may go", 0, 10_000_000, 0),
        "max_um": Key(int, "the highest the plate may go; above min_um", 1, 10_000_000),
        "feed_mm_min": Key(float, "the Z feed rate", 0.1, 10000.0),
        "home_gcode": Key(str, "the G-code that homes Z (one line, no M112)", default="G28 Z"),
    }),
    "light": Section("how the UV light is switched", {
        "mode": Key(("gcode", "projector"), "gcode: the board switches the light with on_gcode and off_gcode; "
                                            "projector: the image is the light", default="gcode"),
        "on_gcode": Key(str, "the G-code that switches the light on (one line; may be empty in projector mode)",
                        default="M106 S255"),
        "off_gcode": Key(str, "the G-code that switches the light off (one line; may be empty in projector mode)",
                         default="M107"),
    }),
    "serial": Section("the serial line to the board", {
        "baud": Key(int, "the baud rate", 300, 10_000_000, 115200),
    }),
    "limits": Section("safety limits the whole stack is checked against", {
        "max_exposure_s": Key(float, "no exposure in the stack may exceed this", 0.01, EXPOSURE_CEILING_S, 120.0),
    }),
    "sl1": Section("the Prusa SL1 archives (.sl1) fab plan writes", {
        "printer_model": Key(str, "the printerModel to claim; empty: SL1 or SL1S where the projector is that "
                                  "printer's display, else the profile's name", default=""),
        "printer_profile": Key(str, "the .sl1's printerProfile", default="fab4d"),
        "material_name": Key(str, "the .sl1's materialName", default="resin"),
    }),
}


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
    raw = check(data, SCHEMA, source)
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


def json_schema_text() -> str:
    """The printer profile's JSON Schema, made from :data:`SCHEMA`: the text of docs/printer-profile.schema.json
    (``make schema`` writes it; a test checks that the file is this text)."""
    doc = json_schema(SCHEMA, title="fab4d printer profile (printer.yaml)", description=(
        "The printer profile `fab plan --printer` reads (examples/printer.yaml). Made from fab/printer_profile.py's "
        "SCHEMA by `make schema`; do not edit. fab also checks what this schema cannot say: slice_um at most "
        "thickness_um, every exposure at most limits.max_exposure_s, z_stage.min_um below max_um, G-code fit for "
        "the line protocol, and sl1.printer_model against the projector."))
    return json.dumps(doc, indent=2, ensure_ascii=False) + "\n"
