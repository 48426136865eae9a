"""Which form an angle-width law takes: the paper's straight line or a monotone piecewise-linear law."""

from __future__ import annotations

import enum


class LawModel(str, enum.Enum):
    """The form of the law: the paper's straight line, or a non-decreasing piecewise-linear law from (0, 0)."""

    LINEAR = "linear"
    MONOTONE = "monotone"
