"""The decoupled QPs of the safety filter, all robots at once: exact, by enumeration.

See :mod:`terracover.control.qp` for the method and its tolerances.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from terracover.control.qp._checks import (
    _CHUNK_ELEMENTS,
    _PARALLEL_DET,
    BoolArray,
    FloatArray,
    IntArray,
    _bool_array,
    _check_finite,
    _check_positive,
    _check_shape,
    _float_array,
    _format_indices,
    _readonly,
    _row_all,
    _row_any,
    _row_min,
)
from terracover.errors import ArgumentError, SafetyFilterError

__all__ = ["BatchQP", "BatchSolution", "build_batch_qp", "solve_batch", "solve_batch_or_raise"]

_FIELDS = ("target", "A", "b", "mask", "speed_limit")


@lru_cache(maxsize=64)
def _pairs(k: int) -> tuple[IntArray, IntArray]:
    """``np.triu_indices(k, 1)``, read-only, once per ``k``."""
    i, j = np.triu_indices(k, 1)
    return _readonly(i), _readonly(j)


# ---------------------------------------------------------------------------------------------
# Batched 2-D problems
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class BatchQP:
    """``n`` independent 2-D safety-filter QPs with ``K`` half-plane rows and a disc each.

    Problem ``i`` is ``min |u - target[i]|^2`` subject to ``A[i, k] . u >= b[i, k]`` for every
    ``k`` with ``mask[i, k]`` and ``|u| <= speed_limit[i]``. Construct it with
    :func:`build_batch_qp`, which supplies the defaults; the constructor itself validates and
    stores read-only float copies (``eq=False``: arrays have no single truth value).

    Parameters
    ----------
    target : ndarray, shape (n, 2)
        Nominal velocities ``u_hat``.
    A : ndarray, shape (n, K, 2)
        Constraint normals ``a_ik``.
    b : ndarray, shape (n, K)
        Constraint offsets ``b_ik``.
    mask : ndarray of bool, shape (n, K)
        ``True`` where the row is present.
    speed_limit : ndarray, shape (n,)
        Positive disc radii ``v_max_i``; ``np.inf`` for no limit.

    Raises
    ------
    ArgumentError
        On a wrong shape, a non-finite entry (``speed_limit`` may be ``inf``), or a
        non-positive speed limit.

    Examples
    --------
    >>> qp = build_batch_qp(np.zeros((3, 2)), np.zeros((3, 4, 2)), np.zeros((3, 4)))
    >>> qp.n, qp.K
    (3, 4)
    >>> qp.subset([2]).n
    1
    """

    target: FloatArray
    A: FloatArray
    b: FloatArray
    mask: BoolArray
    speed_limit: FloatArray

    def __post_init__(self) -> None:
        target = _float_array(self.target, "target")
        A = _float_array(self.A, "A")
        b = _float_array(self.b, "b")
        speed_limit = _float_array(self.speed_limit, "speed_limit")
        mask = _bool_array(self.mask, "mask")
        _check_shape(target, "target", ("n", 2))
        n = target.shape[0]
        _check_shape(A, "A", (n, "K", 2))
        K = A.shape[1]
        _check_shape(b, "b", (n, K))
        _check_shape(mask, "mask", (n, K))
        _check_shape(speed_limit, "speed_limit", (n,))
        if mask.dtype != np.bool_:
            raise ArgumentError(f"mask must be a boolean array; got dtype {mask.dtype}")
        _check_finite(target, "target")
        _check_finite(A, "A")
        _check_finite(b, "b")
        if np.any(np.isnan(speed_limit)) or np.any(speed_limit <= 0.0):
            bad = int(np.flatnonzero(~(speed_limit > 0.0))[0])
            raise ArgumentError(
                f"speed_limit must be > 0 (np.inf for none); speed_limit[{bad}] = "
                f"{speed_limit[bad]}"
            )
        self._freeze(target, A, b, mask, speed_limit)

    def _freeze(self, *arrays: NDArray[Any]) -> None:
        """Store the five arrays, in field order, read-only."""
        for name, arr in zip(_FIELDS, arrays, strict=True):
            object.__setattr__(self, name, _readonly(arr))

    @classmethod
    def _trusted(
        cls,
        target: FloatArray,
        A: FloatArray,
        b: FloatArray,
        mask: BoolArray,
        speed_limit: FloatArray,
    ) -> BatchQP:
        """A batch of arrays the caller built: float64 (bool ``mask``) of consistent shapes,
        owned by the batch from now on (frozen in place, not copied), ``speed_limit`` > 0.

        Only finiteness is checked (one sum per array; the located check runs only if a sum is
        not finite). The safety filter builds a batch every step: this skips the copies and
        shape checks of the public constructor.
        """
        if not np.isfinite(target.sum() + A.sum() + b.sum()):
            _check_finite(target, "target")
            _check_finite(A, "A")
            _check_finite(b, "b")
        qp = object.__new__(cls)
        qp._freeze(target, A, b, mask, speed_limit)
        return qp

    @property
    def n(self) -> int:
        """Number of problems (robots)."""
        return int(self.target.shape[0])

    @property
    def K(self) -> int:
        """Number of constraint rows per problem (present or not)."""
        return int(self.A.shape[1])

    def subset(self, index: ArrayLike | slice) -> BatchQP:
        """Return the problems selected by ``index`` (integers, a boolean mask or a slice).

        A single integer still gives a batch of one, so that the result is always a
        :class:`BatchQP`.

        Examples
        --------
        >>> qp = build_batch_qp([[1.0, 0.0], [0.0, 1.0]], np.zeros((2, 0, 2)), np.zeros((2, 0)))
        >>> qp.subset(1).target.tolist()
        [[0.0, 1.0]]
        """
        try:
            rows = np.atleast_1d(np.arange(self.n)[index])  # type: ignore[index]
        except (IndexError, TypeError, ValueError) as exc:
            raise ArgumentError(f"index does not select problems of {self.n}: {exc}") from None
        return BatchQP(
            target=self.target[rows],
            A=self.A[rows],
            b=self.b[rows],
            mask=self.mask[rows],
            speed_limit=self.speed_limit[rows],
        )


@dataclass(frozen=True, eq=False)
class BatchSolution:
    """Solutions of a :class:`BatchQP`, one row per robot (all arrays read-only).

    Attributes
    ----------
    u : ndarray, shape (n, 2)
        The filtered velocities; rows of infeasible problems are NaN, never a silent zero.
    feasible : ndarray of bool, shape (n,)
        Whether problem ``i`` has a solution (within the solver tolerance).
    active : ndarray of bool, shape (n, K)
        Present rows that hold with equality at ``u`` (within the tolerance).
    speed_active : ndarray of bool, shape (n,)
        Whether ``|u| = speed_limit`` (within the tolerance).

    Examples
    --------
    >>> qp = build_batch_qp([[0.0, 0.0], [0.0, 0.0]], [[[1.0, 0.0]], [[0.0, 0.0]]], [[0.5], [1.0]])
    >>> sol = solve_batch(qp)
    >>> sol.feasible.tolist(), sol.infeasible_indices.tolist(), sol.all_feasible
    ([True, False], [1], False)
    >>> sol.u.tolist()
    [[0.5, 0.0], [nan, nan]]
    """

    u: FloatArray
    feasible: BoolArray
    active: BoolArray
    speed_active: BoolArray

    def __post_init__(self) -> None:
        for name in ("u", "feasible", "active", "speed_active"):
            _readonly(getattr(self, name))

    @property
    def n(self) -> int:
        """Number of problems (robots)."""
        return int(self.u.shape[0])

    @property
    def all_feasible(self) -> bool:
        """Whether every problem was feasible."""
        return bool(np.all(self.feasible))

    @property
    def infeasible_indices(self) -> IntArray:
        """Indices of the infeasible problems, ascending."""
        return np.flatnonzero(~self.feasible)


def build_batch_qp(
    target: ArrayLike,
    A: ArrayLike,
    b: ArrayLike,
    mask: ArrayLike | None = None,
    speed_limit: ArrayLike = np.inf,
) -> BatchQP:
    """Build and validate a :class:`BatchQP`, filling in defaults.

    Parameters
    ----------
    target : array_like, shape (n, 2)
        Nominal velocities ``u_hat``.
    A : array_like, shape (n, K, 2)
        Constraint normals; ``K`` may be 0.
    b : array_like, shape (n, K)
        Constraint offsets.
    mask : array_like of bool, shape (n, K), optional
        ``True`` where a row is present; all rows by default.
    speed_limit : float or array_like, shape (n,), default inf
        Disc radius per robot; a scalar applies to all.

    Returns
    -------
    BatchQP

    Raises
    ------
    ArgumentError
        Naming the argument and the expected and actual shapes, a non-finite entry, or a
        non-positive speed limit.

    Examples
    --------
    >>> qp = build_batch_qp([[0.1, 0.2]], [[[1.0, 0.0], [0.0, 1.0]]], [[0.0, 0.0]], speed_limit=0.2)
    >>> qp.mask.tolist(), qp.speed_limit.tolist()
    ([[True, True]], [0.2])
    >>> build_batch_qp([[0.1, 0.2]], [[1.0, 0.0]], [[0.0]])
    Traceback (most recent call last):
        ...
    terracover.errors.ArgumentError: A must have shape (1, K, 2); got (1, 2)
    """
    target_arr = _float_array(target, "target")
    _check_shape(target_arr, "target", ("n", 2))
    n = target_arr.shape[0]
    A_arr = _float_array(A, "A")
    _check_shape(A_arr, "A", (n, "K", 2))
    K = A_arr.shape[1]
    if mask is None:
        mask_arr = np.ones((n, K), dtype=np.bool_)
    else:
        mask_arr = _bool_array(mask, "mask")
        _check_shape(mask_arr, "mask", (n, K))
    limit = _float_array(speed_limit, "speed_limit")
    if limit.ndim == 0:
        limit = np.full(n, float(limit))
    return BatchQP(
        target=target_arr, A=A_arr, b=_float_array(b, "b"), mask=mask_arr, speed_limit=limit
    )


def _solve_enumerated(
    t: FloatArray,
    ax: FloatArray,
    ay: FloatArray,
    beta: FloatArray,
    r: FloatArray,
    s: FloatArray,
    tol: float,
) -> tuple[FloatArray, BoolArray]:
    """Candidate enumeration for ``m`` robots with unit-normal rows (see the module docstring).

    Unused rows come in as ``ax = ay = beta = 0``: always satisfied, and the candidates they
    produce (``t`` again, or the origin) are ordinary points, hence harmless.
    Returns ``u`` (NaN where no candidate is feasible) and the feasibility flags.
    """
    m, K = beta.shape
    tx, ty = t[:, :1], t[:, 1:]
    xs: list[FloatArray] = [tx]
    ys: list[FloatArray] = [ty]
    if K:
        # Projections onto each line.
        d = beta - (ax * tx + ay * ty)
        xs.append(tx + d * ax)
        ys.append(ty + d * ay)
        # Intersections of each pair of lines (Cramer's rule); parallel pairs become NaN,
        # which fails every feasibility comparison without raising a warning.
        i, j = _pairs(K)
        if i.size:
            a1x, a1y, b1 = ax[:, i], ay[:, i], beta[:, i]
            a2x, a2y, b2 = ax[:, j], ay[:, j], beta[:, j]
            det = a1x * a2y - a1y * a2x
            ok = np.abs(det) > _PARALLEL_DET
            inv = np.divide(1.0, det, out=np.full_like(det, np.nan), where=ok)
            xs.append((b1 * a2y - b2 * a1y) * inv)
            ys.append((a1x * b2 - a2x * b1) * inv)
    finite_r = np.isfinite(r)
    if np.any(finite_r):
        rf = np.where(finite_r, r, np.nan)[:, None]  # NaN radius: candidates fail quietly
        # u_hat scaled onto the circle (u_hat = 0 is inside every disc, so never needed).
        tn = np.hypot(tx, ty)
        # Divide by |u_hat| first: r / |u_hat| could overflow for a subnormal u_hat.
        pos = tn > 0.0
        xs.append(np.divide(tx, tn, out=np.full_like(tn, np.nan), where=pos) * rf)
        ys.append(np.divide(ty, tn, out=np.full_like(tn, np.nan), where=pos) * rf)
        if K:
            # Line-circle intersections: foot point beta * a plus/minus the half chord along
            # the line. Tangency lost to rounding is clamped to one point; lines that miss the
            # circle by more than the tolerance give NaN.
            h2 = rf * rf - beta * beta
            rim = tol * s[:, None]
            meets = h2 >= -(rim * (2.0 * rf + rim))
            h = np.sqrt(np.where(meets, np.maximum(h2, 0.0), np.nan))
            px, py = beta * ax, beta * ay
            xs.extend((px - h * ay, px + h * ay))
            ys.extend((py + h * ax, py - h * ax))
    cx = np.concatenate(xs, axis=1)
    cy = np.concatenate(ys, axis=1)
    norm2 = cx * cx + cy * cy
    ctol = tol * np.maximum(s[:, None], np.sqrt(norm2))
    feas = norm2 <= (r[:, None] + ctol) ** 2  # NaN candidates compare False, silently
    # Worst row slack, accumulated one row at a time (a loop over K <= ~10 rows, not robots):
    # numpy reduces a short trailing axis slowly, and this keeps temporaries at (m, M).
    worst = np.full_like(cx, np.inf)
    slack = np.empty_like(cx)
    term = np.empty_like(cx)
    for k in range(K):
        np.multiply(cx, ax[:, k : k + 1], out=slack)
        np.multiply(cy, ay[:, k : k + 1], out=term)
        slack += term
        slack -= beta[:, k : k + 1]
        np.minimum(worst, slack, out=worst)
    feas &= worst >= -ctol
    obj = np.where(feas, (cx - tx) ** 2 + (cy - ty) ** 2, np.inf)
    best = np.argmin(obj, axis=1)
    rows = np.arange(m)
    found = np.isfinite(obj[rows, best])
    u = np.stack([cx[rows, best], cy[rows, best]], axis=1)
    u[~found] = np.nan
    return u, found


class _Unit(NamedTuple):
    """A batch with unit-normal rows, as the shortcuts and the enumeration see it."""

    t: FloatArray
    tnorm: FloatArray
    ax: FloatArray
    ay: FloatArray
    beta: FloatArray
    use: BoolArray
    r: FloatArray
    s: FloatArray
    tol: float


def _on_the_circle(todo: IntArray, q: _Unit, u: FloatArray, feasible: BoolArray) -> IntArray:
    """Solve the robots of ``todo`` that only the speed limit holds back; return the others.

    When ``u_hat`` lies outside the disc, ``c = u_hat r / |u_hat|`` minimises the distance over
    the disc, so it is the optimum if it meets every row. It is also what the enumeration
    returns, bit for bit, when every used row clears ``c`` by more than ``2 w`` with
    ``w = sqrt(2 e (r + e)) + e``, ``e = 2 tol s``: a candidate the enumeration could prefer
    (its objective no larger, itself within the tolerance ``tol s`` of the disc, and computed
    to within rounding) lies within ``w`` of ``c`` -- the lens between the disc grown by ``e``
    and the ball around ``u_hat`` through ``c`` has that radius -- and every other candidate
    lies on a row's line, which passes farther than ``w`` from ``c``. ``c`` is computed as the
    enumeration computes it. Most robots a coverage controller sends to the filter are such:
    far from their centroid, away from any edge.
    """
    t, ax, ay, beta, use = q.t, q.ax, q.ay, q.beta, q.use
    rt, st, tn = q.r[todo], q.s[todo], q.tnorm[todo]
    e = 2.0 * q.tol * st
    outside = tn > rt + e  # False for an infinite radius
    scale = np.where(outside, rt, 0.0)  # no inf * 0
    cx = np.divide(t[todo, 0], tn, out=np.zeros_like(tn), where=outside) * scale
    cy = np.divide(t[todo, 1], tn, out=np.zeros_like(tn), where=outside) * scale
    slack = ax[todo] * cx[:, None] + ay[todo] * cy[:, None] - beta[todo]
    worst = _row_min(np.where(use[todo], slack, np.inf))
    done = outside & (worst > 2.0 * (np.sqrt(2.0 * e * (rt + e)) + e))
    rows = todo[done]
    u[rows, 0] = cx[done]
    u[rows, 1] = cy[done]
    feasible[rows] = True
    return todo[~done]


def _on_one_line(todo: IntArray, q: _Unit, u: FloatArray, feasible: BoolArray) -> IntArray:
    """Solve the robots of ``todo`` held back by one row alone; return the others.

    ``c``, the projection of ``u_hat`` onto the line of its most violated row ``j``, is the
    closest point of that half-plane, so it is the optimum if it meets everything else. It is
    also the enumeration's answer, bit for bit, when ``u_hat`` violates row ``j`` by more than
    ``e = 2 tol s`` (so ``u_hat`` itself is no candidate) and ``c`` lies farther than ``2 w``
    from every other row's line, from the speed circle and from the origin, with ``w = sqrt(2 e
    (R + e)) + e`` and ``R`` the distance of ``u_hat`` from the line: a candidate the enumeration
    could prefer lies in the cap of the ball around ``u_hat`` through ``c`` beyond the line moved
    by ``e``, within ``w`` of ``c``; every candidate but ``c`` lies on another row's line, on
    the circle, or is the origin (from unused rows). ``c`` is computed as the enumeration
    computes it. These are the robots a coverage controller pushes against a terrain edge.
    """
    m = len(todo)
    tx, ty = q.t[todo, 0], q.t[todo, 1]
    axt, ayt, bt, used = q.ax[todo], q.ay[todo], q.beta[todo], q.use[todo]
    gap = bt - (axt * tx[:, None] + ayt * ty[:, None])  # > 0: violated, as in the enumeration
    j = np.argmax(np.where(used, gap, -np.inf), axis=1)
    rows = np.arange(m)
    d = gap[rows, j]
    cx = tx + d * axt[rows, j]
    cy = ty + d * ayt[rows, j]
    e = 2.0 * q.tol * q.s[todo]
    w2 = 2.0 * (np.sqrt(2.0 * e * (np.abs(d) + e)) + e)
    slack = axt * cx[:, None] + ayt * cy[:, None] - bt
    slack[rows, j] = np.inf
    worst = _row_min(np.where(used, slack, np.inf))
    cn = np.hypot(cx, cy)
    done = (d > e) & (worst > w2) & (cn > w2) & (cn < q.r[todo] - w2)
    solved = todo[done]
    u[solved, 0] = cx[done]
    u[solved, 1] = cy[done]
    feasible[solved] = True
    return todo[~done]


def solve_batch(qp: BatchQP, *, tol: float = 1e-10) -> BatchSolution:
    """Solve every problem of ``qp`` exactly by closed-form active-set enumeration.

    Parameters
    ----------
    qp : BatchQP
        The problems.
    tol : float, default 1e-10
        Relative feasibility tolerance (see the module docstring): rows may be violated by up to
        ``tol * max(1, |u_hat_i|, v_max_i, |u_i|)`` in the units of ``u``, and rows this close
        count as active. Keep it above ~1e-13 (the parallel-lines threshold).

    Returns
    -------
    BatchSolution
        Infeasible problems get NaN rows in ``u`` and ``feasible = False``; nothing is raised
        (see :func:`solve_batch_or_raise`).

    Raises
    ------
    ArgumentError
        If ``qp`` is not a :class:`BatchQP` or ``tol`` is not a positive finite number.

    Examples
    --------
    The corner of the quadrant ``x >= 1, y >= 1`` is the closest point to the origin:

    >>> qp = build_batch_qp([[0.0, 0.0]], [[[1.0, 0.0], [0.0, 1.0]]], [[1.0, 1.0]])
    >>> sol = solve_batch(qp)
    >>> sol.u.tolist(), sol.active.tolist()
    ([[1.0, 1.0]], [[True, True]])
    """
    tol = _check_positive(tol, "tol")
    if not isinstance(qp, BatchQP):
        raise ArgumentError(f"qp must be a BatchQP (see build_batch_qp), got {type(qp).__name__}")
    return _solve(qp, tol)


def _solve(qp: BatchQP, tol: float) -> BatchSolution:
    """:func:`solve_batch` without its argument checks (the filter's per-step call)."""
    K = qp.K
    t, r, A, b, mask = qp.target, qp.speed_limit, qp.A, qp.b, qp.mask
    tnorm = np.hypot(t[:, 0], t[:, 1])
    finite_r = np.isfinite(r)
    s = np.maximum(np.maximum(1.0, tnorm), np.where(finite_r, r, 0.0))
    slack_tol = tol * s

    norm = np.hypot(A[..., 0], A[..., 1])
    # A line farther than s / tol from the origin is "at infinity" (covers a = 0 exactly).
    degenerate = mask & (norm * s[:, None] <= tol * np.abs(b))
    blocked: BoolArray | None = None  # None: no robot is (the usual case, in fewer calls)
    use = mask
    if degenerate.any():
        blocked = _row_any(degenerate & (b > 0.0))
        use = mask & ~degenerate  # implies norm > 0
    inv_norm = np.divide(1.0, norm, out=np.zeros_like(norm), where=use)
    ax = A[..., 0] * inv_norm
    ay = A[..., 1] * inv_norm
    beta = b * inv_norm

    # Fast path: u_hat is admissible.
    ok0 = tnorm <= r + slack_tol
    if blocked is not None:
        ok0 &= ~blocked
    slack0 = ax * t[:, :1] + ay * t[:, 1:] - beta
    if K:
        ok0 &= _row_all(slack0 >= -slack_tol[:, None])
    everyone = bool(ok0.all())
    u = t.copy() if everyone else np.where(ok0[:, None], t, np.nan)
    feasible = ok0.copy()

    todo = np.flatnonzero(~ok0 if blocked is None else ~ok0 & ~blocked)
    unit = _Unit(t, tnorm, ax, ay, beta, use, r, s, tol)
    if todo.size:
        todo = _on_the_circle(todo, unit, u, feasible)
    if todo.size and K:
        todo = _on_one_line(todo, unit, u, feasible)
    n_cand = 2 + 3 * K + K * (K - 1) // 2
    chunk = max(1, _CHUNK_ELEMENTS // max(1, n_cand * K))
    for start in range(0, todo.size, chunk):  # chunks of robots, not robots
        idx = todo[start : start + chunk]
        u_c, ok_c = _solve_enumerated(t[idx], ax[idx], ay[idx], beta[idx], r[idx], s[idx], tol)
        u[idx] = u_c
        feasible[idx] = ok_c

    # NaN rows of infeasible robots compare False here, without warnings.
    if everyone:  # u is u_hat: its residuals and norms are known
        resid, unorm = slack0, tnorm
    else:
        resid = ax * u[:, :1] + ay * u[:, 1:] - beta
        unorm = np.hypot(u[:, 0], u[:, 1])
    utol = tol * np.maximum(s, unorm)
    active = use & (np.abs(resid) <= utol[:, None])
    speed_active = finite_r & (unorm >= r - utol)
    if not (everyone or feasible.all()):
        active &= feasible[:, None]
        speed_active &= feasible
    return BatchSolution(u=u, feasible=feasible, active=active, speed_active=speed_active)


def solve_batch_or_raise(qp: BatchQP, *, tol: float = 1e-10) -> BatchSolution:
    """Like :func:`solve_batch`, but raise if any problem is infeasible.

    Raises
    ------
    SafetyFilterError
        Naming the infeasible robots; its ``problem`` is ``qp.subset(indices)``, the offending
        problems in ascending robot order.

    Examples
    --------
    >>> A = [[[1.0, 0.0], [-1.0, 0.0]], [[1.0, 0.0], [-1.0, 0.0]]]
    >>> qp = build_batch_qp([[0.0, 0.0], [0.0, 0.0]], A, [[0.0, -1.0], [1.0, 0.0]])
    >>> try:
    ...     solve_batch_or_raise(qp)
    ... except SafetyFilterError as err:
    ...     print(err, err.problem.n)
    safety-filter QP infeasible for 1 of 2 robots: indices [1] 1
    """
    sol = solve_batch(qp, tol=tol)
    bad = sol.infeasible_indices
    if bad.size:
        raise SafetyFilterError(
            f"safety-filter QP infeasible for {bad.size} of {qp.n} robots: indices "
            f"{_format_indices(bad)}",
            problem=qp.subset(bad),
        )
    return sol
