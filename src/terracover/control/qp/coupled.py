"""Coupled quadratic programs (robots joined by collision barriers), solved by DAQP.

``min |u - u_hat|^2`` over the stacked velocities of a cluster of robots, subject to every row of
their barriers; :func:`build_qp` validates the data once, :func:`solve_qp` calls the dense
active-set solver DAQP (MIT licence) and checks its answer. The decoupled problems have their own
exact batched solver (:mod:`terracover.control.qp.batch`).
"""

from __future__ import annotations

from dataclasses import dataclass
from numbers import Integral
from typing import Any, Final

import daqp
import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike

from terracover.control.qp._checks import (
    FloatArray,
    _check_finite,
    _check_positive,
    _check_shape,
    _float_array,
    _readonly,
)
from terracover.errors import ArgumentError, SafetyFilterError

__all__ = ["QP", "build_qp", "solve_qp"]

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
