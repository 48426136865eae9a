"""Checked reading of fab's configuration: one schema table, one loader, one did-you-mean.

- YAML is parsed by calibration's strict loader (fab may use the leaves): :class:`UniqueKeyLoader`, which refuses a
  key given twice in one mapping (PyYAML keeps the last one without a word), :func:`closest` and
  :func:`did_you_mean` are :mod:`calibration.config_keys`'; :func:`fab.text_files.load_yaml` reads every YAML file
  fab is given with them.
- A schema table is a dict of :class:`Key` (one value: type, range, default, meaning) and :class:`Section`
  (a nested mapping). :func:`check` validates parsed YAML against it, Klipper style: the first unknown key, missing
  key, wrong type or value out of range is a :class:`~fab.errors.FabError` in one line naming the file and the key
  path, with a did-you-mean (:func:`closest`) for a mistyped key.
- :func:`json_schema` turns the same table into a JSON Schema (draft 2020-12) for editors, so the published schema
  cannot drift from the checks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from calibration.config_keys import UniqueKeyLoader, closest, did_you_mean
from fab.errors import FabError

__all__ = ["Key", "SameAs", "Section", "UniqueKeyLoader", "check", "closest", "did_you_mean", "json_schema",
           "unit_of"]


class SameAs:
    """A default that copies another key of the same section."""

    def __init__(self, key: str):
        self.key = key


@dataclass(frozen=True)
class Key:
    """One key of a schema table.

    Parameters
    ----------
    type : type or tuple of str
        ``int``, ``float``, ``str`` or ``bool``; a tuple lists the words allowed.
    doc : str
        What the key means (the JSON Schema's description; :func:`unit_of` adds the unit its name carries).
    lo, hi : float, optional
        The closed range of a number.
    default : optional
        The value when the key is absent; None when it must be given; :class:`SameAs` to copy another key.
    """

    type: Any
    doc: str
    lo: float | None = None
    hi: float | None = None
    default: Any = None


@dataclass(frozen=True)
class Section:
    """A nested mapping of a schema table: ``keys`` maps names to :class:`Key` or :class:`Section`."""

    doc: str
    keys: dict

    @property
    def optional(self) -> bool:
        """A section may be left out when every key in it has a default (it then takes them all)."""
        return all(isinstance(k, Key) and k.default is not None for k in self.keys.values())


def check(data, schema: dict, source: str, where: str = "") -> dict:
    """``data`` checked against the schema table, with every default filled in.

    Raises
    ------
    FabError
        Naming ``source`` and the key path: a section that is not a mapping, an unknown key (with a
        did-you-mean), a missing key or section, a wrong type or a value out of range.
    """
    if not isinstance(data, dict):
        raise FabError(f"{source}: {where or 'top level'} must be a mapping, got {type(data).__name__}")
    for key in data:
        if key not in schema:
            raise FabError(f"unknown key '{key}' in {source}" + (f": {where}" if where else "")
                           + did_you_mean(key, schema))
    out = {}
    for key, spec in schema.items():
        path = f"{where}.{key}" if where else key
        if isinstance(spec, Section):
            if key not in data and not spec.optional:
                raise FabError(f"{source}: missing section '{path}'")
            out[key] = check(data.get(key, {}), spec.keys, source, path)
        elif key in data:
            out[key] = _value(data[key], spec, path, source)
        elif spec.default is None:
            raise FabError(f"{source}: missing key '{path}'")
        else:
            out[key] = out[spec.default.key] if isinstance(spec.default, SameAs) else spec.default
    return out


def _value(v, spec: Key, path: str, source: str):
    typ, lo, hi = spec.type, spec.lo, spec.hi
    if isinstance(typ, tuple):
        if v not in typ:
            raise FabError(f"{source}: {path} must be one of {', '.join(typ)}, got {v!r}")
        return v
    if typ is bool:
        if not isinstance(v, bool):
            raise FabError(f"{source}: {path} must be true or false, got {v!r}")
        return v
    if typ is str:
        if not isinstance(v, str):
            raise FabError(f"{source}: {path} must be a string, got {v!r}")
        return v
    if (isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
            or (typ is int and float(v) != int(v))):
        raise FabError(f"{source}: {path} must be {'an integer' if typ is int else 'a finite number'}, got {v!r}")
    v = typ(v)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise FabError(f"{source}: {path} = {v} is out of range [{lo}, {hi}]")
    return v


# a key's name carries its unit (docs: units in names); the longest suffix that matches wins
UNITS = {"_mm_min": "millimetres per minute", "_um": "micrometres", "_mm": "millimetres", "_px": "pixels",
         "_s": "seconds", "_deg": "degrees", "_rad": "radians"}


def unit_of(name: str) -> str | None:
    """The unit the key ``name`` carries in its suffix (``exposure_s`` -> seconds), or None."""
    for suffix in sorted(UNITS, key=len, reverse=True):
        if name.endswith(suffix):
            return UNITS[suffix]
    return None


_JSON_TYPES = {int: "integer", float: "number", str: "string", bool: "boolean"}


def json_schema(schema: dict, *, title: str, description: str, doc_id: str | None = None) -> dict:
    """The schema table as a JSON Schema (draft 2020-12): types, ranges, enums, defaults, required keys, units in
    the descriptions, and ``additionalProperties: false`` at every level, as :func:`check` refuses unknown keys."""
    out = {"$schema": "https://json-schema.org/draft/2020-12/schema"}
    if doc_id:
        out["$id"] = doc_id
    out.update(title=title, description=description)
    out.update(_object(schema))
    return out


def _object(keys: dict) -> dict:
    props = {name: _section(spec) if isinstance(spec, Section) else _key(name, spec) for name, spec in keys.items()}
    required = [name for name, spec in keys.items()
                if (not spec.optional if isinstance(spec, Section) else spec.default is None)]
    out = {"type": "object", "properties": props}
    if required:
        out["required"] = required
    out["additionalProperties"] = False
    return out


def _section(spec: Section) -> dict:
    return {"description": spec.doc, **_object(spec.keys)}


def _key(name: str, spec: Key) -> dict:
    unit = unit_of(name)
    doc = f"{spec.doc}; in {unit}" if unit and spec.type in (int, float) else spec.doc
    if isinstance(spec.default, SameAs):
        doc += f"; default: the value of {spec.default.key}"
    out: dict = {"description": doc}
    if isinstance(spec.type, tuple):
        out.update(type="string", enum=list(spec.type))
    else:
        out["type"] = _JSON_TYPES[spec.type]
    if spec.lo is not None:
        out["minimum"] = spec.lo
    if spec.hi is not None:
        out["maximum"] = spec.hi
    if spec.default is not None and not isinstance(spec.default, SameAs):
        out["default"] = spec.default
    return out
