"""Read-only arrays in the frozen dataclasses calibration hands out (house style: values that cross a package
line cannot be changed by whoever holds them)."""

from __future__ import annotations

import dataclasses

import numpy as np


def read_only_arrays(value) -> None:
    """Make every numpy array field of the dataclass instance ``value`` read-only, in place."""
    for f in dataclasses.fields(value):
        v = getattr(value, f.name)
        if isinstance(v, np.ndarray):
            v.flags.writeable = False
