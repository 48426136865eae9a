"""Checked reading of calibration's YAML files (run files, calibration files, camera files): unknown keys are
rejected with a did-you-mean, values are range-checked, a key given twice is refused.

Every message names the file and the key path, the value found and what was expected. The files themselves
are read by :func:`read_text` and :func:`load_yaml`: UTF-8 (a leading byte-order mark, as Excel and Notepad
write, is dropped); a folder, a binary file, UTF-16 text, YAML nested too deeply, or a mapping that holds a key
twice (:class:`UniqueKeyLoader`; PyYAML would keep the last one without a word) is refused in one line.

The leaf packages import nothing from each other, so design, calibration and drivers each keep their own copy of
the loader and of :func:`closest` (fab uses calibration's); tests/test_config_files.py runs them all over one
table, so the copies cannot drift apart. No library keeps the message: PyYAML keeps a repeated key's last value
without a word, and ruamel.yaml, which refuses it, names the mapping's start rather than the key's first place.
"""

from __future__ import annotations

import codecs
import difflib
import math
import os
import pathlib
from typing import Any, Iterable

import yaml

from calibration.errors import CalibrationError

_MERGE_TAG = "tag:yaml.org,2002:merge"

# checked longest first: a UTF-32 LE mark begins with the UTF-16 LE one
_OTHER_BOMS = ((codecs.BOM_UTF32_LE, "UTF-32"), (codecs.BOM_UTF32_BE, "UTF-32"), (codecs.BOM_UTF16_LE, "UTF-16"),
               (codecs.BOM_UTF16_BE, "UTF-16"))


class UniqueKeyLoader(yaml.SafeLoader):
    """PyYAML's safe loader that refuses a mapping holding the same key twice (a ConstructorError marking the
    second one and naming the first); keys merged in with ``<<: *anchor`` may be overridden."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            first: dict = {}
            for key_node, _ in node.value:
                if key_node.tag == _MERGE_TAG:
                    continue
                key = self.construct_object(key_node, deep=deep)
                try:
                    seen = first.setdefault(key, key_node)
                except TypeError:  # an unhashable key: the base constructor refuses it
                    continue
                if seen is not key_node:
                    at = seen.start_mark
                    raise yaml.constructor.ConstructorError(
                        None, None, f"duplicate key '{key}' (first at line {at.line + 1}, column {at.column + 1})",
                        key_node.start_mark)
        return super().construct_mapping(node, deep=deep)


def closest(word, candidates) -> str | None:
    """The candidate ``word`` was most likely meant as: the only one it begins, else the nearest by difflib."""
    word, candidates = str(word), [str(c) for c in candidates]
    starts = [c for c in candidates if c.startswith(word)] if len(word) > 2 else []
    near = starts if len(starts) == 1 else difflib.get_close_matches(word, candidates, n=1, cutoff=0.6)
    return near[0] if near else None


def did_you_mean(word, known) -> str:
    """The hint after an unknown name: ``; did you mean 'x'?``, or the known names when none is close."""
    near = closest(word, known)
    return f"; did you mean '{near}'?" if near else f"; known keys: {', '.join(map(str, known))}"


def read_text(path: str | os.PathLike, what: str) -> str:
    """The UTF-8 text of the file ``path`` (a ``what``, e.g. "run file", for the messages).

    Raises
    ------
    CalibrationError
        If ``path`` is missing, a folder, unreadable, or not UTF-8 text (:func:`decode_text`).
    """
    path = pathlib.Path(path)
    if path.is_dir():
        raise CalibrationError(f"{path}: is a folder, not a {what}")
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise CalibrationError(f"{path}: cannot read {what} ({e.strerror})") from None
    return decode_text(raw, str(path), what)


def decode_text(raw: bytes, where: str, what: str | None = None) -> str:
    """``raw`` as UTF-8 text, a leading byte-order mark (as Excel and Notepad write) dropped.

    ``where`` begins each message (the file); ``what`` names the kind of file in it ("run file"), None for text
    of any kind (fab's files: "save it as UTF-8 text").

    Raises
    ------
    CalibrationError
        For UTF-16 or UTF-32 text, bytes that are not UTF-8, or NUL bytes (a binary file, or UTF-16 without a
        byte-order mark).
    """
    if raw.startswith(codecs.BOM_UTF8):
        raw = raw[len(codecs.BOM_UTF8):]
    for bom, name in _OTHER_BOMS:
        if raw.startswith(bom):
            raise CalibrationError(f"{where}: the {what or 'file'} is {name} text; save it as UTF-8")
    try:
        decoded = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        it = f"the {what}" if what else "it"
        raise CalibrationError(f"{where}: not UTF-8 text (byte 0x{raw[e.start]:02x} at offset {e.start}); "
                               f"is it a binary file? save {it} as UTF-8 text") from None
    if "\x00" in decoded:
        raise CalibrationError(f"{where}: holds NUL bytes: a binary file (or UTF-16 without a byte-order mark), "
                               f"not {f'a {what}' if what else 'text'}")
    return decoded


def load_yaml(path: str | os.PathLike, what: str) -> Any:
    """The YAML document in ``path`` (:class:`UniqueKeyLoader`); None for an empty file.

    Raises
    ------
    CalibrationError
        As :func:`read_text` and :func:`parse_yaml`.
    """
    return parse_yaml(read_text(path, what), path, what)


def parse_yaml(text: str, path: str | os.PathLike, what: str) -> Any:
    """The YAML document ``text`` of the file ``path`` (a ``what``, for the messages); None when empty.

    Raises
    ------
    CalibrationError
        For invalid YAML (with line and column; a key given twice in one mapping is invalid) or nesting too deep
        to read.
    """
    try:
        return yaml.load(text, Loader=UniqueKeyLoader)  # noqa: S506 - a safe loader
    except yaml.YAMLError as e:
        raise CalibrationError(f"{path}: not valid YAML ({yaml_reason(e)})") from None
    except RecursionError:
        raise CalibrationError(f"{path}: nested too deeply to be a {what}") from None


def yaml_reason(exc: yaml.YAMLError) -> str:
    """A YAML error in one line: where (line, column) and what."""
    mark, problem = getattr(exc, "problem_mark", None), getattr(exc, "problem", None)
    if mark is not None and problem:
        return f"line {mark.line + 1}, column {mark.column + 1}: {problem}"
    return " ".join(str(exc).split())


def check_keys(mapping: Any, where: str, required: Iterable[str], optional: Iterable[str] = ()) -> dict:
    """Return ``mapping`` as a dict after checking it holds the required keys and no unknown ones.

    Raises
    ------
    CalibrationError
        If ``mapping`` is not a mapping, a required key is missing or a key is unknown.
    """
    if not isinstance(mapping, dict):
        raise CalibrationError(f"{where}: expected a mapping, found {type(mapping).__name__}")
    required, optional = list(required), list(optional)
    known = required + optional
    for key in mapping:
        if key not in known:
            raise CalibrationError(f"{where}: unknown key '{key}'{did_you_mean(key, known)}")
    for key in required:
        if key not in mapping:
            raise CalibrationError(f"{where}: missing key '{key}'")
    return mapping


def number(value: Any, where: str, *, lo: float | None = None, hi: float | None = None,
           lo_open: bool = False, what: str = "a number") -> float:
    """A finite float within [lo, hi] (or (lo, hi] with ``lo_open``), else a CalibrationError naming ``where``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise CalibrationError(f"{where}: expected {what}, found {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise CalibrationError(f"{where}: expected a finite number, found {value!r}")
    if lo is not None and (x < lo or (lo_open and x == lo)):
        raise CalibrationError(f"{where}: expected {what} {'>' if lo_open else '>='} {lo:g}, found {x:g}")
    if hi is not None and x > hi:
        raise CalibrationError(f"{where}: expected {what} <= {hi:g}, found {x:g}")
    return x


def integer(value: Any, where: str, *, lo: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise CalibrationError(f"{where}: expected an integer, found {value!r}")
    if lo is not None and value < lo:
        raise CalibrationError(f"{where}: expected an integer >= {lo}, found {value}")
    return int(value)


def text(value: Any, where: str, *, allow_none: bool = True) -> str | None:
    if value is None and allow_none:
        return None
    if not isinstance(value, (str, int, float)) or isinstance(value, bool):
        raise CalibrationError(f"{where}: expected text, found {value!r}")
    return str(value)
