"""Quadratic programs of the safety filter: an exact batched 2-D solver and a DAQP wrapper.

The safety filter (paper, eq. 4) asks, for every robot ``i``, for the admissible velocity
closest to the nominal coverage velocity ``u_hat_i``::

    minimise    |u - u_hat_i|^2                        u in R^2
    subject to  a_ik . u >= b_ik     (k = 1..K, masked rows are absent)
                |u| <= v_max_i       (a disc: the Robotarium's 0.2 m/s speed limit)

Without inter-robot barriers the problems decouple, so :func:`solve_batch` solves all of them at
once with numpy and no Python loop over robots.

Method
------
The objective is strictly convex, so the optimum ``u*`` is unique and satisfies the KKT
conditions for some set of active constraints. By Carathéodory's theorem for cones, in the plane
the multipliers can be carried by at most two constraints whose normals are linearly
independent, and ``u*`` solves the KKT system with *those* constraints held as equalities.
That pins ``u*`` to one of five kinds of candidates:

1. ``u_hat`` itself (nothing active);
2. the projection of ``u_hat`` onto one line ``a_k . u = b_k``;
3. the intersection of two non-parallel lines;
4. ``u_hat`` scaled onto the circle ``|u| = v_max``;
5. the (at most two) intersections of one line with that circle.

Every feasible candidate has an objective no smaller than that of ``u*`` and ``u*`` is itself a
candidate, so ``u*`` is the feasible candidate of least objective. With ``K`` rows there are
``2 + 3K + K(K-1)/2`` candidates (35 for ``K = 6``); they are all built at once as an array of
shape ``(n, M)``, tested against every row, and the best feasible one is kept. The answer is
exact up to rounding: no iterations, and no tolerance but the feasibility margin below. A
candidate that exists only by accident (for example from a parallel pair) is harmless as long as
the feasibility test is exact, so the enumeration need not be careful about which candidates are
"meaningful". Robots whose ``u_hat`` is already admissible -- most of them, in coverage control
-- take a fast path.

Tolerances
----------
Rows are normalised to unit normals, so each constraint is tested as a signed distance in the
units of ``u``. A candidate ``c`` is feasible when no row is violated by more than
``tol * max(s_i, |c|)`` and ``|c| <= v_max_i + tol * max(s_i, |c|)``, where
``s_i = max(1, |u_hat_i|, v_max_i)`` is the robot's length scale (``|c|`` enters because the
rounding error of a far-away candidate grows with its size; it matters only without a speed
limit). A problem infeasible by less than that margin is reported feasible. The same margin
decides which constraints are reported active.

Degenerate rows: a row whose line lies farther than ``s_i / tol`` from the origin (in particular
``a_ik = 0``) cannot be met or missed by any velocity of a sensible size. If ``b_ik <= 0`` it is
satisfied everywhere that matters and is ignored; if ``b_ik > 0`` the problem is infeasible (even
without a speed limit, where the exact answer would be a velocity ``1 / tol`` times too large).

Coupled problems
----------------
Pairwise collision barriers couple robots; those QPs are built as a :class:`QP` and solved by
:func:`solve_qp`, a thin wrapper over the dense active-set solver DAQP (MIT licence).

Examples
--------
A robot heading for the wall ``x <= 1`` (written ``-x >= -1``) far too fast: only the speed
limit binds, so ``u_hat`` is scaled onto the disc.

>>> qp = build_batch_qp([[2.0, 0.0]], [[[-1.0, 0.0]]], [[-1.0]], speed_limit=0.2)
>>> sol = solve_batch(qp)
>>> sol.u.tolist(), sol.active.tolist(), sol.speed_active.tolist()
([[0.2, 0.0]], [[False]], [True])
"""

from __future__ import annotations

from dataclasses import dataclass
from numbers import Integral, Real
from typing import Any, Final

import daqp
import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from terracover.errors import ArgumentError, SafetyFilterError

__all__ = [
    "QP",
    "BatchQP",
    "BatchSolution",
    "build_batch_qp",
    "build_qp",
    "solve_batch",
    "solve_batch_or_raise",
    "solve_qp",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.intp]

# Two unit normals with |det| below this are treated as parallel: their intersection is skipped
# (a projection onto either line then satisfies the other to within ~1e-14 * scale anyway).
_PARALLEL_DET: Final = 64.0 * float(np.finfo(np.float64).eps)
# Robots x candidates x rows handled per chunk: keeps the (robots, candidates) temporaries in
# cache and the memory flat for n = 10,000 robots (measured best between 2**15 and 2**17).
_CHUNK_ELEMENTS: Final = 1 << 16
# How many robot indices an error message lists before eliding the rest.
_MAX_LISTED: Final = 20


def _readonly(arr: NDArray[Any]) -> NDArray[Any]:
    arr.setflags(write=False)
    return arr


def _float_array(value: Any, name: str) -> FloatArray:
    try:
        # Always a fresh copy, so that freezing it never touches the caller's array.
        return np.array(value, dtype=np.float64, copy=True)
    except (TypeError, ValueError) as exc:
        raise ArgumentError(f"{name} must be an array of real numbers: {exc}") from None


def _bool_array(value: Any, name: str) -> NDArray[Any]:
    try:
        return np.array(value, copy=True)
    except (TypeError, ValueError) as exc:
        raise ArgumentError(f"{name} must be an array of booleans: {exc}") from None


def _check_positive(value: Any, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, Real) or not 0 < float(value) < np.inf:
        raise ArgumentError(f"{name} must be a positive finite number; got {value!r}")
    return float(value)


def _check_shape(arr: NDArray[Any], name: str, expected: tuple[int | str, ...]) -> None:
    """Raise ArgumentError unless ``arr.shape`` matches ``expected`` (strings name free sizes)."""
    ok = arr.ndim == len(expected) and all(
        isinstance(e, str) or e == s for e, s in zip(expected, arr.shape, strict=True)
    )
    if not ok:
        want = "(" + ", ".join(str(e) for e in expected) + ("," if len(expected) == 1 else "") + ")"
        raise ArgumentError(f"{name} must have shape {want}; got {arr.shape}")


def _check_finite(arr: FloatArray, name: str) -> None:
    if not np.all(np.isfinite(arr)):
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        raise ArgumentError(f"{name}{list(bad)} is not finite: {arr[bad]}")


def _format_indices(index: IntArray) -> str:
    shown = ", ".join(str(int(i)) for i in index[:_MAX_LISTED])
    more = f", ... ({index.size - _MAX_LISTED} more)" if index.size > _MAX_LISTED else ""
    return f"[{shown}{more}]"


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
        for name, arr in (
            ("target", target),
            ("A", A),
            ("b", b),
            ("mask", mask),
            ("speed_limit", speed_limit),
        ):
            object.__setattr__(self, name, _readonly(arr))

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
        i, j = np.triu_indices(K, 1)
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
    _check_positive(tol, "tol")
    if not isinstance(qp, BatchQP):
        raise ArgumentError(f"qp must be a BatchQP (see build_batch_qp), got {type(qp).__name__}")
    n, K = qp.n, qp.K
    t, r = qp.target, qp.speed_limit
    tnorm = np.hypot(t[:, 0], t[:, 1])
    s = np.maximum(np.maximum(1.0, tnorm), np.where(np.isfinite(r), r, 0.0))
    slack_tol = tol * s

    norm = np.hypot(qp.A[..., 0], qp.A[..., 1])
    # A line farther than s / tol from the origin is "at infinity" (covers a = 0 exactly).
    degenerate = qp.mask & (norm * s[:, None] <= tol * np.abs(qp.b))
    blocked = np.any(degenerate & (qp.b > 0.0), axis=1)
    use = qp.mask & ~degenerate  # implies norm > 0
    inv_norm = np.divide(1.0, norm, out=np.zeros_like(norm), where=use)
    ax = qp.A[..., 0] * inv_norm
    ay = qp.A[..., 1] * inv_norm
    beta = qp.b * inv_norm

    # Fast path: u_hat is admissible.
    ok0 = ~blocked & (tnorm <= r + slack_tol)
    if K:
        ok0 &= np.all(ax * t[:, :1] + ay * t[:, 1:] - beta >= -slack_tol[:, None], axis=1)
    u = np.full((n, 2), np.nan)
    u[ok0] = t[ok0]
    feasible = ok0.copy()

    todo = np.flatnonzero(~ok0 & ~blocked)
    n_cand = 2 + 3 * K + K * (K - 1) // 2
    chunk = max(1, _CHUNK_ELEMENTS // max(1, n_cand * K))
    for start in range(0, todo.size, chunk):  # chunks of robots, not robots
        idx = todo[start : start + chunk]
        u_c, ok_c = _solve_enumerated(t[idx], ax[idx], ay[idx], beta[idx], r[idx], s[idx], tol)
        u[idx] = u_c
        feasible[idx] = ok_c

    # NaN rows of infeasible robots compare False here, without warnings.
    resid = ax * u[:, :1] + ay * u[:, 1:] - beta
    unorm = np.hypot(u[:, 0], u[:, 1])
    utol = tol * np.maximum(s, unorm)
    active = use & feasible[:, None] & (np.abs(resid) <= utol[:, None])
    speed_active = feasible & np.isfinite(r) & (unorm >= r - utol)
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


# ---------------------------------------------------------------------------------------------
# General QPs (coupled robots) through DAQP
# ---------------------------------------------------------------------------------------------

# DAQP's exit flags (daqp/include/constants.h); only DAQP_EXIT_OPTIMAL is accepted. SOFT_OPTIMAL
# (2) means a soft constraint was relaxed, which cannot happen here (no row is declared soft) and
# would be a violation if it did; the newer OPTIMAL_INEXACT (4) leaves a hard row violated by more
# than primal_tol. On failure daqp's x and lam are uninitialised memory, never a usable answer.
_DAQP_OPTIMAL: Final = 1
_DAQP_EXIT_FLAGS: Final = {
    4: "optimal but inexact: a hard constraint is violated by more than primal_tol",
    2: "optimal only after relaxing soft constraints",
    1: "optimal",
    -1: "infeasible: the constraint set is empty",
    -2: "the active-set method cycled",
    -3: "unbounded: the objective is unbounded below",
    -4: "iteration limit reached",
    -5: "nonconvex: P is not positive (semi)definite",
    -6: "the equality constraints overdetermine the initial working set",
    -7: "time limit reached",
    -8: "unsupported problem",
}
_DAQP_EQUALITY: Final = 5  # daqp's `sense` code for an equality row
_POSTCHECK_RTOL: Final = 1e-6  # the result check is only there to catch garbage


def _dense(value: Any, name: str) -> FloatArray:
    if sp.issparse(value):
        value = value.toarray()  # DAQP is a dense solver
    return _float_array(value, name)


@dataclass(frozen=True, eq=False)
class QP:
    """A convex QP ``min 1/2 x^T P x + q^T x  s.t.  lower <= G x <= upper``.

    One-sided rows use ``-inf`` or ``+inf``; ``lower == upper`` makes an equality. The
    constructor validates the shapes and stores read-only dense float copies; ``P`` is
    symmetrised, ``(P + P^T) / 2``, which leaves the objective unchanged. Prefer
    :func:`build_qp`, which also accepts scipy sparse matrices and omitted constraints.

    Parameters
    ----------
    P : ndarray, shape (nx, nx)
        Positive semidefinite cost matrix (DAQP regularises a singular one).
    q : ndarray, shape (nx,)
        Linear cost.
    G : ndarray, shape (m, nx)
        Constraint matrix; ``m`` may be 0.
    lower, upper : ndarray, shape (m,)
        Row bounds; ``lower`` may hold ``-inf`` and ``upper`` ``+inf``, never the reverse.

    Raises
    ------
    ArgumentError
        On a wrong shape, a non-finite entry in ``P``, ``q`` or ``G``, a NaN bound, or a bound
        of the wrong infinite sign.

    Examples
    --------
    >>> qp = QP(np.eye(2), np.zeros(2), np.zeros((0, 2)), np.zeros(0), np.zeros(0))
    >>> qp.n_variables, qp.n_constraints
    (2, 0)
    """

    P: FloatArray
    q: FloatArray
    G: FloatArray
    lower: FloatArray
    upper: FloatArray

    def __post_init__(self) -> None:
        P = _dense(self.P, "P")
        q = _float_array(self.q, "q")
        G = _dense(self.G, "G")
        lower = _float_array(self.lower, "lower")
        upper = _float_array(self.upper, "upper")
        _check_shape(q, "q", ("nx",))
        nx = q.shape[0]
        _check_shape(P, "P", (nx, nx))
        _check_shape(G, "G", ("m", nx))
        m = G.shape[0]
        _check_shape(lower, "lower", (m,))
        _check_shape(upper, "upper", (m,))
        _check_finite(P, "P")
        _check_finite(q, "q")
        _check_finite(G, "G")
        for name, arr, forbidden in (("lower", lower, np.inf), ("upper", upper, -np.inf)):
            bad = np.flatnonzero(np.isnan(arr) | (arr == forbidden))
            if bad.size:
                raise ArgumentError(f"{name}[{int(bad[0])}] = {arr[bad[0]]} is not allowed")
        P = 0.5 * (P + P.T)
        for name, arr in (("P", P), ("q", q), ("G", G), ("lower", lower), ("upper", upper)):
            object.__setattr__(self, name, _readonly(arr))

    @property
    def n_variables(self) -> int:
        """Number of decision variables ``nx``."""
        return int(self.q.shape[0])

    @property
    def n_constraints(self) -> int:
        """Number of constraint rows ``m``."""
        return int(self.G.shape[0])


def build_qp(
    P: Any,
    q: ArrayLike,
    G: Any = None,
    lower: ArrayLike | None = None,
    upper: ArrayLike | None = None,
) -> QP:
    """Build a :class:`QP`; ``P`` and ``G`` may be dense or scipy sparse.

    Parameters
    ----------
    P : array_like or sparse matrix, shape (nx, nx)
    q : array_like, shape (nx,)
    G : array_like or sparse matrix, shape (m, nx), optional
        No constraints if omitted.
    lower, upper : float or array_like, shape (m,), optional
        Default ``-inf`` and ``+inf``; scalars broadcast to every row.

    Returns
    -------
    QP

    Examples
    --------
    >>> import scipy.sparse as sp
    >>> qp = build_qp(sp.eye(2), [-1.0, 0.0], G=sp.csr_matrix([[1.0, 1.0]]), upper=0.5)
    >>> qp.lower.tolist(), qp.upper.tolist()
    ([-inf], [0.5])
    """
    q_arr = _float_array(q, "q")
    _check_shape(q_arr, "q", ("nx",))
    nx = q_arr.shape[0]
    G_arr = np.zeros((0, nx)) if G is None else _dense(G, "G")
    _check_shape(G_arr, "G", ("m", nx))
    m = G_arr.shape[0]

    def bound(value: ArrayLike | None, default: float, name: str) -> FloatArray:
        arr = _float_array(default if value is None else value, name)
        return np.full(m, float(arr)) if arr.ndim == 0 else arr

    return QP(
        P=_dense(P, "P"),
        q=q_arr,
        G=G_arr,
        lower=bound(lower, -np.inf, "lower"),
        upper=bound(upper, np.inf, "upper"),
    )


def solve_qp(qp: QP, *, primal_tol: float = 1e-10, iter_limit: int = 10_000) -> FloatArray:
    """Solve ``qp`` with DAQP and return the minimiser ``x``.

    Parameters
    ----------
    qp : QP
        The problem.
    primal_tol : float, default 1e-10
        DAQP's primal feasibility tolerance (its own default, 1e-6, is loose for a filter whose
        output goes straight to the motors).
    iter_limit : int, default 10000
        DAQP's iteration limit.

    Returns
    -------
    ndarray, shape (nx,)

    Raises
    ------
    SafetyFilterError
        With ``problem = qp``, if the problem is infeasible (including a row with
        ``lower > upper``), unbounded or nonconvex, if DAQP fails or raises, or if its answer is
        not finite or violates a row. Never returns a placeholder.
    ArgumentError
        If ``qp`` is not a :class:`QP`, or a tolerance or the iteration limit is not positive.

    Examples
    --------
    >>> qp = build_qp(np.eye(2), [-1.0, -1.0], G=[[1.0, 1.0]], upper=1.0)
    >>> solve_qp(qp).round(12).tolist()
    [0.5, 0.5]
    >>> solve_qp(build_qp(np.eye(1), [0.0], G=[[1.0], [-1.0]], lower=1.0))
    Traceback (most recent call last):
        ...
    terracover.errors.SafetyFilterError: QP infeasible (daqp exit flag -1: infeasible: ...
    """
    if not isinstance(qp, QP):
        raise ArgumentError(f"qp must be a QP (see build_qp), got {type(qp).__name__}")
    primal_tol = _check_positive(primal_tol, "primal_tol")
    if isinstance(iter_limit, bool) or not isinstance(iter_limit, Integral) or iter_limit < 1:
        raise ArgumentError(f"iter_limit must be a positive integer; got {iter_limit!r}")
    nx, m = qp.n_variables, qp.n_constraints
    crossed = np.flatnonzero(qp.lower > qp.upper)
    if crossed.size:
        i = int(crossed[0])
        raise SafetyFilterError(
            f"QP infeasible: row {i} has lower {qp.lower[i]} > upper {qp.upper[i]}", problem=qp
        )
    if nx == 0:
        # DAQP handles this too, but there is nothing to solve; the bounds must contain 0.
        if np.any(qp.lower > 0.0) or np.any(qp.upper < 0.0):
            raise SafetyFilterError("QP infeasible: 0 <= G x fails with no variables", problem=qp)
        return np.zeros(0)
    sense = np.where(qp.lower == qp.upper, _DAQP_EQUALITY, 0).astype(np.intc)
    try:
        # Fresh contiguous copies: daqp wants C doubles and must not see our read-only buffers.
        x, _fval, exitflag, _info = daqp.solve(
            np.array(qp.P, order="C"),
            np.array(qp.q),
            np.array(qp.G, order="C"),
            np.array(qp.upper),
            np.array(qp.lower),
            sense,
            primal_tol=float(primal_tol),
            iter_limit=int(iter_limit),
        )
    except Exception as exc:  # daqp's own exceptions must not leak raw
        raise SafetyFilterError(f"daqp failed: {type(exc).__name__}: {exc}", problem=qp) from exc
    exitflag = int(exitflag)
    if exitflag != _DAQP_OPTIMAL:
        what = _DAQP_EXIT_FLAGS.get(exitflag, "unknown exit flag")
        kind = "infeasible" if exitflag == -1 else "not solved"
        raise SafetyFilterError(f"QP {kind} (daqp exit flag {exitflag}: {what})", problem=qp)
    x = np.asarray(x, dtype=np.float64).reshape(nx)
    if not np.all(np.isfinite(x)):
        raise SafetyFilterError("daqp returned a non-finite solution", problem=qp)
    if m:
        gx = qp.G @ x
        finite_bounds = np.where(np.isfinite(qp.lower), np.abs(qp.lower), 0.0) + np.where(
            np.isfinite(qp.upper), np.abs(qp.upper), 0.0
        )
        scale = 1.0 + np.abs(qp.G) @ np.abs(x) + finite_bounds
        tol = max(_POSTCHECK_RTOL, 10.0 * primal_tol) * scale
        violation = np.maximum(qp.lower - gx, gx - qp.upper)
        if np.any(violation > tol):
            i = int(np.argmax(violation - tol))
            raise SafetyFilterError(
                f"daqp's solution violates row {i} by {violation[i]:.3g}", problem=qp
            )
    return x
