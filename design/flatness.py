"""Whether a design folds at all: a folded shape that collapsed to the flat sheet, against a curved input.

Every exactification step after the joint finisher falls back toward the flat pattern (design.exactify), and the
last resort starts from it: where nothing folds the surface, the design that comes out is the flat sheet itself,
or nearly, exact but nowhere near the input (on a highly curved 110k-face bust: every hinge at 0 degrees, a
Hausdorff mean of 16 % of the diagonal; issue 23). Such a design must not pass for a result.

The measure is the depth of a shape: the RMS distance of its vertices to their best-fitting plane, relative to
the input's bounding-box diagonal. A design has *collapsed* when the input is not flat (its depth is at least
:data:`CURVED_DEPTH_REL`) and the folded shape keeps less than :data:`COLLAPSE_RATIO` of the input's depth. Measured
on 2026-12-21 (commit d29fc6f), the designs of the cut benchmark's meshes (saddle, two faces, cap, hemisphere, open
cube; uncut and hybrid) keep 0.57 to 0.99 of their input's depth, the uncut hand (14 % from its input) 0.24, the
head 0.55; the flat sheet keeps 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# an input shallower than this (relative to its diagonal) is a flat part: a flat design is right for it
CURVED_DEPTH_REL = 0.01
# a folded shape with less than this share of the input's depth has collapsed toward the flat sheet
COLLAPSE_RATIO = 0.1


def depth(V: np.ndarray) -> float:
    """RMS distance of the points V (n, 3) to their best-fitting plane (model units)."""
    V = np.asarray(V, dtype=np.float64)
    if len(V) < 3:
        return 0.0
    s = np.linalg.svd(V - V.mean(axis=0), compute_uv=False)
    return float(s[-1] / np.sqrt(len(V))) if len(s) == 3 else 0.0


@dataclass(frozen=True)
class Flatness:
    """How flat a folded shape is next to its input.

    Attributes
    ----------
    depth_rel : float
        The folded shape's depth (:func:`depth`) relative to the input's bounding-box diagonal.
    input_depth_rel : float
        The input's.
    max_fold_rad : float
        The largest |fold angle| of the design's hinges.
    """

    depth_rel: float
    input_depth_rel: float
    max_fold_rad: float

    @property
    def collapsed(self) -> bool:
        """The input is curved and the folded shape kept less than COLLAPSE_RATIO of its depth."""
        return self.input_depth_rel >= CURVED_DEPTH_REL and self.depth_rel < COLLAPSE_RATIO * self.input_depth_rel


def flatness(X: np.ndarray, V_input: np.ndarray, fold_angle_rad: np.ndarray) -> Flatness:
    """The :class:`Flatness` of the folded shape X (n, 3) against the input's vertices V_input (k, 3), with the
    design's hinge angles ``fold_angle_rad`` (h,)."""
    diag = float(np.linalg.norm(np.ptp(np.asarray(V_input, dtype=np.float64), axis=0))) or 1.0
    a = np.abs(np.asarray(fold_angle_rad, dtype=np.float64))
    return Flatness(depth_rel=depth(X) / diag, input_depth_rel=depth(V_input) / diag,
                    max_fold_rad=float(a.max()) if len(a) else 0.0)
