"""One damped least-squares (Levenberg-Marquardt) step: try, and raise the damping until a try is accepted.

Every Gauss-Newton finisher of the design solver (design.developable, design.isometric_fold,
design.joint_isometry) takes its steps the same way: solve the damped normal equations at the current damping
mu, look at the residual the step leads to, keep the step if it is accepted, else raise mu and solve again, at
most a fixed number of times (then the finisher has stalled). What differs is how the caller builds and judges a
step, and the schedule by which mu moves; both are given here as parameters:

- :class:`StepDamping`: mu divided by ``shrink`` on an accepted step (down to ``floor``), multiplied by ``grow``
  on a refused one (the textbook schedule);
- :class:`NielsenDamping`: Nielsen's rule, which scales mu by how well the linear model predicted the decrease
  (the gain ratio rho) and doubles, then quadruples, ... on refusals in a row.

A schedule is a small mutable object the finisher keeps across its iterations: mu carries over from one step to
the next. The finishers that move a folded shape and its pattern together (design.joint_isometry,
design.panel_fold) damp with :func:`per_vertex_scaling`, Marquardt's diagonal shared by each vertex's coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Generic, TypeVar

import numpy as np

T = TypeVar("T")


@dataclass
class StepDamping:
    """mu / shrink (not below ``floor``) after an accepted step, mu * grow after a refused one."""

    mu: float
    shrink: float
    grow: float
    floor: float = 1e-12

    def accepted(self, gain_ratio: float) -> None:
        self.mu = max(self.mu / self.shrink, self.floor)

    def refused(self) -> None:
        self.mu *= self.grow


@dataclass
class NielsenDamping:
    """Nielsen's update (H. B. Nielsen, "Damping parameter in Marquardt's method", 1999): after an accepted step
    with gain ratio rho, mu * max(1/3, 1 - (2 rho - 1)^3) (not below ``floor``) and nu back to 2; after a refused
    one, mu * nu and nu doubled."""

    mu: float
    nu: float = 2.0
    floor: float = 1e-12

    def accepted(self, gain_ratio: float) -> None:
        self.mu, self.nu = max(self.mu * max(1.0 / 3.0, 1.0 - (2.0 * gain_ratio - 1.0) ** 3), self.floor), 2.0

    def refused(self) -> None:
        self.mu, self.nu = self.mu * self.nu, 2.0 * self.nu


@dataclass(frozen=True)
class Trial(Generic[T]):
    """One try at damping mu: whatever the caller needs of it (``value``), whether it is taken, and (for
    :class:`NielsenDamping`) the gain ratio: actual over predicted decrease of the residual."""

    value: T
    accepted: bool
    gain_ratio: float = 1.0


def damped_step(attempt: Callable[[float], Trial[T]], damping: StepDamping | NielsenDamping, max_tries: int,
                on_refused: Callable[[float], None] | None = None) -> T | None:
    """The value of the first accepted ``attempt(mu)``, mu raised by ``damping`` after each refused one.

    Parameters
    ----------
    attempt : callable
        ``attempt(mu) -> Trial``: build and judge the step damped by mu.
    damping : StepDamping or NielsenDamping
        The schedule; updated in place (mu after the accepted try, or after the last refused one).
    max_tries : int
        Tries at most.
    on_refused : callable, optional
        Called with the raised mu after each refused try (a progress line).

    Returns
    -------
    The accepted trial's value, or None when every try was refused (the finisher has stalled).
    """
    for _ in range(max_tries):
        trial = attempt(damping.mu)
        if trial.accepted:
            damping.accepted(trial.gain_ratio)
            return trial.value
        damping.refused()
        if on_refused is not None:
            on_refused(damping.mu)
    return None


def per_vertex_scaling(diagonal: np.ndarray, n_folded: int, n_pattern: int) -> np.ndarray:
    """Marquardt's scaling, one weight per vertex and side: the mean of ``diagonal``'s entries over each vertex's
    coordinates, repeated over them.

    Parameters
    ----------
    diagonal : (3 n_folded + 2 n_pattern,) float
        The diagonal of J^T J over the unknowns: the folded vertices' x, y, z, then the pattern vertices' x, y.
    n_folded, n_pattern : int
        The vertices of the folded shape and of the pattern.

    Returns
    -------
    (3 n_folded + 2 n_pattern,) float
        Per coordinate, the out-of-plane coordinate of a nearly flat vertex, which edge lengths barely see, would
        hardly be damped, and its long steps be refused one after another; one weight per vertex damps it as its
        other coordinates.
    """
    return np.concatenate([np.repeat(diagonal[:3 * n_folded].reshape(n_folded, 3).mean(1), 3),
                           np.repeat(diagonal[3 * n_folded:].reshape(n_pattern, 2).mean(1), 2)])
