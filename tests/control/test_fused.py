"""The fused barrier rows agree with each barrier's own rows, slot by slot."""

from __future__ import annotations

import numpy as np
import pytest

from terracover import FilterConfig, SafetyFilter, load_scenario, parse_inequality
from terracover.control.barriers.fused import quadratic_coefficients
from terracover.control.barriers.terrain import TerrainBarrier
from terracover.world.species import Constraint

DT = 0.033


def per_barrier(flt, p):
    """``(h, A, b)`` the way the filter built them before fusion: one ``rows`` call each."""
    n, k = flt.n, flt.width
    A, b, h = np.zeros((n, k, 2)), np.zeros((n, k)), np.full(n, np.inf)
    v = np.full(n, flt.config.speed_limit)
    for idx, barriers in flt.groups:
        for j, barrier in enumerate(barriers):
            hj, aj, bj = barrier.rows(p[idx], flt.config.alpha, DT, v[idx])
            A[idx, j], b[idx, j] = aj, bj
            h[idx] = np.minimum(h[idx], hj)
    return h, A, b


@pytest.mark.parametrize(
    ("name", "settings"),
    [
        ("paper-exp1", {}),
        ("paper-exp2", {}),
        ("paper-exp2", {"filter.combine": "min"}),
        ("paper-exp2", {"filter.margin": 0.05}),
        ("paper-exp2", {"filter.walls": False}),
    ],
)
def test_fused_rows_equal_the_barriers_own(name, settings):
    sc = load_scenario(name).with_settings(**settings) if settings else load_scenario(name)
    world = sc.world
    rng = np.random.default_rng(3)
    p = rng.uniform(
        [world.arena.xmin, world.arena.ymin], [world.arena.xmax, world.arena.ymax], size=(300, 2)
    )
    access = rng.integers(0, len(world.domains), size=300)
    flt = SafetyFilter(world, access, sc.filter, DT)
    h, A, b = flt.rows.rows(p)
    h0, A0, b0 = per_barrier(flt, p)
    np.testing.assert_allclose(h, h0, rtol=0, atol=1e-14)
    np.testing.assert_array_equal(A[~flt.rows.mask], 0.0)
    np.testing.assert_allclose(A, A0, rtol=0, atol=1e-14)
    np.testing.assert_allclose(b, b0, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(flt.barrier_values(p), h0, rtol=0, atol=1e-14)
    if name == "paper-exp2" and not settings:
        assert not flt.rows.general  # walls and the paper's inequalities are all quadratic


def test_walls_are_exact():
    world = load_scenario("paper-exp2").world
    flt = SafetyFilter(world, np.array([2] * 50), FilterConfig(), DT)  # turtles: walls only
    p = np.random.default_rng(0).uniform(-1.0, 1.0, size=(50, 2))
    h, A, b = flt.rows.rows(p)
    h0, A0, b0 = per_barrier(flt, p)
    np.testing.assert_array_equal(h, h0)
    np.testing.assert_array_equal(A, A0)
    np.testing.assert_array_equal(b, b0)


def test_only_quadratics_are_read_off():
    cubic = TerrainBarrier(Constraint(parse_inequality("x**3 - y >= 0")))
    trig = TerrainBarrier(Constraint(parse_inequality("sin(x) - y >= 0")))
    assert quadratic_coefficients(cubic) is None
    assert quadratic_coefficients(trig) is None
    neg = TerrainBarrier(Constraint(parse_inequality("x < 0.25")))
    assert quadratic_coefficients(neg).tolist() == [0.25, -1.0, 0.0, 0.0, 0.0, 0.0]


def test_many_groups_and_no_robots():
    world = load_scenario("paper-exp2").world
    empty = SafetyFilter(world, np.zeros(0, dtype=np.intp), FilterConfig(), DT)
    qp, h = empty.build(np.zeros((0, 2)), np.zeros((0, 2)))
    assert qp.n == 0 and h.shape == (0,)
    one = SafetyFilter(world, np.array([1, 1, 1]), FilterConfig(), DT)  # one group
    p = np.array([[1.2, -0.4], [1.3, 0.2], [1.5, 0.9]])
    np.testing.assert_allclose(one.rows.rows(p)[0], per_barrier(one, p)[0], atol=1e-14)


def test_groups_evaluated_one_by_one_agree(monkeypatch):
    """Above _MAX_BLOCKS groups the monomials are not spread; the rows are the same."""
    from terracover.control.barriers import fused

    world = load_scenario("paper-exp2").world
    access = np.array([0, 1, 2, 0, 2, 1, 1])
    p = np.array(
        [[-1.3, 0.1], [1.2, -0.4], [0.0, 0.0], [-1.4, -0.5], [0.5, 0.9], [1.3, 0.2], [1.5, 0.9]]
    )
    spread = SafetyFilter(world, access, FilterConfig(), DT).rows.rows(p)
    monkeypatch.setattr(fused, "_MAX_BLOCKS", 1)
    monkeypatch.setattr(fused, "_ROWS", 2)  # products in chunks of two robots
    looped = SafetyFilter(world, access, FilterConfig(), DT)
    assert not looped.rows._spread
    for a, b in zip(looped.rows.rows(p), spread, strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-15)
    single = SafetyFilter(world, np.full(len(p), 2), FilterConfig(), DT)  # one group, chunked
    np.testing.assert_array_equal(single.rows.rows(p)[1], per_barrier(single, p)[1])
