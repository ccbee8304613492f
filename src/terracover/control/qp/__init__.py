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
-- take a fast path; so do robots that only the speed limit, or only one row, holds back, when
the scaled ``u_hat`` or its projection onto that row clears everything else by a margin that
makes it the enumeration's answer bit for bit (``batch._on_the_circle``, ``batch._on_one_line``).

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

The batched solver is :mod:`terracover.control.qp.batch`, the coupled one
:mod:`terracover.control.qp.coupled`.

Examples
--------
A robot heading for the wall ``x <= 1`` (written ``-x >= -1``) far too fast: only the speed
limit binds, so ``u_hat`` is scaled onto the disc.

>>> qp = build_batch_qp([[2.0, 0.0]], [[[-1.0, 0.0]]], [[-1.0]], speed_limit=0.2)
>>> sol = solve_batch(qp)
>>> sol.u.tolist(), sol.active.tolist(), sol.speed_active.tolist()
([[0.2, 0.0]], [[False]], [True])
"""

from terracover.control.qp.batch import (
    BatchQP,
    BatchSolution,
    build_batch_qp,
    solve_batch,
    solve_batch_or_raise,
)
from terracover.control.qp.coupled import QP, build_qp, solve_qp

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
