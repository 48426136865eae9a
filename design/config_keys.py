"""Checked reading of design's YAML files (the cut constraints, ``fab design --constraints``).

:func:`load_yaml` reads a file or refuses it in one line naming it: a folder, a binary or UTF-16 file, invalid
YAML, a key given twice in one mapping (:class:`UniqueKeyLoader`; PyYAML would keep the last one without a word),
nesting too deep. :func:`check_keys` refuses a key nobody reads, with a did-you-mean (:func:`closest`).

The leaf packages import nothing from each other, so design, calibration and drivers each keep their own copy of
the loader and of :func:`closest` (fab uses calibration's); tests/test_config_files.py runs them all over one
table, so the copies cannot drift apart. No library keeps the message: PyYAML keeps a repeated key's last value
without a word, and ruamel.yaml, which refuses it, names the mapping's start rather than the key's first place.
"""

from __future__ import annotations

import codecs
import difflib
import pathlib

import yaml

from design.errors import DesignError

_MERGE_TAG = "tag:yaml.org,2002:merge"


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


def check_keys(mapping: dict, known, where: str) -> None:
    """Refuse the first key of ``mapping`` not among ``known``.

    Raises
    ------
    DesignError
        ``where: unknown key 'k'; did you mean 'x'?`` (or the known keys when none is close).
    """
    for key in mapping:
        if key not in known:
            near = closest(key, known)
            tip = f"; did you mean '{near}'?" if near else f"; known keys: {', '.join(known)}"
            raise DesignError(f"{where}: unknown key '{key}'{tip}")


def load_yaml(path, what: str):
    """The YAML document in the file ``path`` (a ``what``, e.g. "constraints file"), None when empty.

    Raises
    ------
    DesignError
        Naming the file: missing or unreadable, a folder, not UTF-8 text (a leading byte-order mark is dropped),
        NUL bytes, invalid YAML (with line and column; a key given twice is invalid), nested too deeply.
    """
    path = pathlib.Path(path)
    raw = read_bytes(path, what)
    if raw.startswith(codecs.BOM_UTF8):  # as Notepad writes
        raw = raw[len(codecs.BOM_UTF8):]
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise DesignError(f"{path}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start}); save the "
                          f"{what} as UTF-8 (a binary or UTF-16 file?)") from None
    if "\x00" in text:
        raise DesignError(f"{path}: holds NUL bytes: a binary file (or UTF-16), not a {what}")
    try:
        return yaml.load(text, Loader=UniqueKeyLoader)  # noqa: S506 - a safe loader
    except yaml.YAMLError as exc:
        mark, problem = getattr(exc, "problem_mark", None), getattr(exc, "problem", None)
        reason = f"line {mark.line + 1}, column {mark.column + 1}: {problem}" if mark is not None and problem \
            else " ".join(str(exc).split())
        raise DesignError(f"{path}: not valid YAML ({reason})") from None
    except RecursionError:
        raise DesignError(f"{path}: nested too deeply to be a {what}") from None


def read_bytes(path, what: str) -> bytes:
    """The bytes of the file ``path`` (a ``what``, e.g. "constraints file", for the messages).

    Raises
    ------
    DesignError
        ``{what} {path} is a folder, not a file`` or ``cannot read {what} {path}: {reason}``.
    """
    path = pathlib.Path(path)
    if path.is_dir():
        raise DesignError(f"{what} {path} is a folder, not a file")
    try:
        return path.read_bytes()
    except OSError as exc:
        raise DesignError(f"cannot read {what} {path}: {exc.strerror}") from None
