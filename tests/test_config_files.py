"""Every YAML file the project reads, checked one way: a mistyped key is named with a did-you-mean, a key given
twice is refused with both lines, each in one line naming the file.

``KINDS`` is one row a file kind: a valid file, the reader the project uses for it, and the exact messages for a
mistyped key and for a duplicated line. The leaf packages import nothing from each other, so each has its own
helper (design, calibration and drivers ``config_keys``; fab ``config_keys`` names calibration's); the tests of the
helpers run over all of them, so the copies cannot drift apart.
"""

from __future__ import annotations

import pathlib
from dataclasses import dataclass
from typing import Callable

import numpy as np
import pytest
import yaml

import calibration.config_keys
import design.config_keys
import drivers.config_keys
import fab.config_keys
from calibration.camera import load_camera
from calibration.errors import CalibrationError
from calibration.law import Calibration
from calibration.run_file import load_run
from design.constraints import load_constraints
from design.errors import DesignError
from drivers.errors import JobError
from drivers.job import load_job
from fab.errors import FabError
from fab.printer_profile import load_profile
from fab.report_inputs import read_job

ROOT = pathlib.Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
CAL = EXAMPLES / "calibration"
JOB_TEXT = (ROOT / "tests" / "fab" / "golden" / "strip_job.yaml").read_text().replace("<sha256>", "ab" * 32)
HELPERS = [design.config_keys, calibration.config_keys, drivers.config_keys, fab.config_keys]

CONSTRAINTS = """forbidden:
  - vertices: [0]
preferred:
  - sphere: {center: [0, 0, 0], radius: 5}
    weight: 3
"""
V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])
F = np.array([[0, 1, 2], [1, 3, 2]])


@dataclass(frozen=True)
class Kind:
    id: str
    name: str  # the file's name
    text: str  # a valid file of this kind
    read: Callable[[pathlib.Path], object]  # the project's reader for it
    error: type
    typo: tuple[str, str] | None  # a line of ``text``, and the same line with its key mistyped
    unknown: str | None  # the whole message for that typo; {path} is the file
    repeat: str  # a line of ``text``: repeated right after itself, its key is a duplicate
    prefix: str  # what stands before "not valid YAML" in the message; {path} is the file


KINDS = [
    Kind("printer-profile", "printer.yaml", (EXAMPLES / "printer.yaml").read_text(), load_profile, FabError,
         ("  edge_margin_mm: 2.0", "  edge_margn_mm: 2.0"),
         "unknown key 'edge_margn_mm' in {path}: build_area; did you mean 'edge_margin_mm'?",
         "  height_mm: 108.0", "printer profile {path}: "),
    Kind("job", "job.yaml", JOB_TEXT, lambda p: load_job(p.parent, check_masks=False), JobError,
         ("name: strip", "nmae: strip"), "{path}: nmae: unknown key 'nmae'; did you mean 'name'?",
         "  feed_mm_min: 60.0", "{path}: "),
    Kind("job-in-the-report", "job.yaml", JOB_TEXT, lambda p: read_job(p.parent), FabError, None, None,
         "  baud: 115200", "job {path}: "),
    Kind("calibration-run", "run.yaml", (CAL / "example-run1.yaml").read_text(), load_run, CalibrationError,
         ("operator: null", "operater: null"), "{path}: unknown key 'operater'; did you mean 'operator'?",
         "h_mm: 0.3", "{path}: "),
    Kind("calibration", "cal.yaml", (CAL / "example-calibration.yaml").read_text(), Calibration.load,
         CalibrationError, ("sigma_within_rad: 0.0407796830467279", "sigma_withn_rad: 0.0407796830467279"),
         "{path}: unknown key 'sigma_withn_rad'; did you mean 'sigma_within_rad'?", "dof: 46", "{path}: "),
    Kind("monotone-calibration", "mono.yaml", (CAL / "example-monotone-calibration.yaml").read_text(),
         Calibration.load, CalibrationError, ("label: example monotone", "lable: example monotone"),
         "{path}: unknown key 'lable'; did you mean 'label'?", "source: fit", "{path}: "),
    Kind("camera", "camera.yaml", (CAL / "example-camera.yaml").read_text(), load_camera, CalibrationError,
         ("image_height: 1080", "image_heigth: 1080"),
         "{path}: unknown key 'image_heigth'; did you mean 'image_height'?", "image_width: 1920", "{path}: "),
    Kind("cut-constraints", "cons.yaml", CONSTRAINTS, lambda p: load_constraints(p, V, F), DesignError,
         ("    weight: 3", "    wieght: 3"), "{path}: preferred[0]: unknown key 'wieght'; did you mean 'weight'?",
         "    weight: 3", "{path}: "),
]


def message(kind: Kind, path: pathlib.Path) -> str:
    with pytest.raises(kind.error) as e:
        kind.read(path)
    msg = str(e.value)
    assert "\n" not in msg and "Traceback" not in msg
    return msg


def write(tmp_path, kind: Kind, text: str) -> pathlib.Path:
    path = tmp_path / kind.name
    path.write_text(text)
    return path


@pytest.mark.parametrize("kind", KINDS, ids=lambda k: k.id)
def test_the_valid_file_reads(tmp_path, kind):
    kind.read(write(tmp_path, kind, kind.text))


@pytest.mark.parametrize("kind", [k for k in KINDS if k.typo], ids=lambda k: k.id)
def test_a_mistyped_key_is_named_with_a_did_you_mean(tmp_path, kind):
    line, typo = kind.typo
    assert line in kind.text, kind.id
    path = write(tmp_path, kind, kind.text.replace(line, typo, 1))
    assert message(kind, path) == kind.unknown.format(path=path)


@pytest.mark.parametrize("kind", KINDS, ids=lambda k: k.id)
def test_a_key_given_twice_is_refused_with_both_lines(tmp_path, kind):
    lines = kind.text.splitlines()
    n = lines.index(kind.repeat)  # 0-based: the first occurrence is on line n + 1
    path = write(tmp_path, kind, "\n".join(lines[:n + 1] + [kind.repeat] + lines[n + 1:]) + "\n")
    key = kind.repeat.split(":")[0].strip()
    col = len(kind.repeat) - len(kind.repeat.lstrip()) + 1
    assert message(kind, path) == (f"{kind.prefix.format(path=path)}not valid YAML (line {n + 2}, column {col}: "
                                   f"duplicate key '{key}' (first at line {n + 1}, column {col}))")


# ---- the helpers, each package's copy alike

@pytest.mark.parametrize("helper", HELPERS, ids=lambda m: m.__name__)
@pytest.mark.parametrize("word,known,expected", [
    ("expsoure_s", ["thickness_um", "exposure_s", "exposure_first_s"], "exposure_s"),
    ("home", ["min_um", "home_gcode"], "home_gcode"),  # the only key it begins; difflib alone finds none
    ("exposure", ["exposure_s", "exposure_first_s"], "exposure_s"),  # begins two: the nearest
    ("zz", ["zzz_long_name"], None),  # two letters are too few to be a beginning
    ("banana", ["width_px", "height_px"], None),
    (3, ["3x", "width"], "3x"),  # a YAML key may be a number
])
def test_closest(helper, word, known, expected):
    assert helper.closest(word, known) == expected


def load(helper, text):
    return yaml.load(text, Loader=helper.UniqueKeyLoader)  # noqa: S506 - a safe loader


@pytest.mark.parametrize("helper", HELPERS, ids=lambda m: m.__name__)
@pytest.mark.parametrize("text,line,column,problem", [
    ("a: 1\nb: 2\na: 3\n", 3, 1, "duplicate key 'a' (first at line 1, column 1)"),
    ("x:\n  y: 1\n  z: 2\n  y: 3\n", 4, 3, "duplicate key 'y' (first at line 2, column 3)"),
    ("x: {a: 1, b: 2, a: 3}\n", 1, 17, "duplicate key 'a' (first at line 1, column 5)"),
    ("1: one\n0x1: also one\n", 2, 1, "duplicate key '1' (first at line 1, column 1)"),  # equal once read
    ("- {k: 1}\n- {k: 2, k: 2}\n", 2, 10, "duplicate key 'k' (first at line 2, column 4)"),
])
def test_the_loader_refuses_a_duplicate_key(helper, text, line, column, problem):
    with pytest.raises(yaml.constructor.ConstructorError) as e:
        load(helper, text)
    assert (e.value.problem_mark.line + 1, e.value.problem_mark.column + 1, e.value.problem) == (line, column,
                                                                                               problem)


@pytest.mark.parametrize("helper", HELPERS, ids=lambda m: m.__name__)
def test_the_loader_lets_a_merged_key_be_overridden(helper):
    doc = load(helper, "base: &b {a: 1, c: 3}\nx:\n  <<: *b\n  a: 2\n")
    assert doc == {"base": {"a": 1, "c": 3}, "x": {"a": 2, "c": 3}}


@pytest.mark.parametrize("helper", HELPERS, ids=lambda m: m.__name__)
@pytest.mark.parametrize("text", ["? [1, 2]\n: x\n", "a: !!map b\n"])
def test_odd_mappings_are_yaml_errors_not_crashes(helper, text):
    with pytest.raises(yaml.YAMLError):
        load(helper, text)


@pytest.mark.parametrize("helper", HELPERS, ids=lambda m: m.__name__)
def test_the_loader_reads_what_the_safe_loader_reads(helper):
    files = sorted(EXAMPLES.rglob("*.yaml")) + sorted((ROOT / "tests").rglob("*.yaml"))
    assert len(files) >= 10
    for path in files:
        text = path.read_text()
        assert load(helper, text) == yaml.safe_load(text), path


def test_the_job_loader_keeps_libyaml():
    # job.yaml files run to thousands of lines: libyaml parses a 240-layer job in ms where pure Python takes 0.5 s
    if hasattr(yaml, "CSafeLoader"):
        assert issubclass(drivers.config_keys.UniqueKeyLoader, yaml.CSafeLoader)


def test_every_yaml_reader_uses_its_packages_loader():
    import ast

    offenders = []
    for package in ("design", "calibration", "drivers", "sim", "fab"):
        for path in sorted((ROOT / package).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr in (
                        "load", "safe_load", "full_load", "unsafe_load", "load_all", "safe_load_all"):
                    if not (isinstance(node.func.value, ast.Name) and node.func.value.id == "yaml"):
                        continue
                    loader = next((k.value for k in node.keywords if k.arg == "Loader"), None)
                    if not (isinstance(loader, ast.Name) and loader.id == "UniqueKeyLoader"):
                        offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert offenders == []
