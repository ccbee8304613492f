"""A barrier function ``h(p)`` of one robot's position and the QP row it imposes.

Each barrier gives its value, its gradient and a bound on its negative curvature; from these
:meth:`Barrier.rows` builds the constraint ``grad h . u >= b`` of the safety filter (paper,
eq. 4) in its step-size-aware form: with forward Euler ``p+ = p + dt u`` and ``|u| <= v``,

    h(p+) >= h + dt grad h . u - dt^2 M v^2 / 2,    M = max(0, -lambda_min(Hess h)),

so requiring ``grad h . u >= max(-alpha(h), -h / dt + dt M v^2 / 2)`` keeps the continuous-time
condition where it is the stronger one and guarantees ``h(p+) >= 0`` at every sample. The bound
is exact for barriers of degree <= 2 (constant Hessian); for others the filter checks ``h(p+)``
after the step (see :mod:`terracover.control.filter`).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from numbers import Real
from typing import Any

import numpy as np
from numpy.typing import NDArray

from terracover.control.alpha import Alpha
from terracover.errors import ArgumentError

__all__ = ["Barrier"]


def points_array(points: Any) -> NDArray[np.float64]:
    """``points`` as a float ``(m, 2)`` array, or an ArgumentError.

    Unlike :func:`terracover.world.arena.as_points`, non-finite points pass: the filter
    evaluates barriers at predicted positions, which are NaN where a QP had no solution.
    """
    try:
        arr = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ArgumentError(f"points must be an (m, 2) array of numbers: {exc}") from None
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ArgumentError(f"points must have shape (m, 2), one row per point; got {arr.shape}")
    return arr


def positive_number(value: Any, name: str) -> float:
    """``value`` as a float if it is a positive finite number, else an ArgumentError."""
    if isinstance(value, bool) or not isinstance(value, Real) or not 0 < float(value) < math.inf:
        raise ArgumentError(f"{name} must be a positive finite number, got {value!r}")
    return float(value)


class Barrier(ABC):
    """One smooth barrier ``h``; the safe set is ``{h >= 0}``."""

    #: Readable description, e.g. ``"terrain: x + y - 0.7 >= 0"``.
    name: str

    @abstractmethod
    def value(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """``h`` at ``(m, 2)`` points, ``(m,)``."""

    @abstractmethod
    def gradient(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """``grad h`` at ``(m, 2)`` points, ``(m, 2)``."""

    @abstractmethod
    def curvature(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """``M = max(0, -lambda_min(Hess h))`` at the points, ``(m,)``."""

    @property
    def exact_curvature(self) -> bool:
        """Whether :meth:`curvature` bounds the Hessian everywhere (degree <= 2)."""
        return True

    def rows(
        self,
        points: NDArray[np.float64],
        alpha: Alpha,
        dt: float,
        speed_limit: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """``(h, a, b)``: values and the QP rows ``a . u >= b`` at each point.

        Raises
        ------
        ArgumentError
            Points not an ``(m, 2)`` array, ``alpha`` not an :class:`Alpha`, ``dt`` not
            positive, or a speed limit that is not one number or one per point.
        """
        points = points_array(points)
        if not isinstance(alpha, Alpha):
            raise ArgumentError(f"alpha must be an Alpha (Cubic, Linear), got {alpha!r}")
        dt = positive_number(dt, "dt")
        try:
            limit = np.asarray(speed_limit, dtype=np.float64)
        except (TypeError, ValueError):
            limit = np.empty(0)
        if limit.shape not in ((), (len(points),)):  # a shape test: this runs every step
            raise ArgumentError(
                f"speed_limit must be one number or one per point ({len(points)}), got "
                f"{speed_limit!r}"
            )
        h = self.value(points)
        a = self.gradient(points)
        v = np.where(np.isfinite(limit), limit, 0.0)
        discrete = -h / dt + 0.5 * dt * self.curvature(points) * v**2
        b = np.maximum(-alpha(h), discrete)
        return h, a, b
