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

from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import NDArray

from terracover.control.alpha import Alpha

__all__ = ["Barrier"]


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
        """``(h, a, b)``: values and the QP rows ``a . u >= b`` at each point."""
        h = self.value(points)
        a = self.gradient(points)
        v = np.where(np.isfinite(speed_limit), speed_limit, 0.0)
        discrete = -h / dt + 0.5 * dt * self.curvature(points) * v**2
        b = np.maximum(-alpha(h), discrete)
        return h, a, b
