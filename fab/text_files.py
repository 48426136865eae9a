"""Read the text files fab is given (printer profiles, bundles' report.json, jobs, run folders) or refuse them
in one line: a folder, a binary file, UTF-16 text, invalid or too deeply nested YAML/JSON, a YAML key given twice.

A UTF-8 byte-order mark (as Excel and Notepad write) is accepted and dropped. The checks are the leaves' own, in
fab's words: the file is read by :func:`design.config_keys.read_bytes`, decoded by
:func:`calibration.config_keys.decode_text` and YAML parsed by :func:`calibration.config_keys.parse_yaml` (a key
given twice refused by its :class:`~calibration.config_keys.UniqueKeyLoader`); each problem is a FabError.
"""

from __future__ import annotations

import json

from calibration.config_keys import decode_text, parse_yaml
from calibration.errors import CalibrationError
from design.config_keys import read_bytes
from design.errors import DesignError
from fab.errors import FabError


def read_text(path, what: str) -> str:
    """The text of the file ``path`` (a ``what``, e.g. "printer profile", for the messages).

    Raises
    ------
    FabError
        If ``path`` is missing, a folder, unreadable, UTF-16/32 text, not UTF-8, or holds NUL bytes.
    """
    try:
        return decode_text(read_bytes(path, what), f"{what} {path}")
    except (DesignError, CalibrationError) as exc:
        raise FabError(str(exc)) from None


def load_yaml(path, what: str):
    """The YAML document in ``path`` (safe loader), or None for an empty file.

    Raises
    ------
    FabError
        As :func:`read_text`, and for invalid YAML (a key given twice in one mapping among it: line, column and
        key) or nesting too deep to read.
    """
    text = read_text(path, what)
    try:
        return parse_yaml(text, f"{what} {path}", what)
    except CalibrationError as exc:
        raise FabError(str(exc)) from None


def load_json(path, what: str):
    """The JSON document in ``path``.

    Raises
    ------
    FabError
        As :func:`read_text`, and for invalid JSON or nesting too deep to read.
    """
    text = read_text(path, what)
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise FabError(f"{what} {path}: not valid JSON: {exc}") from None
    except RecursionError:
        raise FabError(f"{what} {path}: nested too deeply to be a {what}") from None


def load_json_object(path, what: str) -> dict:
    """:func:`load_json`, refusing anything but a JSON object."""
    doc = load_json(path, what)
    if not isinstance(doc, dict):
        raise FabError(f"{what} {path}: expected a JSON object {{...}}, found a {type(doc).__name__}")
    return doc
