"""Checked reading of drivers' YAML (the print job, ``job.yaml``): a key given twice is refused, an unknown key is
named with a did-you-mean.

:class:`UniqueKeyLoader` is libyaml's safe loader where PyYAML has it (a 240-layer job.yaml parses in
milliseconds, not half a second) and refuses a mapping that holds a key twice, which PyYAML would keep the last of
without a word. :func:`unknown_key` is the message for a key nobody reads, :func:`yaml_reason` a YAML error in one
line.

The leaf packages import nothing from each other, so design, calibration and drivers each keep their own copy of
the loader and of :func:`closest` (fab uses calibration's); tests/test_config_files.py runs them all over one
table, so the copies cannot drift apart. No library keeps the message: PyYAML keeps a repeated key's last value
without a word, and ruamel.yaml, which refuses it, names the mapping's start rather than the key's first place.
"""

from __future__ import annotations

import difflib

import yaml

_MERGE_TAG = "tag:yaml.org,2002:merge"
_BASE = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class UniqueKeyLoader(_BASE):
    """The safe loader that refuses a mapping holding the same key twice (a ConstructorError marking the second
    one and naming the first); keys merged in with ``<<: *anchor`` may be overridden."""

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


def unknown_key(key, known) -> str:
    """``unknown key 'k'; did you mean 'x'?``, or the known keys when none is close."""
    near = closest(key, known)
    return f"unknown key '{key}'" + (f"; did you mean '{near}'?" if near else f"; known keys: {', '.join(known)}")


def yaml_reason(exc: yaml.YAMLError) -> str:
    """A YAML error in one line: where (line, column) and what."""
    mark, problem = getattr(exc, "problem_mark", None), getattr(exc, "problem", None)
    if mark is not None and problem:
        return f"line {mark.line + 1}, column {mark.column + 1}: {problem}"
    return " ".join(str(exc).split())
