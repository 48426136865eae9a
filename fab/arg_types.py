"""Argument types of the `fab` command line: each turns one option's text into its value or refuses it.

argparse reports a refused value as a usage error (exit 2) naming the option, as it does for ``--samples x``.
"""

from __future__ import annotations

import argparse
import math


def panel_sizes(text: str):
    """``--panel-mm``: ``auto`` (the sizes design.printable_search.AUTO_PANEL_MM), one length, or lengths separated by
    commas (``9,12``), each a positive finite number of mm.

    Raises
    ------
    argparse.ArgumentTypeError
        For anything else.
    """
    if text.strip().lower() == "auto":
        return "auto"
    sizes = tuple(finite_float(part) for part in text.split(","))
    if not all(x > 0 for x in sizes):
        raise argparse.ArgumentTypeError(f"expected auto or positive lengths in mm, found {text!r}")
    return sizes[0] if len(sizes) == 1 else sizes


def finite_float(text: str) -> float:
    """The float ``text`` spells, refusing ``nan`` and ``inf`` (``float()`` accepts both, and they then pass
    every ``x <= 0`` check and end up in the outputs).

    Raises
    ------
    argparse.ArgumentTypeError
        If ``text`` is not a number, or not a finite one.
    """
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, found {text!r}") from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"expected a finite number, found {text!r}")
    return x
