"""Argument types of the `fab` command line: each turns one option's text into its value or refuses it.

argparse reports a refused value as a usage error (exit 2) naming the option, as it does for ``--samples x``.
"""

from __future__ import annotations

import argparse
import math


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
