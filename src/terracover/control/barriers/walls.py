"""Arena walls: ``x - xmin >= 0``, ``xmax - x >= 0``, ``y - ymin >= 0``, ``ymax - y >= 0``.

Walls are barriers for every robot, turtles included (the paper's trivial ``h = 0`` for turtles
would let them drive out of the testbed), and they close regions such as experiment 2's right
ground, whose two inequalities alone extend beyond ``y = 1``.
"""

from __future__ import annotations

import math
from numbers import Integral, Real

import numpy as np
from numpy.typing import NDArray

from terracover.control.barriers.base import Barrier, points_array
from terracover.errors import ArgumentError
from terracover.world.arena import Arena

__all__ = ["WallBarrier", "walls"]


class WallBarrier(Barrier):
    """``h = sign * (p[axis] - bound)``, a half-plane of the arena.

    Examples
    --------
    >>> w = WallBarrier(axis=0, sign=-1.0, bound=1.6, name="wall x <= 1.6")
    >>> w.value(np.array([[1.5, 0.0]])).round(12).tolist()
    [0.1]
    """

    def __init__(self, axis: int, sign: float, bound: float, name: str) -> None:
        if isinstance(axis, bool) or not isinstance(axis, Integral) or axis not in (0, 1):
            raise ArgumentError(f"axis must be 0 (x) or 1 (y), got {axis!r}")
        if isinstance(sign, bool) or not isinstance(sign, Real) or sign not in (1.0, -1.0):
            raise ArgumentError(f"sign must be 1 or -1, got {sign!r}")
        if isinstance(bound, bool) or not isinstance(bound, Real) or not math.isfinite(bound):
            raise ArgumentError(f"bound must be a finite number, got {bound!r}")
        self.axis: int = int(axis)
        self.sign: float = float(sign)
        self.bound: float = float(bound)
        self.name = name
        self._grad: NDArray[np.float64] = np.zeros(2)
        self._grad[self.axis] = self.sign

    def value(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.sign * (points_array(points)[:, self.axis] - self.bound)

    def gradient(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.broadcast_to(self._grad, points_array(points).shape).copy()

    def curvature(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.zeros(len(points_array(points)))


def walls(arena: Arena, margin: float = 0.0) -> list[WallBarrier]:
    """The four walls of ``arena``, moved ``margin`` metres inwards."""
    if not isinstance(arena, Arena):
        raise ArgumentError(f"arena must be an Arena, got {arena!r}")
    if isinstance(margin, bool) or not isinstance(margin, Real) or not 0 <= margin < math.inf:
        raise ArgumentError(f"margin must be a finite number >= 0, got {margin!r}")
    return [
        WallBarrier(0, 1.0, arena.xmin + margin, f"wall x >= {arena.xmin + margin:g}"),
        WallBarrier(0, -1.0, arena.xmax - margin, f"wall x <= {arena.xmax - margin:g}"),
        WallBarrier(1, 1.0, arena.ymin + margin, f"wall y >= {arena.ymin + margin:g}"),
        WallBarrier(1, -1.0, arena.ymax - margin, f"wall y <= {arena.ymax - margin:g}"),
    ]
