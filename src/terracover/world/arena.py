"""The rectangular arena that bounds every terrain and every robot."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from numbers import Real

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray

from terracover.errors import ArgumentError

__all__ = ["ROBOTARIUM", "Arena", "as_points"]


def as_points(points: ArrayLike, what: str = "points") -> NDArray[np.float64]:
    """Return ``points`` as a finite float ``(m, 2)`` array; one ``(2,)`` point becomes ``(1, 2)``.

    Raises
    ------
    ArgumentError
        If ``points`` is not numeric, its shape is not ``(m, 2)`` or ``(2,)``, or a value is not
        finite (the message names ``what``).

    Examples
    --------
    >>> as_points([0.5, 1.0]).shape
    (1, 2)
    """
    try:
        arr = np.asarray(points, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ArgumentError(f"{what} must be an (n, 2) array of numbers: {exc}") from None
    if arr.ndim == 1 and arr.shape == (2,):
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ArgumentError(f"{what} must have shape (n, 2), one row per point; got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(arr), axis=1))[0])
        raise ArgumentError(f"{what}[{bad}] is not finite: {arr[bad].tolist()}")
    return arr


@dataclass(frozen=True)
class Arena:
    """An axis-aligned rectangle ``[xmin, xmax] x [ymin, ymax]`` in metres.

    The default is the Robotarium's testbed, ``[-1.6, 1.6] x [-1, 1]`` (paper, Section V).

    Raises
    ------
    ArgumentError
        A bound that is not a finite number, or ``xmax <= xmin`` or ``ymax <= ymin``.

    Examples
    --------
    >>> arena = Arena()
    >>> arena.width, arena.height, arena.area
    (3.2, 2.0, 6.4)
    >>> arena.contains([[0.0, 0.0], [2.0, 0.0]]).tolist()
    [True, False]
    """

    xmin: float = -1.6
    xmax: float = 1.6
    ymin: float = -1.0
    ymax: float = 1.0

    def __post_init__(self) -> None:
        for name in ("xmin", "xmax", "ymin", "ymax"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ArgumentError(f"arena.{name} must be a number, got {value!r}")
            if not math.isfinite(value):
                raise ArgumentError(f"arena.{name} must be finite, got {value!r}")
            object.__setattr__(self, name, float(value))
        if not (self.xmax > self.xmin and self.ymax > self.ymin):
            raise ArgumentError(
                "arena must have xmax > xmin and ymax > ymin, got "
                f"[{self.xmin}, {self.xmax}] x [{self.ymin}, {self.ymax}]"
            )

    @property
    def width(self) -> float:
        return self.xmax - self.xmin

    @property
    def height(self) -> float:
        return self.ymax - self.ymin

    @property
    def area(self) -> float:
        return self.width * self.height

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(xmin, ymin, xmax, ymax)``, shapely's order."""
        return (self.xmin, self.ymin, self.xmax, self.ymax)

    @cached_property
    def polygon(self) -> shapely.Polygon:
        """The arena as a shapely polygon (counter-clockwise)."""
        return shapely.box(self.xmin, self.ymin, self.xmax, self.ymax)

    def contains(self, points: ArrayLike, tol: float = 0.0) -> NDArray[np.bool_]:
        """Whether each point of an ``(m, 2)`` array lies in the closed arena, up to ``tol``."""
        p = as_points(points)
        if isinstance(tol, bool) or not isinstance(tol, Real) or not 0 <= tol < math.inf:
            raise ArgumentError(f"tol must be a finite number >= 0, got {tol!r}")
        return (
            (p[:, 0] >= self.xmin - tol)
            & (p[:, 0] <= self.xmax + tol)
            & (p[:, 1] >= self.ymin - tol)
            & (p[:, 1] <= self.ymax + tol)
        )


ROBOTARIUM = Arena()
