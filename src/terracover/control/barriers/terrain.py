"""Terrain barriers: the inequalities that describe a robot's accessible domain."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from terracover.control.barriers.base import Barrier
from terracover.errors import ArgumentError
from terracover.world.species import Constraint

__all__ = ["MinBarrier", "TerrainBarrier"]


class TerrainBarrier(Barrier):
    """``h = c(p)`` for one smooth constraint ``c >= 0`` of the accessible domain.

    Gradient and Hessian are the parsed expression's exact symbolic derivatives.

    Examples
    --------
    >>> from terracover.expr import parse_inequality
    >>> b = TerrainBarrier(Constraint(parse_inequality("x + y**2 - 1 >= 0")))
    >>> b.value(np.array([[1.0, 1.0]])).tolist(), b.gradient(np.array([[1.0, 1.0]])).tolist()
    ([1.0], [[1.0, 2.0]])
    """

    def __init__(self, constraint: Constraint) -> None:
        if not isinstance(constraint, Constraint):
            raise ArgumentError(
                f"a terrain barrier needs a Constraint of an accessible domain, got {constraint!r}"
            )
        self.constraint = constraint
        self.name = f"terrain: {constraint.text}"
        degree = constraint.polynomial_degree
        self._exact = degree is not None and degree <= 2
        self._bend: float | None = None

    @property
    def exact_curvature(self) -> bool:
        return self._exact

    def value(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.constraint.value(points)

    def gradient(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.constraint.gradient(points)

    def curvature(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        if self._exact:
            # Degree <= 2: the Hessian is constant, so its bound is computed once.
            if self._bend is None:
                hess = self.constraint.hessian(np.zeros((1, 2)))
                self._bend = float(max(0.0, -np.linalg.eigvalsh(hess)[0, 0]))
            return np.full(len(points), self._bend)
        hess = self.constraint.hessian(points)
        return np.maximum(0.0, -np.linalg.eigvalsh(hess)[:, 0])


class MinBarrier(Barrier):
    """The paper's combination ``h = min_z h_z`` (Section IV), with the active one's gradient.

    ``min`` is not differentiable where two constraints tie; the gradient there is that of the
    first minimiser. This is why the filter imposes one row per constraint by default.
    """

    def __init__(self, parts: list[Barrier]) -> None:
        if isinstance(parts, Barrier) or not isinstance(parts, Sequence) or not parts:
            raise ArgumentError(f"MinBarrier needs a non-empty list of barriers, got {parts!r}")
        if not all(isinstance(p, Barrier) for p in parts):
            raise ArgumentError(f"MinBarrier combines Barrier objects, got {parts!r}")
        self.parts = list(parts)
        self.name = "min(" + ", ".join(p.name for p in parts) + ")"

    @property
    def exact_curvature(self) -> bool:
        # Where the minimiser switches, h has a kink and no Hessian bounds the step: the
        # filter's post-step check must run (measured: without it, rabbits pulled hard into
        # experiment 2's water reached h = -0.0086).
        return False

    def _active(self, points: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
        values = np.stack([p.value(points) for p in self.parts])
        return values, np.argmin(values, axis=0)

    def value(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        return self._active(points)[0].min(axis=0)

    def gradient(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        _, k = self._active(points)
        grads = np.stack([p.gradient(points) for p in self.parts])
        return grads[k, np.arange(len(points))]

    def curvature(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        # A min of functions curves down no more than its worst part.
        return np.stack([p.curvature(points) for p in self.parts]).max(axis=0)
