"""Read the text files fab is given (printer profiles, bundles' report.json, jobs, run folders) or refuse them
in one line: a folder, a binary file, UTF-16 text, invalid or too deeply nested YAML/JSON, a YAML key given twice.

A UTF-8 byte-order mark (as Excel and Notepad write) is accepted and dropped.
"""

from __future__ import annotations

import codecs
import json
import pathlib

from fab.errors import FabError

# checked longest first: a UTF-32 LE mark begins with the UTF-16 LE one
_OTHER_BOMS = ((codecs.BOM_UTF32_LE, "UTF-32"), (codecs.BOM_UTF32_BE, "UTF-32"), (codecs.BOM_UTF16_LE, "UTF-16"),
               (codecs.BOM_UTF16_BE, "UTF-16"))


def decode_text(raw: bytes, where: str) -> str:
    """``raw`` as UTF-8 text (a leading byte-order mark dropped).

    Raises
    ------
    FabError
        Naming ``where``: UTF-16/32 text, bytes that are not UTF-8, NUL bytes (a binary file).
    """
    if raw.startswith(codecs.BOM_UTF8):
        raw = raw[len(codecs.BOM_UTF8):]
    for bom, name in _OTHER_BOMS:
        if raw.startswith(bom):
            raise FabError(f"{where}: the file is {name} text; save it as UTF-8")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise FabError(f"{where}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start}); "
                       f"is it a binary file? save it as UTF-8 text") from None
    if "\x00" in text:
        raise FabError(f"{where}: holds NUL bytes: a binary file (or UTF-16 without a byte-order mark), not text")
    return text


def read_text(path, what: str) -> str:
    """The text of the file ``path`` (a ``what``, e.g. "printer profile", for the messages).

    Raises
    ------
    FabError
        If ``path`` is missing, a folder, unreadable, or not UTF-8 text (:func:`decode_text`).
    """
    path = pathlib.Path(path)
    if path.is_dir():
        raise FabError(f"{what} {path} is a folder, not a file")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise FabError(f"cannot read {what} {path}: {exc.strerror}") from None
    return decode_text(raw, f"{what} {path}")


def yaml_reason(exc) -> str:
    """A YAML error in one line: where (line, column) and what."""
    mark, problem = getattr(exc, "problem_mark", None), getattr(exc, "problem", None)
    if mark is not None and problem:
        return f"line {mark.line + 1}, column {mark.column + 1}: {problem}"
    return " ".join(str(exc).split())


def load_yaml(path, what: str):
    """The YAML document in ``path`` (safe loader), or None for an empty file.

    Raises
    ------
    FabError
        As :func:`read_text`, and for invalid YAML (a key given twice in one mapping among it: line, column and
        key, :class:`fab.config_keys.UniqueKeyLoader`) or nesting too deep to read.
    """
    text = read_text(path, what)
    import yaml

    from fab.config_keys import UniqueKeyLoader

    try:
        return yaml.load(text, Loader=UniqueKeyLoader)  # noqa: S506 - a safe loader
    except yaml.YAMLError as exc:
        raise FabError(f"{what} {path}: not valid YAML ({yaml_reason(exc)})") from None
    except RecursionError:
        raise FabError(f"{what} {path}: nested too deeply to be a {what}") from None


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
