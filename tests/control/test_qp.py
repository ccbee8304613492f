"""Tests of terracover.control.qp: the batched 2-D safety-filter QP and the DAQP wrapper."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import scipy.optimize
import scipy.sparse as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from numpy.typing import NDArray

import terracover.control.qp.coupled as qpmod
from terracover.control.qp import (
    QP,
    BatchQP,
    BatchSolution,
    build_batch_qp,
    build_qp,
    solve_batch,
    solve_batch_or_raise,
    solve_qp,
)
from terracover.errors import ArgumentError, SafetyFilterError, TerracoverError

TOL = 1e-10
INF = np.inf


def one(target: Any, A: Any, b: Any, speed_limit: float = INF) -> BatchSolution:
    """Solve a single problem given without the batch axis."""
    A = np.asarray(A, dtype=float).reshape(-1, 2)
    qp = build_batch_qp(
        [target], A[None], np.asarray(b, dtype=float).reshape(1, -1), None, speed_limit
    )
    return solve_batch(qp)


def scale_of(qp: BatchQP, sol: BatchSolution) -> NDArray[np.float64]:
    """The solver's length scale max(1, |u_hat|, v_max, |u|) per robot."""
    finite_r = np.where(np.isfinite(qp.speed_limit), qp.speed_limit, 0.0)
    u_norm = np.where(sol.feasible, np.linalg.norm(np.nan_to_num(sol.u), axis=1), 0.0)
    s = np.maximum(np.maximum(1.0, np.linalg.norm(qp.target, axis=1)), finite_r)
    return np.maximum(s, u_norm)


def unit_rows(qp: BatchQP, i: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Present non-zero rows of problem ``i`` scaled to unit normals; zero rows must be 0 >= b."""
    rows = qp.mask[i]
    A, b = qp.A[i, rows], qp.b[i, rows]
    norms = np.hypot(A[:, 0], A[:, 1])
    nz = norms > 0.0
    return A[nz] / norms[nz, None], b[nz] / norms[nz]


def daqp_solution(qp: BatchQP, i: int) -> NDArray[np.float64] | None:
    """Problem ``i`` without its speed limit, solved by DAQP through solve_qp (None: infeasible).

    Rows go in normalised, so that DAQP's absolute tolerance means the same for every row.
    """
    rows = qp.mask[i]
    if np.any((np.hypot(qp.A[i, rows, 0], qp.A[i, rows, 1]) == 0.0) & (qp.b[i, rows] > 0.0)):
        return None
    A, b = unit_rows(qp, i)
    g = build_qp(np.eye(2), -qp.target[i], G=A, lower=b)
    try:
        return solve_qp(g)
    except SafetyFilterError:
        return None


# ---------------------------------------------------------------------------------------------
# Hand cases
# ---------------------------------------------------------------------------------------------


def test_inactive_constraints_return_target_exactly() -> None:
    target = [0.1234567, -0.0456789]
    sol = one(target, [[1.0, 0.0], [0.0, 1.0]], [-1.0, -1.0], speed_limit=0.2)
    assert sol.u.tolist() == [target]  # bit for bit
    assert sol.feasible.tolist() == [True]
    assert not sol.active.any() and not sol.speed_active.any()


def test_one_half_plane_projects() -> None:
    # x + y >= 1 from the origin: the foot point (0.5, 0.5).
    sol = one([0.0, 0.0], [[2.0, 2.0]], [2.0])
    np.testing.assert_allclose(sol.u, [[0.5, 0.5]], atol=1e-15)
    assert sol.active.tolist() == [[True]]


def test_corner_of_two_lines() -> None:
    # x >= 1 and y >= 2, target below-left of the corner; a third row stays inactive.
    sol = one([0.0, 0.0], [[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]], [1.0, 2.0, 0.0])
    np.testing.assert_allclose(sol.u, [[1.0, 2.0]], atol=1e-15)
    assert sol.active.tolist() == [[True, True, False]]


def test_disc_only_scales_target() -> None:
    sol = one([3.0, 4.0], np.zeros((0, 2)), [], speed_limit=0.2)
    np.testing.assert_allclose(sol.u, [[0.12, 0.16]], rtol=1e-15)
    assert sol.speed_active.tolist() == [True]


def test_line_and_disc() -> None:
    # y >= 0.1 inside |u| <= 0.2, pushed towards -y: optimum on the chord, nearest end.
    sol = one([1.0, -1.0], [[0.0, 1.0]], [0.1], speed_limit=0.2)
    np.testing.assert_allclose(sol.u, [[np.sqrt(0.04 - 0.01), 0.1]], atol=1e-15)
    assert sol.active.tolist() == [[True]] and sol.speed_active.tolist() == [True]


def test_tangent_line_gives_the_tangent_point() -> None:
    sol = one([0.0, -1.0], [[0.0, 1.0]], [0.2], speed_limit=0.2)
    np.testing.assert_allclose(sol.u, [[0.0, 0.2]], atol=1e-15)
    assert sol.feasible.all()


def test_line_beyond_the_disc_is_infeasible() -> None:
    sol = one([0.0, 0.0], [[1.0, 0.0]], [0.3], speed_limit=0.2)
    assert sol.feasible.tolist() == [False]
    assert np.isnan(sol.u).all()


def test_opposite_half_planes_are_infeasible() -> None:
    sol = one([0.0, 0.0], [[1.0, 0.0], [-1.0, 0.0]], [1.0, 0.0])
    assert sol.feasible.tolist() == [False]
    assert np.isnan(sol.u).all() and not sol.active.any() and not sol.speed_active.any()


def test_opposite_half_planes_meeting_in_a_line_are_feasible() -> None:
    sol = one([0.0, 3.0], [[1.0, 0.0], [-1.0, 0.0]], [1.0, -1.0])
    np.testing.assert_allclose(sol.u, [[1.0, 3.0]], atol=1e-15)
    assert sol.active.tolist() == [[True, True]]


def test_parallel_and_duplicate_rows() -> None:
    sol = one([0.0, 0.0], [[1.0, 0.0], [2.0, 0.0], [1.0, 0.0]], [1.0, 1.0, 1.0])
    np.testing.assert_allclose(sol.u, [[1.0, 0.0]], atol=1e-15)
    assert sol.active.tolist() == [[True, False, True]]


def test_zero_row_is_ignored_when_b_nonpositive_and_infeasible_otherwise() -> None:
    ok = one([0.1, 0.0], [[0.0, 0.0], [0.0, 0.0]], [0.0, -5.0])
    assert ok.u.tolist() == [[0.1, 0.0]] and not ok.active.any()
    bad = one([0.1, 0.0], [[0.0, 0.0]], [1e-3])
    assert bad.feasible.tolist() == [False]


def test_line_at_infinity_counts_as_degenerate() -> None:
    # |a| = 1e-14, b = 1: the line lies 1e14 away -- a velocity nobody can use.
    bad = one([0.0, 0.0], [[1e-14, 0.0]], [1.0])
    assert bad.feasible.tolist() == [False]
    ok = one([0.0, 0.0], [[1e-14, 0.0]], [-1.0])
    assert ok.u.tolist() == [[0.0, 0.0]]


def test_masked_rows_are_absent() -> None:
    qp = build_batch_qp(
        [[0.0, 0.0]], [[[1.0, 0.0], [-1.0, 0.0]]], [[1.0, 0.0]], mask=[[True, False]]
    )
    sol = solve_batch(qp)
    np.testing.assert_allclose(sol.u, [[1.0, 0.0]])
    assert sol.active.tolist() == [[True, False]]


def test_zero_target_with_disc_and_row() -> None:
    sol = one([0.0, 0.0], [[0.0, 1.0]], [0.1], speed_limit=0.2)
    np.testing.assert_allclose(sol.u, [[0.0, 0.1]], atol=1e-15)


def test_mixed_speed_limits_in_one_batch() -> None:
    qp = build_batch_qp(
        [[1.0, 0.0], [1.0, 0.0]], np.zeros((2, 0, 2)), np.zeros((2, 0)), speed_limit=[0.5, INF]
    )
    sol = solve_batch(qp)
    np.testing.assert_allclose(sol.u, [[0.5, 0.0], [1.0, 0.0]])
    assert sol.speed_active.tolist() == [True, False]


def test_solve_batch_or_raise_reports_the_offending_robots() -> None:
    n = 5
    A = np.tile([[1.0, 0.0], [-1.0, 0.0]], (n, 1, 1))
    b = np.tile([0.0, 0.0], (n, 1))
    b[1] = [1.0, 0.0]  # x >= 1 and x <= 0
    b[3] = [0.5, -0.4]  # x >= 0.5 and x <= 0.4
    qp = build_batch_qp(np.zeros((n, 2)), A, b)
    with pytest.raises(SafetyFilterError, match=r"2 of 5 robots: indices \[1, 3\]") as info:
        solve_batch_or_raise(qp)
    problem = info.value.problem
    assert isinstance(problem, BatchQP) and problem.n == 2
    np.testing.assert_array_equal(problem.b, b[[1, 3]])
    assert isinstance(info.value, TerracoverError)
    # Feasible batches pass straight through.
    assert solve_batch_or_raise(qp.subset([0, 2, 4])).all_feasible


def test_error_message_elides_long_index_lists() -> None:
    n = 30
    qp = build_batch_qp(np.zeros((n, 2)), np.zeros((n, 1, 2)), np.ones((n, 1)))
    with pytest.raises(SafetyFilterError, match=r"30 of 30 robots: .*19, \.\.\. \(10 more\)\]"):
        solve_batch_or_raise(qp)


def test_empty_batches() -> None:
    # K = 0: every problem is just the disc.
    qp = build_batch_qp(
        [[0.3, 0.4], [0.01, 0.0]], np.zeros((2, 0, 2)), np.zeros((2, 0)), speed_limit=0.2
    )
    sol = solve_batch(qp)
    np.testing.assert_allclose(sol.u, [[0.12, 0.16], [0.01, 0.0]], rtol=1e-15)
    assert sol.active.shape == (2, 0)
    # n = 0, with and without rows.
    for K in (0, 3):
        empty = build_batch_qp(np.zeros((0, 2)), np.zeros((0, K, 2)), np.zeros((0, K)))
        sol = solve_batch_or_raise(empty)
        assert sol.u.shape == (0, 2) and sol.active.shape == (0, K) and sol.feasible.shape == (0,)
        assert sol.all_feasible and sol.infeasible_indices.size == 0


def test_results_do_not_depend_on_chunking() -> None:
    rng = np.random.default_rng(7)
    n, K = 3000, 6  # several chunks
    A = rng.normal(size=(n, K, 2))
    qp = build_batch_qp(
        rng.normal(size=(n, 2)),
        A,
        rng.normal(size=(n, K)) * 0.3,
        mask=rng.random((n, K)) < 0.8,
        speed_limit=rng.uniform(0.1, 1.0, n),
    )
    whole = solve_batch(qp)
    for i in rng.choice(n, 40, replace=False):
        part = solve_batch(qp.subset(i))
        np.testing.assert_array_equal(part.u, whole.u[[i]])
        np.testing.assert_array_equal(part.active, whole.active[[i]])


# ---------------------------------------------------------------------------------------------
# Construction and validation
# ---------------------------------------------------------------------------------------------


def test_build_batch_qp_defaults_and_read_only_copies() -> None:
    target = np.array([[1.0, 2.0]])
    A = np.zeros((1, 2, 2))
    qp = build_batch_qp(target, A, [[0.0, 0.0]], speed_limit=0.2)
    assert qp.mask.dtype == np.bool_ and qp.mask.all()
    assert qp.speed_limit.tolist() == [0.2]
    target[0, 0] = 99.0  # the problem holds its own copy
    assert qp.target[0, 0] == 1.0
    assert target.flags.writeable
    for arr in (qp.target, qp.A, qp.b, qp.mask, qp.speed_limit):
        assert not arr.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        qp.target[0, 0] = 0.0
    sol = solve_batch(qp)
    for arr in (sol.u, sol.feasible, sol.active, sol.speed_active):
        assert not arr.flags.writeable


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"target": np.zeros((2, 3))}, r"target must have shape \(n, 2\); got \(2, 3\)"),
        ({"A": np.zeros((2, 3))}, r"A must have shape \(2, K, 2\); got \(2, 3\)"),
        ({"A": np.zeros((3, 1, 2))}, r"A must have shape \(2, K, 2\); got \(3, 1, 2\)"),
        ({"b": np.zeros((2, 2))}, r"b must have shape \(2, 1\); got \(2, 2\)"),
        ({"mask": np.ones((2, 2), bool)}, r"mask must have shape \(2, 1\); got \(2, 2\)"),
        ({"mask": np.ones((2, 1))}, "mask must be a boolean array"),
        ({"speed_limit": [0.2, 0.2, 0.2]}, r"speed_limit must have shape \(2,\); got \(3,\)"),
        ({"speed_limit": 0.0}, "speed_limit must be > 0"),
        ({"speed_limit": [0.2, np.nan]}, r"speed_limit\[1\] = nan"),
        ({"target": [[0.0, 0.0], [np.inf, 0.0]]}, r"target\[1, 0\] is not finite"),
        ({"b": [[0.0], [np.nan]]}, r"b\[1, 0\] is not finite"),
        ({"A": [[["x", 0.0]], [[0.0, 0.0]]]}, "A must be an array of real numbers"),
        ({"b": [[0.0], [0.0, 1.0]]}, "b must be an array of real numbers"),
        ({"mask": [[True], [True, False]]}, "mask must be an array of booleans"),
    ],
)
def test_build_batch_qp_rejects_bad_input(kwargs: dict[str, Any], message: str) -> None:
    args: dict[str, Any] = {
        "target": np.zeros((2, 2)),
        "A": np.zeros((2, 1, 2)),
        "b": np.zeros((2, 1)),
        "mask": None,
        "speed_limit": 0.2,
    }
    args.update(kwargs)
    with pytest.raises(ArgumentError, match=message):
        build_batch_qp(**args)


def test_dataclass_constructor_validates_too() -> None:
    with pytest.raises(ArgumentError, match="mask must have shape"):
        BatchQP(
            np.zeros((1, 2)), np.zeros((1, 1, 2)), np.zeros((1, 1)), np.ones(1, bool), np.ones(1)
        )


def test_subset_accepts_int_mask_and_slice() -> None:
    qp = build_batch_qp(np.arange(8.0).reshape(4, 2), np.zeros((4, 1, 2)), np.zeros((4, 1)))
    assert qp.subset(2).target.tolist() == [[4.0, 5.0]]
    assert qp.subset(np.array([True, False, True, False])).n == 2
    assert qp.subset(slice(1, None)).n == 3
    assert qp.subset([]).n == 0


def test_bad_tol_is_rejected() -> None:
    qp = build_batch_qp(np.zeros((1, 2)), np.zeros((1, 0, 2)), np.zeros((1, 0)))
    for tol in (0.0, -1.0, np.nan, np.inf, "1e-10", None):
        with pytest.raises(ArgumentError, match="tol"):
            solve_batch(qp, tol=tol)  # type: ignore[arg-type]


def test_solvers_refuse_what_is_not_their_problem() -> None:
    qp = build_qp(np.eye(1), [0.0])
    with pytest.raises(ArgumentError, match="BatchQP"):
        solve_batch(qp)  # type: ignore[arg-type]
    with pytest.raises(ArgumentError, match="must be a QP"):
        solve_qp(build_batch_qp(np.zeros((1, 2)), np.zeros((1, 0, 2)), np.zeros((1, 0))))  # type: ignore[arg-type]
    with pytest.raises(ArgumentError, match="iter_limit"):
        solve_qp(qp, iter_limit=0)
    with pytest.raises(ArgumentError, match="primal_tol"):
        solve_qp(qp, primal_tol=-1.0)
    with pytest.raises(ArgumentError, match="does not select"):
        build_batch_qp(np.zeros((2, 2)), np.zeros((2, 0, 2)), np.zeros((2, 0))).subset(5)


# ---------------------------------------------------------------------------------------------
# Property tests
# ---------------------------------------------------------------------------------------------

# Entries below 1e-3 are flushed to zero, so that a row is either exactly zero or has a norm
# >= 1e-3 (rows at astronomical distances are covered by the hand cases and the scaling test).
_coord = st.floats(-2.0, 2.0, allow_nan=False).map(lambda v: v if abs(v) >= 1e-3 else 0.0)
# Offsets are 0 or at least 1e-6 in size, so that a zero row is clearly blocking or clearly not.
_offset = st.one_of(st.just(0.0), st.floats(1e-6, 1.0), st.floats(-1.0, -1e-6))


@st.composite
def batches(draw: st.DrawFn, *, speed: str = "mixed", max_n: int = 6, max_k: int = 6) -> BatchQP:
    n = draw(st.integers(1, max_n))
    K = draw(st.integers(0, max_k))
    target = draw(hnp.arrays(np.float64, (n, 2), elements=_coord))
    A = draw(hnp.arrays(np.float64, (n, K, 2), elements=_coord))
    b = draw(hnp.arrays(np.float64, (n, K), elements=_offset))
    mask = draw(hnp.arrays(np.bool_, (n, K)))
    finite = st.floats(0.05, 2.0)
    limit = {"none": st.just(INF), "finite": finite, "mixed": st.one_of(st.just(INF), finite)}
    speed_limit = draw(hnp.arrays(np.float64, (n,), elements=limit[speed]))
    return build_batch_qp(target, A, b, mask, speed_limit)


def _nnls_kkt_residual(qp: BatchQP, sol: BatchSolution, i: int) -> float:
    """Least residual of u - u_hat = sum lambda_k a_k - mu u over lambda, mu >= 0."""
    cols = [qp.A[i, k] for k in np.flatnonzero(sol.active[i])]
    if sol.speed_active[i]:
        cols.append(-sol.u[i])
    grad = sol.u[i] - qp.target[i]
    if not cols:
        return float(np.linalg.norm(grad))
    _, resid = scipy.optimize.nnls(np.column_stack(cols), grad)
    return float(resid)


_settings = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@_settings
@given(batches())
def test_solution_is_feasible(qp: BatchQP) -> None:
    sol = solve_batch(qp)
    s = scale_of(qp, sol)
    for i in range(qp.n):
        if not sol.feasible[i]:
            assert np.isnan(sol.u[i]).all() and not sol.active[i].any()
            continue
        u = sol.u[i]
        assert np.linalg.norm(u) <= qp.speed_limit[i] + TOL * s[i]
        A, b = unit_rows(qp, i)
        assert np.all(A @ u - b >= -TOL * s[i])


@_settings
@given(batches())
def test_solution_satisfies_kkt(qp: BatchQP) -> None:
    sol = solve_batch(qp)
    s = scale_of(qp, sol)
    for i in np.flatnonzero(sol.feasible).tolist():
        assert _nnls_kkt_residual(qp, sol, i) <= 1e-8 * s[i]


@_settings
@given(batches(speed="mixed"))
def test_agrees_with_daqp_where_the_disc_is_inactive(qp: BatchQP) -> None:
    sol = solve_batch(qp)
    for i in range(qp.n):
        if sol.speed_active[i]:
            continue
        x = daqp_solution(qp, i)
        if sol.feasible[i]:
            # Disc inactive: the disc-free problem has the same optimum.
            if x is None:
                # DAQP may call a feasible set of a single point infeasible (e.g. x <= 0,
                # y <= 0, 1.75 x + 0.001 y >= 0); ours must then truly satisfy every row.
                A, b = unit_rows(qp, i)
                assert np.all(A @ sol.u[i] >= b - 1e-9)
                continue
            np.testing.assert_allclose(sol.u[i], x, rtol=0, atol=1e-9)
        elif not np.isfinite(qp.speed_limit[i]):
            assert x is None  # infeasible without a disc: DAQP must agree


@settings(max_examples=150, deadline=None)
@given(batches(speed="finite", max_n=3, max_k=4))
def test_disc_active_problems_match_slsqp(qp: BatchQP) -> None:
    sol = solve_batch(qp)
    for i in np.flatnonzero(sol.feasible & sol.speed_active).tolist():
        t, r = qp.target[i], qp.speed_limit[i]
        A, b = unit_rows(qp, i)  # a zero row of a feasible problem is 0 >= b <= 0: no constraint
        start = t * min(1.0, r / max(np.linalg.norm(t), 1e-300))
        res = scipy.optimize.minimize(
            lambda u, t=t: float(np.sum((u - t) ** 2)),
            start,
            jac=lambda u, t=t: 2.0 * (u - t),
            method="SLSQP",
            constraints=[
                {"type": "ineq", "fun": lambda u, A=A, b=b: A @ u - b, "jac": lambda u, A=A: A},
                {"type": "ineq", "fun": lambda u, r=r: r * r - u @ u, "jac": lambda u: -2.0 * u},
            ],
            options={"ftol": 1e-15, "maxiter": 1000},
        )
        violation = max(np.max(b - A @ res.x, initial=0.0), res.x @ res.x - r * r)
        if res.success and violation <= 1e-12:
            np.testing.assert_allclose(sol.u[i], res.x, rtol=0, atol=1e-6)
        # Whatever SLSQP did, it must not find a feasible point that beats the exact solution.
        if violation <= 1e-12:
            assert np.sum((sol.u[i] - t) ** 2) <= res.fun + 1e-9


@settings(max_examples=200, deadline=None)
@given(batches(), st.lists(st.sampled_from([1e-100, 1e-20, 1e-3, 7.0, 1e20, 1e100]), min_size=6))
def test_solution_is_invariant_under_row_scaling(qp: BatchQP, factors: list[float]) -> None:
    # a . u >= b and (c a) . u >= c b are the same constraint for c > 0.
    c = np.resize(np.asarray(factors), qp.b.shape)
    scaled = build_batch_qp(qp.target, qp.A * c[..., None], qp.b * c, qp.mask, qp.speed_limit)
    sol, ref = solve_batch(scaled), solve_batch(qp)
    np.testing.assert_array_equal(sol.feasible, ref.feasible)
    np.testing.assert_allclose(sol.u, ref.u, rtol=0, atol=1e-12 * scale_of(qp, ref).max())


@settings(max_examples=100, deadline=None)
@given(batches(speed="none"))
def test_reported_infeasibility_is_real(qp: BatchQP) -> None:
    sol = solve_batch(qp)
    for i in sol.infeasible_indices:
        assert daqp_solution(qp, int(i)) is None


# ---------------------------------------------------------------------------------------------
# The DAQP wrapper
# ---------------------------------------------------------------------------------------------


def test_solve_qp_simple_and_equality() -> None:
    qp = build_qp(np.eye(2), [-1.0, -1.0], G=[[1.0, 1.0]], upper=1.0)
    np.testing.assert_allclose(solve_qp(qp), [0.5, 0.5], atol=1e-14)
    eq = build_qp(np.eye(2), [-3.0, -1.0], G=[[1.0, 0.0]], lower=2.0, upper=2.0)
    np.testing.assert_allclose(solve_qp(eq), [2.0, 1.0], atol=1e-14)
    free = build_qp(2.0 * np.eye(2), [-2.0, 4.0])
    np.testing.assert_allclose(solve_qp(free), [1.0, -2.0], atol=1e-14)


def test_solve_qp_accepts_sparse_and_symmetrises() -> None:
    P = sp.csc_matrix([[2.0, 1.0], [0.0, 2.0]])  # symmetric part [[2, .5], [.5, 2]]
    qp = build_qp(P, [1.0, 1.0], G=sp.eye(2, format="csr"), lower=[-10.0, -10.0])
    np.testing.assert_allclose(qp.P, [[2.0, 0.5], [0.5, 2.0]])
    x = solve_qp(qp)
    np.testing.assert_allclose(qp.P @ x + qp.q, 0.0, atol=1e-12)


@pytest.mark.parametrize(
    ("qp", "message"),
    [
        (build_qp(np.eye(1), [0.0], G=[[1.0], [-1.0]], lower=[1.0, 0.0]), "exit flag -1"),
        (build_qp(np.eye(1), [0.0], G=[[1.0]], lower=2.0, upper=1.0), "lower 2.0 > upper 1.0"),
        (build_qp(np.diag([1.0, -1.0]), [0.0, 0.0], G=[[1.0, 0.0]], lower=1.0), "exit flag -5"),
        (build_qp(np.zeros((2, 2)), [1.0, 0.0], G=[[1.0, 0.0]], upper=5.0), "exit flag -3"),
        (build_qp(np.zeros((0, 0)), np.zeros(0), G=np.zeros((1, 0)), lower=1.0), "no variables"),
    ],
)
def test_solve_qp_failures_raise_with_the_problem(qp: QP, message: str) -> None:
    with pytest.raises(SafetyFilterError, match=message) as info:
        solve_qp(qp)
    assert info.value.problem is qp


def test_solve_qp_wraps_daqp_exceptions(monkeypatch: pytest.MonkeyPatch) -> None:
    def boom(*args: Any, **kwargs: Any) -> Any:
        raise ValueError("Buffer dtype mismatch")

    monkeypatch.setattr(qpmod.daqp, "solve", boom)
    qp = build_qp(np.eye(1), [0.0])
    with pytest.raises(SafetyFilterError, match="daqp failed: ValueError") as info:
        solve_qp(qp)
    assert isinstance(info.value.__cause__, ValueError)


def test_solve_qp_rejects_garbage_from_daqp(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(qpmod.daqp, "solve", lambda *a, **k: (np.array([0.0]), 0.0, 1, {}))
    qp = build_qp(np.eye(1), [0.0], G=[[1.0]], lower=1.0)
    with pytest.raises(SafetyFilterError, match="violates row 0"):
        solve_qp(qp)
    monkeypatch.setattr(qpmod.daqp, "solve", lambda *a, **k: (np.array([np.nan]), 0.0, 1, {}))
    with pytest.raises(SafetyFilterError, match="non-finite"):
        solve_qp(qp)


def test_solve_qp_without_variables() -> None:
    qp = build_qp(np.zeros((0, 0)), np.zeros(0), G=np.zeros((1, 0)), lower=-1.0, upper=1.0)
    assert solve_qp(qp).shape == (0,)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"P": np.eye(3)}, r"P must have shape \(2, 2\); got \(3, 3\)"),
        ({"q": np.zeros((2, 1))}, r"q must have shape \(nx,\); got \(2, 1\)"),
        ({"G": np.zeros((1, 3))}, r"G must have shape \(m, 2\); got \(1, 3\)"),
        ({"lower": np.zeros(2)}, r"lower must have shape \(1,\); got \(2,\)"),
        ({"upper": [np.nan]}, r"upper\[0\] = nan is not allowed"),
        ({"lower": [np.inf]}, r"lower\[0\] = inf is not allowed"),
        ({"upper": [-np.inf]}, r"upper\[0\] = -inf is not allowed"),
        ({"P": [[np.nan, 0.0], [0.0, 1.0]]}, r"P\[0, 0\] is not finite"),
        ({"G": [[np.inf, 0.0]]}, r"G\[0, 0\] is not finite"),
    ],
)
def test_qp_rejects_bad_input(kwargs: dict[str, Any], message: str) -> None:
    args: dict[str, Any] = {
        "P": np.eye(2),
        "q": np.zeros(2),
        "G": np.ones((1, 2)),
        "lower": np.zeros(1),
        "upper": np.ones(1),
    }
    args.update(kwargs)
    with pytest.raises(ArgumentError, match=message):
        QP(**args)


def test_qp_is_read_only() -> None:
    qp = build_qp(np.eye(2), [0.0, 0.0], G=[[1.0, 0.0]], lower=0.0)
    for arr in (qp.P, qp.q, qp.G, qp.lower, qp.upper):
        assert not arr.flags.writeable
    assert (qp.n_variables, qp.n_constraints) == (2, 1)
