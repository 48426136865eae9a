"""No traceback, ever: every bad input gives one line on stderr, the documented exit code, and writes nothing.

Each case of ``CASES`` is one line: an id, a function that makes the inputs in a fresh folder and returns the
command line, the exit code (1 a problem the user can fix, 2 usage), and a piece of the message. The test runs
``fab.cli.main`` in-process with ``-q`` (so stderr holds errors only), in that folder, and checks that stderr is
exactly one line holding the piece and no traceback, and that no file under the folder appeared or changed.

Cases owned by another part of the project (``owner``) that still fail here are expected to fail
(``xfail(strict=True)``): when that part lands they pass, and the mark must go.
"""

from __future__ import annotations

import codecs
import hashlib
import os
import pathlib
import shutil
from dataclasses import dataclass
from typing import Callable

import pytest
import yaml

from fab.cli import build_parser, main

ROOT = pathlib.Path(__file__).resolve().parents[1]
CUBE = ROOT / "tests" / "data" / "cube_no_bottom.obj"
PRINTER = ROOT / "examples" / "printer.yaml"
EXAMPLES = ROOT / "examples" / "calibration"
RUN1, RUN2 = EXAMPLES / "example-run1.yaml", EXAMPLES / "example-run2.yaml"
CAMERA, CSV, CALIBRATION = EXAMPLES / "example-camera.yaml", EXAMPLES / "example-records.csv", \
    EXAMPLES / "example-calibration.yaml"
READ_ONLY = pathlib.Path("/proc")  # takes no new file or folder, even for root

BINARY = bytes(range(256)) * 4
DEEP_YAML = "a: " + "[" * 20000 + "]" * 20000 + "\n"
TRIANGLE = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"


def utf16(path: pathlib.Path) -> bytes:
    return path.read_text(encoding="utf-8").encode("utf-16")


def far_vertex(text: str) -> str:
    """The mesh with its first vertex moved to x = 1e12."""
    lines = text.splitlines()
    i = next(k for k, line in enumerate(lines) if line.startswith("v "))
    lines[i] = "v 1e12 0 0"
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class Designed:
    """A design bundle and its job, made once for the module (never written to: cases copy them)."""

    bundle: pathlib.Path
    job: pathlib.Path


@pytest.fixture(scope="module")
def designed(tmp_path_factory) -> Designed:
    base = tmp_path_factory.mktemp("designed")
    d, j = base / "design", base / "job"
    assert main(["-q", "design", str(CUBE), "-o", str(d), "--samples", "2000", "--unit-mm", "20"]) == 0
    assert main(["-q", "plan", str(d), "--printer", str(PRINTER), "--policy", "rigid", "-o", str(j)]) == 0
    return Designed(d, j)


class Ctx:
    """The folder a case runs in: its inputs under ``in/``, its outputs (which must not appear) under ``out/``."""

    def __init__(self, root: pathlib.Path, designed: Designed):
        self.root, self._designed = root, designed
        (root / "in").mkdir()
        (root / "out").mkdir()  # empty, and must stay so

    def file(self, name: str, data: bytes | str) -> str:
        p = self.root / "in" / name
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(data.encode() if isinstance(data, str) else data)
        return str(p)

    def folder(self, name: str, files: dict | None = None) -> str:
        p = self.root / "in" / name
        p.mkdir(parents=True)
        for rel, data in (files or {}).items():
            self.file(f"{name}/{rel}", data)
        return str(p)

    def out(self, name: str) -> str:
        return str(self.root / "out" / name)

    def run_file(self, name: str = "run.yaml", source: pathlib.Path = RUN1) -> str:
        return self.file(name, source.read_bytes())

    def bundle(self, **replace) -> str:
        """A copy of the module's bundle, with files replaced (name=content, '.' in a name written '_')."""
        return self._copy(self._designed.bundle, "bundle", replace)

    def job(self, **replace) -> str:
        return self._copy(self._designed.job, "job", replace)

    def job_yaml(self, edit: Callable[[str], str]) -> str:
        job = self.job()
        p = pathlib.Path(job) / "job.yaml"
        p.write_text(edit(p.read_text()))
        return job

    def _copy(self, src, name, replace) -> str:
        dst = self.root / "in" / name
        shutil.copytree(src, dst)
        for fname, data in replace.items():
            (dst / fname.replace("_", ".")).write_bytes(data.encode() if isinstance(data, str) else data)
        return str(dst)


@dataclass(frozen=True)
class Case:
    id: str
    argv: Callable[[Ctx], list[str]]
    code: int
    needle: str
    owner: str | None = None  # another part of the project fixes this one


def _printer_with(edit: Callable[[str], str]) -> Callable[[Ctx], str]:
    return lambda c: c.file("printer.yaml", edit(PRINTER.read_text()))


def _plan(printer):
    return lambda c: ["plan", c.bundle(), "--printer", printer(c), "--policy", "rigid", "-o", c.out("job")]


def _design(mesh_name, data, *extra):
    return lambda c: ["design", c.file(mesh_name, data), "-o", c.out("design"), *extra]


def _design_opts(*opts):
    return lambda c: ["design", str(CUBE), "-o", c.out("design"), *opts]


def _constraints(data):
    return lambda c: ["design", str(CUBE), "-o", c.out("design"), "--constraints", c.file("cons.yaml", data)]


def _record(run_data, *opts):
    return lambda c: ["calibrate", "record", c.file("run.yaml", run_data), *opts]


def _record_csv(csv_data):
    return lambda c: ["calibrate", "record", c.run_file(), "--csv", c.file("records.csv", csv_data)]


def _measure_with_camera(cam_data):
    return lambda c: ["calibrate", "measure", c.run_file(), c.file("photo.png", b"not a photo"),
                      "--camera", c.file("camera.yaml", cam_data), "--dry-run"]


def _width_with(cal_data):
    return lambda c: ["calibrate", "width", "--calibration", c.file("cal.yaml", cal_data), "--angle-deg", "40"]


def _cal_plan(*opts):
    return lambda c: ["calibrate", "plan", "--widths-mm", "1,2", "--film-mm", "0.3", "--resin-mm", "0.3", *opts]


def _run_folder(files):
    return lambda c: ["report", c.bundle(), "--run", c.folder("run", files), "-o", c.out("report.html")]


def _twice(line: str) -> Callable[[str], str]:
    """An edit of a file's text: ``line`` (the first line that is exactly it) written twice."""
    return lambda t: t.replace(f"{line}\n", f"{line}\n{line}\n", 1)


def _print_job(edit):
    return lambda c: ["print", c.job_yaml(edit), "--sim", "--yes", "--run-dir", c.out("run")]


RUN_TEXT = RUN1.read_text()
CASES = [
    # ---- meshes
    Case("mesh-single-triangle", _design("tri.obj", TRIANGLE), 1, "one triangle has no hinge"),
    Case("mesh-vertex-at-1e12", _design("far.obj", far_vertex(CUBE.read_text())), 1, "a stray vertex?"),
    Case("mesh-is-a-folder", lambda c: ["design", c.folder("m.obj"), "-o", c.out("design")], 1, "is a directory"),
    Case("mesh-truncated-ply", lambda c: ["design", c.file("m.ply", _ply()[: len(_ply()) // 2]), "-o",
                                          c.out("design")], 1, "cannot read the mesh"),
    Case("mesh-truncated-binary-stl", lambda c: ["design", c.file("m.stl", _stl()[:200]), "-o", c.out("design")], 1,
         "m.stl"),
    Case("mesh-binary-obj", _design("bin.obj", BINARY), 1, "not an OBJ text file"),
    Case("mesh-utf16-obj", _design("u16.obj", utf16(CUBE)), 1, "not an OBJ text file"),
    Case("mesh-nan-vertex", _design("nan.obj", CUBE.read_text().replace("v ", "v nan ", 1)), 1, "non-finite"),
    Case("mesh-face-past-the-vertices", _design("f.obj", TRIANGLE + "f 1 2 9\n"), 1, "cannot read the mesh"),
    Case("mesh-missing", lambda c: ["design", str(c.root / "in" / "none.obj"), "-o", c.out("design")], 1,
         "no such file"),
    Case("mesh-empty", _design("empty.obj", b""), 1, "empty"),
    Case("mesh-unknown-format", _design("m.txt", "x"), 1, "unsupported format"),
    # ---- fab design options
    Case("design-unit-mm-nan", _design_opts("--unit-mm", "nan"), 2, "--unit-mm: expected a finite number"),
    Case("design-unit-mm-inf", _design_opts("--unit-mm", "inf"), 2, "--unit-mm: expected a finite number"),
    Case("design-unit-mm-zero", _design_opts("--unit-mm", "0"), 1, "--unit-mm must be positive"),
    Case("design-lambda-nan", _design_opts("--lambda", "nan"), 2, "--lambda: expected a finite number"),
    Case("design-lambda-zero", _design_opts("--lambda", "0"), 1, "--lambda must be positive"),
    Case("design-samples-inf", _design_opts("--samples", ".inf"), 2, "invalid int value"),
    Case("design-samples-nan", _design_opts("--samples", "nan"), 2, "invalid int value"),
    Case("design-samples-negative", _design_opts("--samples", "-3"), 1, "--samples must be at least 100"),
    Case("design-max-rounds-zero", _design_opts("--max-rounds", "0"), 1, "--max-rounds must be 1 or more"),
    Case("design-panel-mm-word", _design_opts("--panel-mm", "big"), 2, "--panel-mm: expected a number"),
    Case("design-panel-mm-zero", _design_opts("--panel-mm", "9,0"), 2, "--panel-mm: expected auto or positive"),
    Case("design-panel-mm-inf", _design_opts("--panel-mm", "inf"), 2, "--panel-mm: expected a finite number"),
    Case("design-max-faces-negative", _design_opts("--max-faces", "-1"), 1, "--max-faces must be 0"),
    Case("design-xi-nan", _design_opts("--cuts", "hybrid", "--xi-deg", "nan"), 2, "--xi-deg: expected a finite"),
    Case("design-tolerance-nan", _design_opts("--cuts", "hybrid", "--tolerance", "nan"), 1, "--tolerance must be"),
    Case("design-tolerance-inf-percent", _design_opts("--cuts", "hybrid", "--tolerance", "inf%"), 1,
         "--tolerance must be"),
    Case("design-cut-length-nan", _design_opts("--cuts", "hybrid", "--max-cut-length", "nan%"), 1,
         "--max-cut-length must be"),
    # ---- fab design -o
    Case("design-o-under-a-file", lambda c: ["design", str(CUBE), "-o", c.file("afile", "x") + "/design"], 1,
         "is a file, not a folder"),
    Case("design-o-read-only", lambda c: ["design", str(CUBE), "-o", str(READ_ONLY / "fab4d" / "design")], 1,
         "cannot write"),
    Case("design-o-is-a-file", lambda c: ["design", str(CUBE), "-o", c.file("afile", "keep")], 1,
         "is not a directory"),
    Case("design-o-foreign-folder", lambda c: ["design", str(CUBE), "-o", c.folder("mine", {"notes.txt": "keep"}),
                                               "--force"], 1, "is not a design bundle"),
    Case("design-o-holds-the-mesh", lambda c: ["design", c.file("m/cube.obj", CUBE.read_bytes()), "-o",
                                               str(c.root / "in" / "m"), "--force"], 1, "an input of this command"),
    Case("design-o-bundle-without-force", lambda c: ["design", str(CUBE), "-o", c.bundle()], 1, "pass --force"),
    # ---- constraints files
    Case("constraints-binary", _constraints(BINARY), 1, "not UTF-8 text"),
    Case("constraints-utf16", _constraints("forbidden: []\n".encode("utf-16")), 1, "not UTF-8 text"),
    Case("constraints-deep", _constraints(DEEP_YAML), 1, "nested too deeply"),
    Case("constraints-folder", lambda c: ["design", str(CUBE), "-o", c.out("d"), "--constraints", c.folder("cf")], 1,
         "is a folder"),
    Case("constraints-inf-id", _constraints("forbidden: [{vertices: [.inf]}]\n"), 1, "integer ids"),
    Case("constraints-duplicate-key", _constraints("forbidden: []\nforbidden: []\n"), 1,
         "line 2, column 1: duplicate key 'forbidden' (first at line 1"),
    Case("constraints-nan-weight", _constraints("edge_weights: [{vertices: [0, 1], weight: .nan}]\n"), 1,
         "weight must be"),
    # ---- printer profiles
    Case("printer-binary", lambda c: ["plan", c.bundle(), "--printer", c.file("p.yaml", BINARY), "-o",
                                      c.out("job")], 1, "not UTF-8 text"),
    Case("printer-utf16", lambda c: ["plan", c.bundle(), "--printer", c.file("p.yaml", utf16(PRINTER)), "-o",
                                     c.out("job")], 1, "UTF-16"),
    Case("printer-deep", lambda c: ["plan", c.bundle(), "--printer", c.file("p.yaml", DEEP_YAML), "-o",
                                    c.out("job")], 1, "nested too deeply"),
    Case("printer-folder", lambda c: ["plan", c.bundle(), "--printer", c.folder("p"), "-o", c.out("job")], 1,
         "is a folder"),
    Case("printer-list", lambda c: ["plan", c.bundle(), "--printer", c.file("p.yaml", "[1, 2]\n"), "-o",
                                    c.out("job")], 1, "must be a mapping"),
    Case("printer-integer-inf", _plan(_printer_with(lambda t: t.replace("width_px: 3840", "width_px: .inf"))), 1,
         "projector.width_px must be an integer"),
    Case("printer-integer-nan", _plan(_printer_with(lambda t: t.replace("width_px: 3840", "width_px: .nan"))), 1,
         "projector.width_px must be an integer"),
    Case("printer-exposure-nan", _plan(_printer_with(lambda t: t.replace("exposure_s: 6.0", "exposure_s: .nan", 1))),
         1, "exposure_s must be a finite number"),
    Case("printer-duplicate-key", _plan(_printer_with(_twice("  height_px: 2160"))), 1,
         "duplicate key 'height_px'"),
    # ---- design bundles read by fab plan / report / inspect
    Case("bundle-missing", lambda c: ["plan", str(c.root / "in" / "none"), "--printer", str(PRINTER), "-o",
                                      c.out("job")], 1, "is not a directory"),
    Case("bundle-report-binary", lambda c: ["plan", c.bundle(report_json=BINARY), "--printer", str(PRINTER),
                                            "-o", c.out("job")], 1, "not UTF-8 text"),
    Case("bundle-report-deep", lambda c: ["plan", c.bundle(report_json="[" * 100000 + "]" * 100000), "--printer",
                                          str(PRINTER), "-o", c.out("job")], 1, "nested too deeply"),
    Case("bundle-report-not-an-object", lambda c: ["plan", c.bundle(report_json="[1]"), "--printer", str(PRINTER),
                                                   "-o", c.out("job")], 1, "expected a JSON object"),
    Case("bundle-hinges-binary", lambda c: ["plan", c.bundle(hinges_csv=BINARY), "--printer", str(PRINTER),
                                            "-o", c.out("job")], 1, "not UTF-8 text"),
    Case("bundle-pattern-nan", lambda c: ["plan", c.bundle(pattern_obj="v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"),
                                          "--printer", str(PRINTER), "-o", c.out("job")], 1, "non-finite"),
    # ---- fab plan -o
    Case("plan-o-under-a-file", lambda c: ["plan", c.bundle(), "--printer", str(PRINTER), "--policy", "rigid",
                                           "-o", c.file("afile", "x") + "/job"], 1, "is a file, not a folder"),
    Case("plan-o-read-only", lambda c: ["plan", c.bundle(), "--printer", str(PRINTER), "--policy", "rigid",
                                        "-o", str(READ_ONLY / "fab4d-job")], 1, "cannot write"),
    Case("plan-o-is-its-bundle", lambda c: (lambda b: ["plan", b, "--printer", str(PRINTER), "-o", b, "--force"])(
        c.bundle()), 1, "is an input of this command"),
    Case("plan-o-foreign-folder", lambda c: ["plan", c.bundle(), "--printer", str(PRINTER), "--policy", "rigid",
                                             "-o", c.folder("mine", {"notes.txt": "keep"}), "--force"], 1,
         "is not a print job"),
    # ---- fab report
    Case("report-o-under-a-file", lambda c: ["report", c.bundle(), "-o", c.file("afile", "x") + "/r.html"], 1,
         "is a file, not a folder"),
    Case("report-o-read-only", lambda c: ["report", c.bundle(), "-o", str(READ_ONLY / "fab4d-report.html")], 1,
         "cannot write"),
    Case("report-o-is-a-folder", lambda c: ["report", c.bundle(), "-o", c.folder("pages")], 1, "is a folder"),
    Case("report-o-is-not-html", lambda c: ["report", c.bundle(), "-o", c.file("keep.json", "{}")], 1,
         "is not an HTML page"),
    Case("report-run-is-a-file", lambda c: ["report", c.bundle(), "--run", c.file("run", "x"), "-o",
                                            c.out("r.html")], 1, "is a file"),
    Case("report-run-missing", lambda c: ["report", c.bundle(), "--run", str(c.root / "in" / "none"), "-o",
                                          c.out("r.html")], 1, "does not exist"),
    Case("report-run-json-corrupt", _run_folder({"run.json": "{not json", "journal.jsonl": ""}), 1,
         "not valid JSON"),
    Case("report-run-json-binary", _run_folder({"run.json": BINARY}), 1, "not UTF-8 text"),
    Case("report-run-json-a-list", _run_folder({"run.json": "[1]", "journal.jsonl": '{"event": "run_start"}\n'}), 1,
         "expected a JSON object"),
    Case("report-job-yaml-binary", lambda c: ["report", c.bundle(), "--job", c.job(job_yaml=b"\x00\x01"), "-o",
                                              c.out("r.html")], 1, "binary file"),
    Case("report-job-yaml-a-list", lambda c: ["report", c.bundle(), "--job", c.job(job_yaml="[1]\n"), "-o",
                                              c.out("r.html")], 1, "expected a mapping"),
    Case("report-job-yaml-duplicate-key", lambda c: ["report", c.bundle(), "--job", c.job_yaml(
        _twice("schema_version: 1")), "-o", c.out("r.html")], 1, "duplicate key 'schema_version'"),
    Case("report-hinge-rows-inf", lambda c: ["report", c.bundle(), "-o", c.out("r.html"), "--hinge-rows", "inf"], 2,
         "invalid int value"),
    # ---- fab inspect
    Case("inspect-scan-is-a-folder", lambda c: ["inspect", c.folder("scan.ply"), c.bundle()], 1, "is a folder"),
    Case("inspect-scan-binary", lambda c: ["inspect", c.file("scan.ply", BINARY), c.bundle()], 1,
         "cannot read scan"),
    Case("inspect-unit-nan", lambda c: ["inspect", str(CUBE), c.bundle(), "--scan-unit-mm", "nan"], 2,
         "expected a finite number"),
    Case("inspect-o-under-a-file", lambda c: ["inspect", str(CUBE), c.bundle(), "-o", c.file("af", "x") + "/o"], 1,
         "is a file, not a folder"),
    Case("inspect-o-foreign-folder", lambda c: ["inspect", str(CUBE), c.bundle(), "-o",
                                                c.folder("mine", {"notes.txt": "keep"}), "--force"], 1,
         "is not the output of fab inspect"),
    Case("inspect-o-is-the-bundle", lambda c: (lambda b: ["inspect", b + "/folded.obj", b, "-o", b, "--force"])(
        c.bundle()), 1, "an input of this command"),
    # ---- fab make
    Case("make-unit-mm-nan", lambda c: ["make", str(CUBE), "--printer", str(PRINTER), "--unit-mm", "nan", "-o",
                                        c.out("make")], 2, "expected a finite number"),
    Case("make-o-under-a-file", lambda c: ["make", str(CUBE), "--printer", str(PRINTER), "-o",
                                           c.file("afile", "x") + "/make"], 1, "is a file, not a folder"),
    Case("make-o-foreign-folder", lambda c: ["make", str(CUBE), "--printer", str(PRINTER), "--force", "-o",
                                             c.folder("mine", {"notes.txt": "keep"})], 1, "is not the outputs of"),
    Case("make-o-holds-the-mesh", lambda c: ["make", c.file("m/cube.obj", CUBE.read_bytes()), "--printer",
                                             str(PRINTER), "--force", "-o", str(c.root / "in" / "m")], 1,
         "an input of this command"),
    # ---- fab print: usage (fab.cmd_print's argument types)
    Case("print-faults-unparsable", lambda c: ["print", c.job(), "--sim", "--yes", "--faults", "nonsense!!"], 2,
         "argument --faults"),
    Case("print-faults-ratio-above-1", lambda c: ["print", c.job(), "--sim", "--yes", "--faults", "checksum:2"], 2,
         "outside [0, 1]"),
    Case("print-dialect-unknown", lambda c: ["print", c.job(), "--sim", "--yes", "--dialect", "marln"], 2,
         "did you mean 'marlin'"),
    Case("print-job-missing", lambda c: ["print", str(c.root / "in" / "none"), "--sim", "--yes", "--run-dir",
                                         c.out("run")], 1, "no such file"),
    # ---- fab print: jobs, run folders and resume (drivers, h2-light)
    Case("print-job-z-goes-down", _print_job(lambda t: t.replace("z_um: 400", "z_um: 300", 1)), 1,
         "does not rise above"),
    Case("print-job-z-repeats", _print_job(lambda t: t.replace("z_um: 400", "z_um: 350", 1)), 1,
         "does not rise above"),
    Case("print-job-z-past-travel", _print_job(lambda t: t.replace("z_um: 400", "z_um: 999000", 1)), 1, "999000"),
    Case("print-job-light-gcode-newline", _print_job(lambda t: t.replace("on_gcode: M106 S255",
                                                                         'on_gcode: "M106 S255\\nG1 Z0"', 1)),
          1, "holds a line break"),
    Case("print-job-light-gcode-m112", _print_job(lambda t: t.replace("off_gcode: M107", "off_gcode: M112", 1)),
          1, "emergency stop"),
    Case("print-job-yaml-binary", _print_job(lambda t: "\x00\x01\x02"), 1, "not valid YAML"),
    Case("print-job-yaml-deep", _print_job(lambda t: DEEP_YAML), 1, "not valid YAML"),
    Case("print-job-duplicate-key", _print_job(_twice("schema_version: 1")), 1,
         "duplicate key 'schema_version'"),
    Case("print-run-dir-under-a-file", lambda c: ["print", c.job(), "--sim", "--yes", "--run-dir",
                                                  c.file("afile", "x") + "/run"], 1, "cannot make the run folder"),
    Case("print-resume-run-is-a-file", lambda c: ["print", "--resume", c.file("run", "x"), "--port", "/dev/null",
                                                  "--projector", "record:" + c.out("frames")], 1, "is not a run folder (a file)"),
    Case("print-resume-run-json-corrupt", lambda c: ["print", "--resume", c.folder("run", {
        "run.json": "{not json", "journal.jsonl": ""}), "--port", "/dev/null", "--projector",
        "record:" + c.out("frames")], 1, "run.json is corrupt"),
    # ---- calibration run files
    Case("run-binary", _record(BINARY, "--hinge", "0", "--angle-deg", "40"), 1, "not UTF-8 text"),
    Case("run-utf16", _record(utf16(RUN1), "--hinge", "0", "--angle-deg", "40"), 1, "UTF-16"),
    Case("run-deep", _record(DEEP_YAML, "--hinge", "0", "--angle-deg", "40"), 1, "nested too deeply"),
    Case("run-is-a-folder", lambda c: ["calibrate", "record", c.folder("run.yaml"), "--hinge", "0", "--angle-deg",
                                       "40"], 1, "is a folder"),
    Case("run-missing", lambda c: ["calibrate", "record", str(c.root / "in" / "none.yaml"), "--hinge", "0",
                                   "--angle-deg", "40"], 1, "No such file"),
    Case("run-integer-inf", _record(RUN_TEXT.replace("schema_version: 1", "schema_version: .inf"), "--hinge", "0",
                                    "--angle-deg", "40"), 1, "schema_version: expected an integer"),
    Case("run-integer-nan", _record(RUN_TEXT.replace("- id: 0", "- id: .nan", 1), "--hinge", "0", "--angle-deg",
                                    "40"), 1, "expected an integer"),
    Case("run-duplicate-key", _record(_twice("h_mm: 0.3")(RUN_TEXT), "--hinge", "0", "--angle-deg", "40"), 1,
         "duplicate key 'h_mm'"),
    Case("record-angle-nan", _record(RUN_TEXT, "--hinge", "0", "--angle-deg", "nan"), 2, "--angle-deg"),
    Case("record-width-inf", _record(RUN_TEXT, "--hinge", "0", "--angle-deg", "30", "--width-mm", "inf"), 2,
         "--width-mm"),
    Case("record-hinge-inf", _record(RUN_TEXT, "--hinge", "inf", "--angle-deg", "30"), 2, "invalid int value"),
    Case("record-hinge-not-in-run", _record(RUN_TEXT, "--hinge", "99", "--angle-deg", "30"), 1, "no hinge 99"),
    # ---- CSV records
    Case("csv-binary", _record_csv(BINARY), 1, "not UTF-8 text"),
    Case("csv-utf16", _record_csv(utf16(CSV)), 1, "UTF-16"),
    Case("csv-is-a-folder", lambda c: ["calibrate", "record", c.run_file(), "--csv", c.folder("r.csv")], 1,
         "is a folder"),
    Case("csv-hinge-inf", _record_csv("hinge,angle_deg\n.inf,30\n"), 1, "hinge: expected an integer"),
    Case("csv-hinge-nan", _record_csv("hinge,angle_deg\nnan,30\n"), 1, "hinge: expected an integer"),
    Case("csv-angle-nan", _record_csv("hinge,angle_deg\n0,nan\n"), 1, "expected a finite number"),
    Case("csv-value-past-the-header", _record_csv("hinge,angle_deg\n0,30,99\n"), 1, "the header does not name"),
    Case("csv-value-under-no-name", _record_csv("hinge,,angle_deg\n0,5,30\n"), 1, "the header does not name"),
    Case("csv-column-twice", _record_csv("hinge,angle_deg,angle_deg\n0,30,40\n"), 1, "appears twice"),
    Case("csv-unknown-column", _record_csv("hinge,angle_deg,widht_mm\n0,30,1\n"), 1, "did you mean 'width_mm'"),
    Case("csv-empty", _record_csv(""), 1, "expected columns hinge"),
    # ---- camera and calibration files
    Case("camera-binary", _measure_with_camera(BINARY), 1, "not UTF-8 text"),
    Case("camera-utf16", _measure_with_camera(utf16(CAMERA)), 1, "UTF-16"),
    Case("camera-deep", _measure_with_camera(DEEP_YAML), 1, "nested too deeply"),
    Case("camera-is-a-folder", lambda c: ["calibrate", "measure", c.run_file(), c.file("p.png", b"x"), "--camera",
                                          c.folder("cam.yaml"), "--dry-run"], 1, "is a folder"),
    Case("camera-integer-inf", _measure_with_camera(CAMERA.read_text().replace("image_width: 1920",
                                                                               "image_width: .inf")), 1,
         "image_width: expected an integer"),
    Case("calibration-binary", _width_with(BINARY), 1, "not UTF-8 text"),
    Case("calibration-utf16", _width_with(utf16(CALIBRATION)), 1, "UTF-16"),
    Case("calibration-deep", _width_with(DEEP_YAML), 1, "nested too deeply"),
    Case("calibration-a-list", _width_with("[1]\n"), 1, "expected a mapping"),
    Case("calibration-duplicate-key", _width_with(_twice("dof: 46")(CALIBRATION.read_text())), 1,
         "duplicate key 'dof'"),
    Case("camera-duplicate-key", _measure_with_camera(_twice("image_width: 1920")(CAMERA.read_text())), 1,
         "duplicate key 'image_width'"),
    Case("width-angle-nan", lambda c: ["calibrate", "width", "--calibration", "paper", "--angle-deg", "nan"], 2,
         "--angle-deg"),
    # ---- calibrate camera / plan / fit / measure outputs
    Case("camera-squares-2000x2000", lambda c: ["calibrate", "camera", "--squares", "2000x2000", "--board-png",
                                                c.out("board.png")], 1, "needs 2000000 markers"),
    Case("camera-board-too-large", lambda c: ["calibrate", "camera", "--square-mm", "1000", "--marker-mm", "700",
                                              "--board-png", c.out("board.png")], 1, "px a side"),
    Case("camera-squares-unparsable", lambda c: ["calibrate", "camera", "--squares", "7by5", "--board-png",
                                                 c.out("board.png")], 1, "COLSxROWS"),
    Case("camera-o-is-a-photo", lambda c: (lambda p: ["calibrate", "camera", p, "-o", p])(c.file("p.png", b"x")), 1,
         "is also an input"),
    Case("cal-plan-film-nan", _cal_plan("--film-mm", "nan", "-o", "x.yaml"), 2, "--film-mm"),
    Case("cal-plan-panel-inf", _cal_plan("--panel-mm", "inf", "-o", "x.yaml"), 2, "--panel-mm"),
    Case("cal-plan-widths-nan", _cal_plan("--widths-mm", "1,nan", "-o", "x.yaml"), 1, "expected a finite number"),
    Case("cal-plan-o-under-a-file", lambda c: _cal_plan("-o", c.file("afile", "x") + "/run.yaml")(c), 1,
         "cannot make the coupon folder"),
    Case("cal-plan-o-read-only", lambda c: _cal_plan("-o", str(READ_ONLY / "fab4d-run.yaml"))(c), 1, "fab4d-run"),
    Case("cal-plan-o-is-a-folder", lambda c: _cal_plan("-o", c.folder("runs"))(c), 1, "is a folder"),
    Case("cal-plan-force-over-records", lambda c: _cal_plan("--force", "-o", c.run_file())(c), 1,
         "never overwritten, not even with --force"),
    Case("cal-plan-force-over-a-calibration", lambda c: _cal_plan("--force", "-o", c.file(
        "cal.yaml", CALIBRATION.read_bytes()))(c), 1, "is not a run file"),
    Case("cal-plan-coupon-folder-foreign", lambda c: (c.folder("run.coupon", {"notes.txt": "keep"}),
                                                      _cal_plan("-o", str(c.root / "in" / "run.yaml"))(c))[1], 1,
         "never replaced"),
    Case("fit-run-is-a-folder", lambda c: ["calibrate", "fit", c.folder("r.yaml"), "-o", c.out("cal.yaml")], 1,
         "is a folder"),
    Case("fit-run-binary", lambda c: ["calibrate", "fit", c.file("r.yaml", BINARY), "-o", c.out("cal.yaml")], 1,
         "not UTF-8 text"),
    Case("fit-o-is-an-input", lambda c: (lambda a, b: ["calibrate", "fit", a, b, "-o", a])(
        c.run_file("r1.yaml"), c.run_file("r2.yaml", RUN2)), 1, "is also an input"),
    Case("fit-o-is-an-input-by-another-path", lambda c: (lambda a: ["calibrate", "fit", a, "-o",
                                                                    str(pathlib.Path(a).parent / "." / "r1.yaml")])(
        c.run_file("r1.yaml")), 1, "is also an input"),
    Case("fit-o-is-another-run", lambda c: ["calibrate", "fit", c.run_file("r1.yaml"), "-o",
                                            c.run_file("r2.yaml", RUN2)], 1, "a run file is never overwritten"),
    Case("fit-plot-is-an-input", lambda c: (lambda a: ["calibrate", "fit", a, "-o", c.out("cal.yaml"), "--plot", a])(
        c.run_file("r1.yaml")), 1, "is also an input"),
    Case("fit-o-under-a-file", lambda c: ["calibrate", "fit", c.run_file(), "-o", c.file("af", "x") + "/cal.yaml"],
         1, "is a file"),
    Case("fit-o-in-a-missing-folder", lambda c: ["calibrate", "fit", c.run_file(), "-o", c.out("no/cal.yaml")], 1,
         "is missing"),
    Case("fit-o-read-only", lambda c: ["calibrate", "fit", c.run_file(), "-o", str(READ_ONLY / "fab4d-cal.yaml")], 1,
         "cannot write in"),
    Case("camera-o-read-only", lambda c: ["calibrate", "camera", c.file("p.png", b"x"), "-o",
                                          str(READ_ONLY / "fab4d-camera.yaml")], 1, "cannot write in"),
    Case("fit-outlier-sigma-nan", lambda c: ["calibrate", "fit", c.run_file(), "-o", c.out("c.yaml"),
                                             "--outlier-sigma", "nan"], 2, "--outlier-sigma"),
    Case("measure-run-is-a-folder", lambda c: ["calibrate", "measure", c.folder("run.yaml"), c.file("p.png", b"x"),
                                               "--camera", str(CAMERA)], 1, "is a folder"),
    Case("measure-photo-is-a-folder", lambda c: ["calibrate", "measure", c.run_file(), c.folder("photos"),
                                                 "--camera", str(CAMERA), "--dry-run"], 1, "cannot read image"),
    Case("measure-out-dir-is-a-file", lambda c: ["calibrate", "measure", c.run_file(), c.file("p.png", b"x"),
                                                 "--camera", str(CAMERA), "--out-dir", c.file("od", "x")], 1,
         "is a file"),
]


def _ply() -> bytes:
    import trimesh

    m = trimesh.load(str(CUBE), process=False, force="mesh")
    return trimesh.exchange.ply.export_ply(m, encoding="binary")


def _stl() -> bytes:
    import trimesh

    return trimesh.exchange.stl.export_stl(trimesh.load(str(CUBE), process=False, force="mesh"))


def snapshot(root: pathlib.Path) -> dict:
    """Every file and folder under ``root``: relative path -> sha256 of the content (None for a folder)."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for d in dirnames:
            out[os.path.relpath(os.path.join(dirpath, d), root)] = None
        for f in filenames:
            p = os.path.join(dirpath, f)
            with open(p, "rb") as fh:
                out[os.path.relpath(p, root)] = hashlib.sha256(fh.read()).hexdigest()
    return out


def run_cli(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as exc:  # argparse's usage errors
        return exc.code


def _params() -> list:
    return [pytest.param(case, id=case.id,
                         marks=[pytest.mark.xfail(strict=True, reason=case.owner)] if case.owner else [])
            for case in CASES]


@pytest.mark.parametrize("case", _params())
def test_bad_input_is_one_line_and_writes_nothing(case, designed, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # outputs with a default place (./runs/...) land here too
    if "read-only" in case.id and not READ_ONLY.is_dir():
        pytest.skip(f"no {READ_ONLY} here")
    ctx = Ctx(tmp_path, designed)
    argv = case.argv(ctx)
    before = snapshot(tmp_path)
    capsys.readouterr()
    rc = run_cli(["-q", *argv])
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert "Traceback" not in err
    assert len(lines) == 1, err
    assert lines[0].startswith("fab ") and case.needle in lines[0], lines[0]
    assert rc == case.code, lines[0]
    assert snapshot(tmp_path) == before


def test_case_ids_are_unique():
    ids = [c.id for c in CASES]
    assert len(ids) == len(set(ids))


def test_no_option_is_parsed_with_bare_float():
    """float() takes 'nan' and 'inf'; every float option goes through fab.arg_types.finite_float instead."""
    from fab.arg_types import finite_float

    import argparse

    def actions(parser):
        for a in parser._actions:
            yield parser.prog, a
            if isinstance(a, argparse._SubParsersAction):
                for sub in a.choices.values():
                    yield from actions(sub)

    seen = list(actions(build_parser()))
    assert sum(a.type is finite_float for _, a in seen) >= 15
    assert [f"{prog} {a.option_strings}" for prog, a in seen if a.type is float] == []


@pytest.mark.parametrize("text", ["nan", "NaN", "inf", "-inf", "1e999", "x", ""])
def test_finite_float_refuses(text):
    import argparse

    from fab.arg_types import finite_float

    with pytest.raises(argparse.ArgumentTypeError):
        finite_float(text)


BOM = codecs.BOM_UTF8


@pytest.mark.parametrize("kind", ["run", "csv", "calibration", "printer", "constraints", "mesh"])
def test_a_utf8_bom_is_read(kind, designed, tmp_path, capsys):
    """Excel and Notepad begin UTF-8 files with a byte-order mark: each reader takes the file as without it."""
    def bom(name, src: pathlib.Path) -> str:
        p = tmp_path / name
        p.write_bytes(BOM + src.read_bytes())
        return str(p)

    run = tmp_path / "run.yaml"
    run.write_bytes(RUN1.read_bytes())
    if kind == "run":
        argv = ["calibrate", "record", bom("bom.yaml", RUN1), "--hinge", "0", "--angle-deg", "40"]
    elif kind == "csv":
        argv = ["calibrate", "record", str(run), "--csv", bom("bom.csv", CSV)]
    elif kind == "calibration":
        argv = ["calibrate", "width", "--calibration", bom("cal.yaml", CALIBRATION), "--angle-deg", "60"]
    elif kind == "printer":
        argv = ["plan", str(designed.bundle), "--printer", bom("printer.yaml", PRINTER), "--policy", "rigid", "-o",
                str(tmp_path / "job")]
    elif kind == "constraints":
        c = tmp_path / "c.yaml"
        c.write_text("forbidden: [{vertices: [0]}]\n")
        argv = ["design", str(CUBE), "-o", str(tmp_path / "d"), "--samples", "200", "--constraints",
                bom("cons.yaml", c)]
    else:
        argv = ["design", bom("cube.obj", CUBE), "-o", str(tmp_path / "d"), "--samples", "200"]
    assert run_cli(["-q", *argv]) == 0, capsys.readouterr().err
    if kind == "csv":  # every row arrived: the first column was read as hinge, not as '\ufeffhinge'
        rows = [line for line in CSV.read_text().splitlines()[1:] if line.strip()]
        records = yaml.safe_load(run.read_text())["records"]
        assert len(records) == len(yaml.safe_load(RUN1.read_text())["records"]) + len(rows)
        assert [r["hinge"] for r in records[-len(rows):]] == [int(r.split(",")[0]) for r in rows]
    if kind == "mesh":  # the first vertex was not lost to the mark
        from design.intake import read_mesh_arrays

        V, _ = read_mesh_arrays(CUBE)
        Vb, _ = read_mesh_arrays(tmp_path / "cube.obj")
        assert Vb.shape == V.shape and (Vb == V).all()


def test_unread_hinge_table_columns_are_named(designed, tmp_path, capsys):
    """A column of hinges.csv that fab does not read is named in a warning, not dropped in silence."""
    b = tmp_path / "b"
    shutil.copytree(designed.bundle, b)
    text = (b / "hinges.csv").read_text().splitlines()
    (b / "hinges.csv").write_text("\n".join([text[0] + ",width_mm"] + [r + ",1.5" for r in text[1:]]) + "\n")
    assert run_cli(["plan", str(b), "--printer", str(PRINTER), "--policy", "rigid", "-o", str(tmp_path / "j")]) == 0
    warnings = [line for line in capsys.readouterr().err.splitlines() if line.startswith("WARNING")]
    assert warnings == [f"WARNING fab.bundle_io: {b / 'hinges.csv'}: column(s) 'width_mm' are not read "
                        f"(fab reads v0, v1, angle_rad, length)"]
