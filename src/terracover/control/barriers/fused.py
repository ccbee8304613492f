"""Every robot's barrier rows at once: the quadratic barriers as one matrix product per step.

The safety filter needs, at every sample, each robot's barrier values ``h``, gradients and
step-size-aware offsets (:meth:`terracover.control.barriers.base.Barrier.rows`). Calling each
barrier of each group of robots costs a dozen numpy calls per barrier; at 100 robots that was
most of the filter. Most barriers are quadratic polynomials -- the arena walls, and terrain
inequalities of degree <= 2 such as both of the paper's experiments --

    h(p) = c0 + c1 x + c2 y + c3 x^2 + c4 x y + c5 y^2,

whose values and gradients are linear in the monomials ``m(p) = (1, x, y, x^2, x y, y^2)``:
``dh/dx = c1 + 2 c3 x + c4 y`` and ``dh/dy = c2 + c4 x + 2 c5 y``. So one ``(6, 3K)`` matrix
per group of robots (one accessible domain) maps ``m(p)`` to the group's ``K`` values and ``2K``
gradient components, and one product of the monomials, each robot's placed in its group's
block of ``6G`` columns, with the stacked ``(6G, 3K)`` matrices gives every row of every robot.
The offset ``max(-alpha(h), -h / dt + dt M v^2 / 2)`` is then a few operations on ``(n, K)``
arrays, with the constant ``dt M v^2 / 2`` of each slot computed once.

Barriers that are not quadratic (synthesised from geometry, ``combine: min``, terrain of higher
degree) keep their own :meth:`~terracover.control.barriers.base.Barrier.rows`, written into
their slots. The slot layout is the filter's: slot ``j`` of a robot is barrier ``j`` of its
group, unused slots are masked.

The coefficients are read off the barrier at the origin (value, gradient and the constant
Hessian) and checked against its own evaluation at sample points of the arena; a barrier that
disagrees by more than ``1e-9`` relative is treated as not quadratic. The values differ from the
expression tree's by rounding only (a different order of the same sums: measured, at most
``4.4e-16`` for experiment 2's inequalities on a 401 x 251 grid of its arena); walls are exact.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from terracover.control.alpha import Alpha
from terracover.control.barriers.base import Barrier
from terracover.control.barriers.terrain import TerrainBarrier
from terracover.control.barriers.walls import WallBarrier

__all__ = ["FusedRows", "quadratic_coefficients"]

FloatArray = NDArray[np.float64]
_A = TypeVar("_A", bound=np.ndarray[Any, Any])

#: Relative disagreement (to 1 + |h|) above which read-off coefficients are not trusted.
_AGREEMENT = 1e-9
#: Teams of up to this many robots and groups have their monomials spread over per-group
#: columns, one product for all; larger ones take one product per group (the spread product
#: grows with the groups, and at 10,000 robots cost 0.5 ms single-threaded against 0.1 ms).
_MAX_BLOCKS = 16
_SPREAD_ROBOTS = 1024
#: Rows per product: OpenBLAS threads products above about 10^6 multiply-adds, which on a
#: loaded 2-core machine took 16 ms instead of 0.1 ms for 20,000 x 6 by 6 x 18 (measured).
_ROWS = 4096


def quadratic_coefficients(barrier: Barrier, probe: FloatArray | None = None) -> FloatArray | None:
    """``(c0, c1, c2, c3, c4, c5)`` of a quadratic barrier, or ``None`` if it is not one.

    ``h = c0 + c1 x + c2 y + c3 x^2 + c4 x y + c5 y^2``. Walls give theirs exactly; terrain
    barriers of polynomial degree <= 2 are read off at the origin and checked at ``probe``
    points (``(m, 2)``; a few points of the unit square if omitted).

    Examples
    --------
    >>> from terracover.expr import parse_inequality
    >>> from terracover.world.species import Constraint
    >>> b = TerrainBarrier(Constraint(parse_inequality("2*x**2 - y**2 - 1 >= 0")))
    >>> quadratic_coefficients(b).tolist()
    [-1.0, 0.0, 0.0, 2.0, 0.0, -1.0]
    >>> quadratic_coefficients(WallBarrier(0, -1.0, 1.6, "wall x <= 1.6")).tolist()
    [1.6, -1.0, 0.0, 0.0, 0.0, 0.0]
    """
    if isinstance(barrier, WallBarrier):
        c = np.zeros(6)
        c[0] = -barrier.sign * barrier.bound
        c[1 + barrier.axis] = barrier.sign
        return c
    if not isinstance(barrier, TerrainBarrier) or not barrier.exact_curvature:
        return None
    zero = np.zeros((1, 2))
    with np.errstate(all="ignore"):
        h0 = barrier.value(zero)[0]
        g0 = barrier.gradient(zero)[0]
        hess = barrier.constraint.hessian(zero)[0]
        # + 0.0: no negative zeros (-2 y at the origin) in the coefficients.
        c = np.array([h0, g0[0], g0[1], 0.5 * hess[0, 0], hess[0, 1], 0.5 * hess[1, 1]]) + 0.0
        if not np.isfinite(c).all():
            return None
        pts = probe if probe is not None else np.array([[0.3, -0.7], [-0.9, 0.4], [1.1, 1.3]])
        want = barrier.value(pts)
        got = _monomials(pts) @ c
    if not np.all(np.abs(got - want) <= _AGREEMENT * (1.0 + np.abs(want))):
        return None
    return c


def _monomials(points: FloatArray) -> FloatArray:
    """``(1, x, y, x^2, x y, y^2)`` of each point, ``(m, 6)``."""
    m = np.empty((len(points), 6))
    m[:, 0] = 1.0
    m[:, 1:3] = points
    np.multiply(points, points[:, :1], out=m[:, 3:5])
    np.multiply(points[:, 1], points[:, 1], out=m[:, 5])
    return m


class FusedRows:
    """The barrier rows of a whole team, evaluated in a fixed number of numpy calls.

    Parameters
    ----------
    groups : sequence of (indices, barriers)
        The robots of each accessible domain and their barriers, slot ``j`` barrier ``j``.
    n : int
        The number of robots.
    width : int
        Slots per robot (the most barriers of any group).
    alpha : Alpha
    dt : float
        The sampling step (s).
    speed_limit : float
        The speed limit (m/s; ``inf``: none), the ``v`` of the discrete-time term.
    probe : (m, 2) array
        Points at which read-off coefficients are checked (the arena's).

    Attributes
    ----------
    mask : (n, width) bool array, read-only
        The slots in use.
    speed_limit : (n,) array, read-only
    """

    def __init__(
        self,
        groups: Sequence[tuple[NDArray[np.intp], Sequence[Barrier]]],
        n: int,
        width: int,
        alpha: Alpha,
        dt: float,
        speed_limit: float,
        probe: FloatArray,
    ) -> None:
        self.n, self.width, self.alpha, self.dt = n, width, alpha, float(dt)
        k = width
        v = float(speed_limit) if np.isfinite(speed_limit) else 0.0
        mask = np.zeros((n, k), dtype=bool)
        curve = np.zeros((n, k))  # dt M v^2 / 2 of each slot, as Barrier.rows has it
        self._blocks = np.zeros((len(groups), 6, 3 * k))
        self._group = np.zeros(n, dtype=np.intp)
        #: Slots whose barrier is not quadratic: (robots, slot, barrier), evaluated on their own.
        self.general: list[tuple[NDArray[np.intp], int, Barrier]] = []
        for g, (idx, barriers) in enumerate(groups):
            self._group[idx] = g
            for j, barrier in enumerate(barriers):
                mask[idx, j] = True
                c = quadratic_coefficients(barrier, probe)
                if c is None:
                    self.general.append((idx, j, barrier))
                    continue
                w = self._blocks[g]
                w[:, j] = c
                w[:3, k + 2 * j] = (c[1], 2.0 * c[3], c[4])
                w[:3, k + 2 * j + 1] = (c[2], c[4], 2.0 * c[5])
                bend = barrier.curvature(np.zeros((1, 2)))[0]
                curve[idx, j] = 0.5 * self.dt * bend * (v * v)
        self.mask = _frozen(mask)
        #: The slots some robot uses, each with its robots (None: all of them).
        self._columns = [
            (j, None if mask[:, j].all() else mask[:, j].copy())
            for j in range(k)
            if mask[:, j].any()
        ]
        self._curve = curve
        self.speed_limit = _frozen(np.full(n, float(speed_limit)))
        self._v = np.full(n, v)
        g_count = len(groups)
        self._spread = 1 < g_count <= _MAX_BLOCKS and n <= _SPREAD_ROBOTS
        if self._spread:
            self._onehot = np.zeros((n, g_count, 1))
            self._onehot[np.arange(n), self._group, 0] = 1.0
            self._stacked = self._blocks.reshape(g_count * 6, 3 * k)
        self._groups = [(idx, g) for g, (idx, _) in enumerate(groups)]

    def _products(self, points: FloatArray) -> FloatArray:
        """The quadratic slots' values and gradients, ``(n, 3K)``: ``h_j``, then the gradients."""
        mono = _monomials(points)
        if self._spread:
            spread = (mono[:, None, :] * self._onehot).reshape(self.n, self._stacked.shape[0])
            out: FloatArray = spread @ self._stacked
            return out
        out = np.empty((self.n, 3 * self.width))
        if len(self._groups) == 1:
            w = self._blocks[0]
            for start in range(0, self.n, _ROWS):
                np.matmul(mono[start : start + _ROWS], w, out=out[start : start + _ROWS])
            return out
        for idx, g in self._groups:
            for start in range(0, len(idx), _ROWS):
                rows = idx[start : start + _ROWS]
                out[rows] = mono[rows] @ self._blocks[g]
        return out

    def values(self, points: FloatArray) -> FloatArray:
        """Every slot's barrier value, ``(n, K)`` (unused slots 0)."""
        h = self._products(points)[:, : self.width]
        for idx, j, barrier in self.general:
            h[idx, j] = barrier.value(points[idx])
        return h

    def smallest(self, points: FloatArray) -> FloatArray:
        """Each robot's smallest barrier value, ``(n,)`` (``inf``: no barrier)."""
        return self._smallest(self.values(points))

    def _smallest(self, h: FloatArray) -> FloatArray:
        # Column by column: numpy's min over a short last axis is 15x slower at 10,000 x 6.
        out = np.full(self.n, np.inf)
        for j, used in self._columns:
            np.minimum(out, h[:, j] if used is None else np.where(used, h[:, j], np.inf), out=out)
        return out

    def rows(self, points: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(h, A, b)``: each robot's smallest barrier value ``(n,)`` and its QP rows.

        ``A`` ``(n, K, 2)`` and ``b`` ``(n, K)`` give the rows ``A[i, j] . u >= b[i, j]`` of the
        slots in :attr:`mask`; unused slots have ``A = 0`` and ``b = 0``.
        """
        k = self.width
        out = self._products(points)
        h = out[:, :k]
        A = out[:, k:].reshape(self.n, k, 2)
        general = [
            (idx, j, barrier.rows(points[idx], self.alpha, self.dt, self._v[idx]))
            for idx, j, barrier in self.general
        ]
        for idx, j, (h_j, a_j, _) in general:
            h[idx, j] = h_j
            A[idx, j] = a_j
        b = np.maximum(-self.alpha(h), -h / self.dt + self._curve)
        for idx, j, (_, _, b_j) in general:
            b[idx, j] = b_j
        return self._smallest(h), A, b


def _frozen(arr: _A) -> _A:
    arr.setflags(write=False)
    return arr
