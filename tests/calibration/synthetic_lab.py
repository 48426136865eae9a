"""A synthetic lab whose coupons measure narrow hinges: run files drawn from a known smooth monotone law.

The law follows the paper's line above about 1 mm (alpha ~ 0.42 + 0.31 L at h = d = 0.3 mm) and bends smoothly
down to (0, 0) below it, as a hinge of no width does not fold:

    alpha(L) = 0.42 (1 - exp(-L / 0.3 mm)) + 0.31 L        (radians, L in mm)

Every (width, direction) is printed ``replicates`` times in each run; each run has its own level (oven, film
batch: ``between_deg``) and each hinge its own scatter (``within_deg``). Everything comes from one seed.
"""

import math

import numpy as np

from calibration.run_file import Record, append_records, new_run_doc, write_new_run

H_MM, D_MM = 0.3, 0.3
WIDTHS_MM = (0.05, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.5, 4.0, 6.0, 8.0)


def true_angle_rad(width_mm):
    """The synthetic lab's true law, radians, for widths in mm (float or array)."""
    w = np.asarray(width_mm, dtype=float)
    return 0.42 * (1.0 - np.exp(-w / 0.3)) + 0.31 * w


def narrow_runs(directory, seed: int, *, n_runs: int = 3, replicates: int = 3, within_deg: float = 3.0,
                between_deg: float = 2.0, widths_mm=WIDTHS_MM, prefix: str = "narrow", notes: str | None = None):
    """Write ``n_runs`` run files in ``directory`` with angles recorded from :func:`true_angle_rad` plus noise.

    Returns the list of paths. Valleys are recorded positive, mountains negative (only |angle| is fitted).
    """
    rng = np.random.default_rng(seed)
    paths = []
    for j in range(n_runs):
        path = directory / f"{prefix}{j + 1}.yaml"
        n = len(widths_mm) * 2 * replicates
        run = write_new_run(path, new_run_doc(run_id=f"{prefix}-{j + 1}", created="", widths_mm=widths_mm,
                                              directions=("valley", "mountain"), replicates=replicates, h_mm=H_MM,
                                              d_mm=D_MM, marker_side_mm=20.0,
                                              slots=rng.permutation(n).tolist(),
                                              extra={"notes": notes} if notes else None))
        level = rng.normal(0.0, math.radians(between_deg))
        recs = []
        for h in run.hinges:
            alpha = float(true_angle_rad(h.width_mm)) + level + rng.normal(0.0, math.radians(within_deg))
            alpha = min(abs(alpha), math.pi)
            recs.append(Record(hinge=h.id, angle_rad=alpha if h.direction == "valley" else -alpha,
                               source="synthetic", time=""))
        append_records(path, recs)
        paths.append(path)
    return paths
