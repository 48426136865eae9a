"""Load and check a print job (``JOB_DIR/job.yaml``, docs/job-format.md) before the first byte reaches the port.

Every check runs and every problem is reported at once: unknown keys (with a did-you-mean), types, Z within the
stage's travel, each mask present, its sha256 matching, exactly the projector's size, 8-bit grayscale, exposures
within the limits (the checks are :mod:`drivers.job_checks`). The result is a tree of frozen dataclasses; masks are
read again (and their hash re-checked) only when printed, see :meth:`Job.load_mask`.
"""

from __future__ import annotations

import hashlib
import pathlib
from dataclasses import dataclass

import numpy as np
import yaml

from drivers.config_keys import UniqueKeyLoader, yaml_reason
from drivers.errors import JobError
from drivers.job_checks import (EXPOSURE_CEILING_S, JOB_FILE, NUM, Checker, check_mask_bytes, check_mask_files,
                                is_sha256, report, safe_relative, z_problems)

SCHEMA_VERSION = 1
SIDES = ("front", "back")
KINDS = ("body", "constraining")
LIGHT_MODES = ("gcode", "projector")
FEED_RANGE_MM_MIN = (0.1, 10000.0)  # the printer profile's range (fab/printer_profile.py)


@dataclass(frozen=True)
class ProjectorSpec:
    width_px: int
    height_px: int
    pitch_x_um: float
    pitch_y_um: float
    mirror_x: bool
    mirror_y: bool


@dataclass(frozen=True)
class ZStageSpec:
    min_um: int
    max_um: int
    feed_mm_min: float
    home_gcode: str


@dataclass(frozen=True)
class LightSpec:
    mode: str  # "gcode": the host switches the light with on/off G-code; "projector": the image is the light
    on_gcode: str | None
    off_gcode: str | None


@dataclass(frozen=True)
class Layer:
    index: int
    name: str
    side: str
    kind: str
    z_um: int
    exposure_s: float
    mask: str  # relative to the job directory
    mask_sha256: str
    home_before: bool
    operator_step: str | None


@dataclass(frozen=True)
class Job:
    """A checked job. ``sha256`` is the hash of job.yaml's bytes (the masks are pinned by their own hashes)."""

    directory: pathlib.Path
    sha256: str
    schema_version: int
    name: str
    created_utc: str
    software_version: str
    projector: ProjectorSpec
    z_stage: ZStageSpec
    light: LightSpec
    baud: int
    max_exposure_s: float
    layers: tuple[Layer, ...]
    hinges: tuple

    @property
    def total_exposure_s(self) -> float:
        return sum(layer.exposure_s for layer in self.layers)

    def mask_path(self, layer: Layer) -> pathlib.Path:
        return self.directory / layer.mask

    def load_mask(self, layer: Layer) -> np.ndarray:
        """The layer's mask as a read-only ``(height_px, width_px) uint8`` array, white = cure.

        Raises
        ------
        JobError
            If the file changed since the job was checked (hash, size or format).
        """
        path = self.mask_path(layer)
        try:
            data = path.read_bytes()
        except OSError as exc:
            raise JobError(f"{path}: cannot read mask of layer {layer.index}: {exc.strerror}") from None
        problem, frame = check_mask_bytes(data, layer.mask_sha256, self.projector)
        if problem:
            raise JobError(f"{path}: layer {layer.index}: {problem}")
        return frame


def load_job(job_dir: str | pathlib.Path, *, check_masks: bool = True) -> Job:
    """Read ``job_dir/job.yaml`` and check all of it, masks included.

    Parameters
    ----------
    job_dir : path
        The job directory; mask paths are relative to it.
    check_masks : bool
        Read every mask and check hash, size and format (the default, and what ``fab print`` does).

    Returns
    -------
    Job

    Raises
    ------
    JobError
        Listing every problem found, each with its key path (``layers[3].exposure_s``) and a hint.
    """
    directory = pathlib.Path(job_dir)
    path = directory / JOB_FILE
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise JobError(f"{path}: no such file (is {directory} a job directory written by `fab plan`?)") from None
    except OSError as exc:
        raise JobError(f"{path}: cannot read: {exc.strerror}") from None
    try:
        doc = yaml.load(raw, Loader=UniqueKeyLoader)  # noqa: S506 - a safe loader, libyaml's when present
    except yaml.YAMLError as exc:
        raise JobError(f"{path}: not valid YAML ({yaml_reason(exc)})") from None
    except RecursionError:
        raise JobError(f"{path}: not valid YAML (nested too deeply to be a job)") from None

    c = Checker(path)
    top = c.mapping(doc, "", {"schema_version": 0, "projector": 0, "z_stage": 0, "light": 0, "serial": 0,
                              "limits": 0, "layers": 0},
                    ("name", "created_utc", "software_version", "hinges"))
    if top is None:
        raise JobError(f"{path}: {c.problems[0]}")
    version = c.get(top, "schema_version", "", (int,))
    if version is not None and version != SCHEMA_VERSION:
        c.fail("schema_version", f"this fab reads schema_version {SCHEMA_VERSION}, the job has {version} "
               "(use the fab that planned it, or plan the job again)")
    name = c.get(top, "name", "", (str,), default="")
    created = c.get(top, "created_utc", "", (str,), default="")
    software = c.get(top, "software_version", "", (str,), default="")

    pos = lambda v: v > 0  # noqa: E731
    p = c.mapping(top.get("projector"), "projector",
                  dict.fromkeys(["width_px", "height_px", "pitch_x_um", "pitch_y_um", "mirror_x", "mirror_y"]))
    projector = ProjectorSpec(
        c.get(p, "width_px", "projector", (int,), check=pos, explain="must be > 0"),
        c.get(p, "height_px", "projector", (int,), check=pos, explain="must be > 0"),
        c.get(p, "pitch_x_um", "projector", NUM, check=pos, explain="must be > 0"),
        c.get(p, "pitch_y_um", "projector", NUM, check=pos, explain="must be > 0"),
        c.get(p, "mirror_x", "projector", (bool,)),
        c.get(p, "mirror_y", "projector", (bool,)),
    )

    z = c.mapping(top.get("z_stage"), "z_stage", dict.fromkeys(["min_um", "max_um", "feed_mm_min", "home_gcode"]))
    z_stage = ZStageSpec(
        c.get(z, "min_um", "z_stage", (int,), check=lambda v: v >= 0, explain="must be >= 0"),
        c.get(z, "max_um", "z_stage", (int,), check=pos, explain="must be > 0"),
        c.get(z, "feed_mm_min", "z_stage", NUM, check=lambda v: FEED_RANGE_MM_MIN[0] <= v <= FEED_RANGE_MM_MIN[1],
              explain=f"must be within {FEED_RANGE_MM_MIN[0]:g}..{FEED_RANGE_MM_MIN[1]:g} mm/min"),
        c.get(z, "home_gcode", "z_stage", (str,)),
    )
    c.gcode("z_stage.home_gcode", z_stage.home_gcode)
    if None not in (z_stage.min_um, z_stage.max_um) and z_stage.min_um >= z_stage.max_um:
        c.fail("z_stage", f"min_um ({z_stage.min_um}) must be below max_um ({z_stage.max_um})")

    li = c.mapping(top.get("light"), "light", {"mode": 0}, ("on_gcode", "off_gcode"))
    mode = c.get(li, "mode", "light", (str,), check=lambda m: m in LIGHT_MODES,
                 explain=f"must be one of {', '.join(LIGHT_MODES)}")
    on = c.get(li, "on_gcode", "light", (str, type(None)), default=None)
    off = c.get(li, "off_gcode", "light", (str, type(None)), default=None)
    for key, value in (("on_gcode", on), ("off_gcode", off)):
        if mode == "gcode" and li is not None and key not in li:
            c.fail(f"light.{key}", "missing (light.mode is gcode)")
        elif mode == "gcode" and value is None and li is not None:
            c.fail(f"light.{key}", "must be a G-code command when light.mode is gcode")
        elif value is not None and (mode == "gcode" or value.strip()):  # projector mode: "" means none
            c.gcode(f"light.{key}", value)
    light = LightSpec(mode, on, off)

    s = c.mapping(top.get("serial"), "serial", {"baud": 0})
    baud = c.get(s, "baud", "serial", (int,), check=pos, explain="must be > 0")
    lim = c.mapping(top.get("limits"), "limits", {"max_exposure_s": 0})
    max_exposure = c.get(lim, "max_exposure_s", "limits", NUM, check=lambda v: 0 < v <= EXPOSURE_CEILING_S,
                         explain=f"must be > 0 and at most {EXPOSURE_CEILING_S:g} s")

    hinges = top.get("hinges", [])
    if not isinstance(hinges, list):
        c.fail("hinges", f"must be a list, got {type(hinges).__name__}")
        hinges = []

    layers = _check_layers(c, top.get("layers"), z_stage, max_exposure)
    if c.problems:
        raise JobError(report(path, c.problems))

    job = Job(directory, hashlib.sha256(raw).hexdigest(), version, name, created, software, projector, z_stage,
              light, baud, float(max_exposure), tuple(layers), tuple(hinges))
    if check_masks:
        check_mask_files(c, job)
        if c.problems:
            raise JobError(report(path, c.problems))
    return job


LAYER_KEYS = ["index", "name", "side", "kind", "z_um", "exposure_s", "mask", "mask_sha256", "home_before",
              "operator_step"]


def _check_layers(c: Checker, value, z_stage: ZStageSpec, max_exposure) -> list[Layer]:
    if not isinstance(value, list) or not value:
        c.fail("layers", "must be a non-empty list")
        return []
    layers = []
    heights = []
    for i, item in enumerate(value):
        at = f"layers[{i}]"
        n_before = len(c.problems)
        m = c.mapping(item, at, dict.fromkeys(LAYER_KEYS[:-1]), ("operator_step",))
        if m is None:
            continue
        index = c.get(m, "index", at, (int,))
        if index is not None and index != i:
            c.fail(f"{at}.index", f"must be {i} (layers are listed in print order, indexed 0..n-1), got {index}")
        z_um = c.get(m, "z_um", at, (int,), check=lambda v: v > 0, explain="must be an integer > 0 (micrometres)")
        if z_um is not None:
            heights.append((f"{at}.z_um", z_um))
        exposure = c.get(m, "exposure_s", at, NUM, check=lambda v: v > 0, explain="must be > 0")
        if exposure is not None and max_exposure is not None and exposure > max_exposure:
            c.fail(f"{at}.exposure_s", f"{exposure} s exceeds limits.max_exposure_s = {max_exposure} s")
        mask = c.get(m, "mask", at, (str,), check=safe_relative,
                     explain="must be a relative path inside the job directory")
        sha = c.get(m, "mask_sha256", at, (str,), check=is_sha256, explain="must be 64 hex digits")
        side = c.get(m, "side", at, (str,), check=lambda v: v in SIDES, explain=f"must be one of {', '.join(SIDES)}")
        kind = c.get(m, "kind", at, (str,), check=lambda v: v in KINDS, explain=f"must be one of {', '.join(KINDS)}")
        home = c.get(m, "home_before", at, (bool,))
        if i == 0 and home is False:
            c.fail(f"{at}.home_before", "the first layer must home Z (nothing is known of the stage before it)")
        step = c.get(m, "operator_step", at, (str, type(None)), default=None)
        name = c.get(m, "name", at, (str,))
        if len(c.problems) == n_before:
            layers.append(Layer(index, name, side, kind, z_um, float(exposure), mask, sha.lower(), home, step))
    if None not in (z_stage.min_um, z_stage.max_um):
        for at, problem in z_problems(heights, z_stage.min_um, z_stage.max_um):
            c.fail(at, problem)
    return layers
