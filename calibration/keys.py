"""Checked reading of YAML mappings: unknown keys are rejected with a did-you-mean, values are range-checked.

Every message names the file and the key path, the value found and what was expected.
"""

from __future__ import annotations

import difflib
import math
from typing import Any, Iterable

from calibration.errors import CalibrationError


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
            hint = difflib.get_close_matches(str(key), known, n=1)
            extra = f"; did you mean '{hint[0]}'?" if hint else f"; known keys: {', '.join(known)}"
            raise CalibrationError(f"{where}: unknown key '{key}'{extra}")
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
