"""The checks of a print job, each problem with its key path (``layers[3].exposure_s``) and a hint.

:class:`Checker` collects every problem of a job file at once: unknown keys (with a did-you-mean), types,
ranges. :func:`z_problems` checks the layer heights, :func:`check_mask_bytes` a mask file, :func:`preflight` a
loaded job once more before the first byte reaches the port. :func:`drivers.job.load_job` reads job.yaml with
them.
"""

from __future__ import annotations

import hashlib
import io
import math
import pathlib
from typing import TYPE_CHECKING

import numpy as np
from PIL import Image

from drivers.config_keys import unknown_key
from drivers.errors import JobError
from drivers.gcode import command_problem

if TYPE_CHECKING:
    from drivers.job import Job, ProjectorSpec

JOB_FILE = "job.yaml"
EXPOSURE_CEILING_S = 3600.0  # no limits.max_exposure_s above this: an hour of light is a typo, not a dose


def check_mask_bytes(data: bytes, sha256: str, projector: ProjectorSpec) -> tuple[str | None, np.ndarray | None]:
    """``(problem, frame)``: what is wrong with a mask file's bytes (None: nothing), or its read-only frame."""
    digest = hashlib.sha256(data).hexdigest()
    if digest != sha256.lower():
        return (f"sha256 mismatch: the file hashes to {digest}, job.yaml says {sha256} "
                "(the mask changed after the job was planned: plan the job again)"), None
    try:
        with Image.open(io.BytesIO(data)) as img:
            img.load()
            fmt, mode, size = img.format, img.mode, img.size
            frame = np.array(img) if mode == "L" else None
    except Exception as exc:  # noqa: BLE001 - PIL raises many types for a broken file
        return f"not a readable image ({exc})", None
    if fmt != "PNG":
        return f"must be a PNG, is {fmt}", None
    if mode != "L":
        return f"must be 8-bit grayscale (PIL mode 'L'), is mode {mode!r}", None
    if size != (projector.width_px, projector.height_px):
        return (f"is {size[0]}x{size[1]} px, the projector is {projector.width_px}x{projector.height_px} px "
                "(masks are rendered at the native mode, never scaled)"), None
    frame.setflags(write=False)
    return None, frame


class Checker:
    """Collects every problem of a job file, each with its key path."""

    def __init__(self, path: pathlib.Path):
        self.path = path
        self.problems: list[str] = []

    def fail(self, where: str, message: str) -> None:
        self.problems.append(f"{where}: {message}" if where else message)

    def mapping(self, value, where: str, required: dict, optional: tuple = ()) -> dict | None:
        """Check a mapping's keys: the required ones present, nothing unknown (with a did-you-mean)."""
        if not isinstance(value, dict):
            self.fail(where, f"must be a mapping, got {type(value).__name__}")
            return None
        known = list(required) + list(optional)
        for key in value:
            if key not in known:
                self.fail(_join(where, key), unknown_key(key, known))
        for key in required:
            if key not in value:
                self.fail(_join(where, key), "missing")
        return value

    def gcode(self, at: str, command) -> None:
        """Check one G-code string (None: already reported or not given) against the line protocol."""
        if isinstance(command, str):
            problem = command_problem(command)
            if problem:
                self.fail(at, f"{command!r} {problem}")

    def get(self, mapping, key, where, types, *, check=None, explain="", default=...):
        if mapping is None:
            return None
        if key not in mapping:
            return None if default is ... else default
        value = mapping[key]
        at = _join(where, key)
        if isinstance(value, bool) and bool not in types:
            self.fail(at, f"must be {_names(types)}, got {value!r}")
            return None
        if not isinstance(value, types):
            self.fail(at, f"must be {_names(types)}, got {type(value).__name__} {value!r}")
            return None
        if isinstance(value, float) and not math.isfinite(value):
            self.fail(at, f"must be finite, got {value!r}")
            return None
        if check is not None and not check(value):
            self.fail(at, f"{explain}, got {value!r}")
            return None
        return float(value) if float in types and int in types and not isinstance(value, bool) else value


def _join(where, key):
    return f"{where}.{key}" if where else str(key)


def _names(types):
    names = {int: "an integer", float: "a number", str: "a string", bool: "true or false", type(None): "null",
             list: "a list", dict: "a mapping"}
    return " or ".join(names.get(t, t.__name__) for t in types)


NUM = (int, float)


def report(path, problems, limit=25):
    shown = problems[:limit]
    more = f"\n  ... and {len(problems) - limit} more" if len(problems) > limit else ""
    head = f"{path}: {len(problems)} problem{'s' if len(problems) != 1 else ''}"
    return head + ":\n  " + "\n  ".join(shown) + more if len(problems) > 1 else f"{path}: {problems[0]}"


def z_problems(heights, min_um: int, max_um: int) -> list[tuple[str, str]]:
    """What is wrong with a sequence of layer heights for a bottom-up printer: each within the stage's travel
    (above ``min_um``, at most ``max_um``) and each above every one before it (a layer at or below one already
    cured presses the plate into that resin, or into the vat floor).

    Parameters
    ----------
    heights : list of (str, int)
        ``(label, z_um)`` in print order; the label names the layer in the messages.
    min_um, max_um : int
        The Z travel.

    Returns
    -------
    list of (str, str)
        ``(label, problem)`` for each bad height; a height outside the travel is not compared with its
        neighbours.

    >>> z_problems([("a", 50), ("b", 50), ("c", 200)], 0, 150)
    [('b', '50 um does not rise above a (50 um): Z must rise from layer to layer'), \
('c', '200 um is outside the Z travel 0..150 um')]
    """
    out = []
    before = None
    for label, z in heights:
        if not min_um < z <= max_um:
            floor = " (a layer at min_um would press the plate onto the vat floor)" if z == min_um else ""
            out.append((label, f"{z} um is outside the Z travel {min_um}..{max_um} um{floor}"))
            continue
        if before is not None and z <= before[1]:
            out.append((label, f"{z} um does not rise above {before[0]} ({before[1]} um): Z must rise from layer "
                               "to layer"))
        else:
            before = (label, z)  # the highest layer so far: everything after must clear it
    return out


def preflight(job: Job) -> None:
    """The pre-print checks on a loaded job, once more, before the first byte reaches the port: Z rising and
    within the travel, every exposure within ``limits.max_exposure_s`` (itself within the ceiling), every G-code
    string fit for the line protocol. :func:`load_job` makes them too; this covers a :class:`Job` built or
    changed otherwise.

    Raises
    ------
    JobError
        Listing every problem, each naming the layer or key.
    """
    c = Checker(job.directory / JOB_FILE)
    z = job.z_stage
    for at, problem in z_problems([(f"layers[{layer.index}].z_um", layer.z_um) for layer in job.layers],
                                  z.min_um, z.max_um):
        c.fail(at, problem)
    if not 0 < job.max_exposure_s <= EXPOSURE_CEILING_S:
        c.fail("limits.max_exposure_s", f"must be > 0 and at most {EXPOSURE_CEILING_S:g} s, got "
               f"{job.max_exposure_s!r}")
    for layer in job.layers:
        if not 0 < layer.exposure_s <= min(job.max_exposure_s, EXPOSURE_CEILING_S):
            c.fail(f"layers[{layer.index}].exposure_s", f"{layer.exposure_s} s is not within 0..{job.max_exposure_s} s "
                   "(limits.max_exposure_s)")
    c.gcode("z_stage.home_gcode", z.home_gcode)
    if job.light.mode == "gcode":
        c.gcode("light.on_gcode", job.light.on_gcode or "")
        c.gcode("light.off_gcode", job.light.off_gcode or "")
    if c.problems:
        raise JobError(report(c.path, c.problems))


def safe_relative(text: str) -> bool:
    p = pathlib.PurePosixPath(text)
    return bool(text) and not p.is_absolute() and ".." not in p.parts and "\\" not in text


def is_sha256(text: str) -> bool:
    return len(text) == 64 and all(ch in "0123456789abcdefABCDEF" for ch in text)


def check_mask_files(c: Checker, job: Job) -> None:
    """Every mask of the job read and checked once (a mask used by several layers is read once)."""
    checked: dict[tuple, str | None] = {}
    for layer in job.layers:
        key = (layer.mask, layer.mask_sha256)
        if key not in checked:
            path = job.mask_path(layer)
            try:
                data = path.read_bytes()
            except FileNotFoundError:
                checked[key] = "mask file not found"
            except OSError as exc:
                checked[key] = f"cannot read mask: {exc.strerror}"
            else:
                checked[key] = check_mask_bytes(data, layer.mask_sha256, job.projector)[0]
        if checked[key]:
            c.fail(f"layers[{layer.index}].mask", f"{layer.mask}: {checked[key]}")
