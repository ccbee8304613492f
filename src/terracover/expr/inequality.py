"""An inequality ``g(x, y) >= 0`` (or ``>``, ``<=``, ``<``) with its gradient and Hessian."""

from __future__ import annotations

from dataclasses import dataclass, field
from numbers import Real

import numpy as np
import numpy.typing as npt

from terracover.errors import ArgumentError
from terracover.expr.tree import (
    Array,
    Expr,
)


def _coordinates(points: npt.ArrayLike) -> tuple[Array, Array]:
    """Split ``(m, 2)`` points (or one ``(2,)`` point) into x and y; ArgumentError otherwise."""
    try:
        array = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ArgumentError(f"points must be a numeric (m, 2) array: {exc}") from None
    if array.shape[-1:] != (2,) or array.ndim not in (1, 2):
        raise ArgumentError(f"points must be an (m, 2) array or one (2,) point, got {array.shape}")
    return array[..., 0], array[..., 1]


@dataclass(frozen=True)
class Inequality:
    """The set ``{p : function(p) >= 0}`` (``> 0`` if ``strict``) of a parsed inequality.

    Methods take points as an ``(m, 2)`` array, one row per point, and then return arrays with
    a leading axis of length ``m``; a single ``(2,)`` point drops that axis.  Other shapes
    raise :class:`~terracover.errors.ArgumentError` (not :class:`ExpressionError`, which is
    only for parsing).

    Examples
    --------
    >>> from terracover.expr import parse_inequality
    >>> ineq = parse_inequality("x + y**2 - 1 >= 0")
    >>> pts = [[0.0, 2.0], [1.0, -1.0]]
    >>> ineq.value(pts).tolist()
    [3.0, 1.0]
    >>> ineq.gradient(pts).tolist()
    [[1.0, 4.0], [1.0, -2.0]]
    >>> ineq.hessian([0.0, 0.0]).tolist()
    [[0.0, 0.0], [0.0, 2.0]]
    >>> ineq.contains([[0.0, 0.0], [1.0, 0.0]]).tolist()
    [False, True]
    """

    text: str
    function: Expr
    strict: bool = False
    _gradient: tuple[Expr, Expr] = field(init=False, repr=False, compare=False)
    _hessian: tuple[Expr, Expr, Expr] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.function, Expr):
            raise ArgumentError(f"function must be an Expr, not {type(self.function).__name__}")
        if not isinstance(self.text, str):
            raise ArgumentError(f"text must be a string, not {type(self.text).__name__}")
        # Differentiate once here; the controller evaluates these at every step.
        gx, gy = self.function.diff("x"), self.function.diff("y")
        object.__setattr__(self, "_gradient", (gx, gy))
        object.__setattr__(self, "_hessian", (gx.diff("x"), gx.diff("y"), gy.diff("y")))

    def value(self, points: npt.ArrayLike) -> Array:
        """``g`` at the points: shape ``(m,)`` (or ``()`` for one point)."""
        x, y = _coordinates(points)
        return self.function.evaluate(x, y)

    def gradient(self, points: npt.ArrayLike) -> Array:
        """``(dg/dx, dg/dy)`` at the points: shape ``(m, 2)`` (or ``(2,)``)."""
        x, y = _coordinates(points)
        return np.stack([d.evaluate(x, y) for d in self._gradient], axis=-1)

    def hessian(self, points: npt.ArrayLike) -> Array:
        """Second derivatives ``[[gxx, gxy], [gxy, gyy]]``: shape ``(m, 2, 2)`` (or ``(2, 2)``)."""
        x, y = _coordinates(points)
        gxx, gxy, gyy = (d.evaluate(x, y) for d in self._hessian)
        rows = [np.stack([gxx, gxy], axis=-1), np.stack([gxy, gyy], axis=-1)]
        return np.stack(rows, axis=-2)

    def contains(self, points: npt.ArrayLike, tol: float = 0.0) -> npt.NDArray[np.bool_]:
        """Whether ``g >= -tol`` at each point (``nan`` counts as outside).

        Strict and non-strict inequalities are treated alike: a terrain boundary has zero
        area, so strictness only matters on the boundary itself, where ``tol`` decides anyway.
        """
        if isinstance(tol, bool) or not isinstance(tol, Real) or not tol >= 0.0:
            raise ArgumentError(f"tol must be a non-negative number, got {tol!r}")
        return self.value(points) >= -tol

    def __str__(self) -> str:
        return f"{self.function} {'>' if self.strict else '>='} 0"
