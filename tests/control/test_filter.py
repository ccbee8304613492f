"""The safety filter (paper eq. 4): minimal, exact, and safe at every sample."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from terracover import (
    FilterConfig,
    Gaussian,
    SafetyFilter,
    SafetyFilterError,
    Species,
    TerrainSpec,
    build_world,
    load_scenario,
    parse_inequality,
)
from terracover.control.barriers.terrain import MinBarrier, TerrainBarrier
from terracover.control.barriers.walls import walls
from terracover.control.qp import build_qp, solve_qp

DT = 0.033


@pytest.fixture(scope="module")
def exp2():
    return load_scenario("paper-exp2").world


def sample_in(geom, n, rng, near_boundary=0.0):
    """``n`` points in ``geom``; with ``near_boundary`` > 0, within that distance of its edge."""
    xmin, ymin, xmax, ymax = geom.bounds
    out = []
    while len(out) < n:
        p = rng.uniform([xmin, ymin], [xmax, ymax], size=(4 * n, 2))
        pts = shapely.points(p)
        ok = shapely.contains(geom, pts)
        if near_boundary:
            ok &= shapely.distance(geom.boundary, pts) < near_boundary
        out.extend(p[ok])
    return np.array(out[:n])


def rabbits_near_edges(world, n, rng, band=0.02):
    domains = [d for d in world.domains if d.species == "rabbit"]
    pts, acc = [], []
    for d in domains:
        pts.append(sample_in(d.geometry, n, rng, near_boundary=band))
        acc.append(np.full(n, d.index))
    return np.concatenate(pts), np.concatenate(acc)


def all_barriers(flt, positions):
    """Every barrier value of every robot, (n, K) with NaN padding."""
    out = np.full((flt.n, flt.width), np.nan)
    for idx, barriers in flt.groups:
        for j, b in enumerate(barriers):
            out[idx, j] = b.value(positions[idx])
    return out


def test_safe_nominal_passes_unchanged(exp2):
    flt = SafetyFilter(exp2, np.array([0, 1, 2]), FilterConfig(), DT)
    p = np.array([[-1.3, 0.0], [1.3, 0.2], [0.0, 0.0]])
    u_hat = np.array([[0.01, 0.02], [-0.03, 0.01], [0.1, -0.1]])
    out = flt(p, u_hat)
    np.testing.assert_array_equal(out.u, u_hat)
    assert not out.intervened.any()


def test_speed_limit_is_inside_the_filter(exp2):
    flt = SafetyFilter(exp2, np.array([2]), FilterConfig(speed_limit=0.2), DT)
    out = flt(np.array([[0.0, 0.0]]), np.array([[3.0, 4.0]]))
    np.testing.assert_allclose(out.u, [[0.12, 0.16]], atol=1e-12)
    assert out.intervened.all()
    assert out.speed_limited.all() and not out.barrier_active.any()


def test_the_active_set_says_which_constraint_changed_the_input(exp2):
    """A rabbit on the right ground region's line edge, pushed into the water."""
    # (1.2, -0.5) lies on x + y = 0.7, the right region's line edge (its barrier h = 0)
    p = np.array([[1.2, -0.5], [1.2, -0.5], [-1.3, 0.0]])
    into_water = np.array([[-0.01, -0.01], [-3.0, -3.0], [0.01, 0.0]])
    flt = SafetyFilter(exp2, np.array([1, 1, 0]), FilterConfig(), DT)
    out = flt(p, into_water)
    assert out.intervened.tolist() == [True, True, False]
    assert out.barrier_active.tolist() == [True, True, False]
    assert out.speed_limited.tolist() == [False, False, False]  # slid along the edge, slower
    # along the edge at more than the limit: both the barrier and the speed limit are active
    fast = flt(p, np.array([[-3.0, 2.0], [-3.0, 2.0], [0.0, 0.0]]))
    assert fast.barrier_active.tolist() == fast.speed_limited.tolist() == [True, True, False]


def test_collision_rows_count_as_barriers(exp2):
    flt = SafetyFilter(exp2, np.array([2, 2]), FilterConfig(collisions=True), DT)
    p = np.array([[0.0, 0.0], [0.175, 0.0]])
    out = flt(p, np.array([[0.1, 0.0], [-0.1, 0.0]]))  # towards each other, under the limit
    assert out.barrier_active.all() and not out.speed_limited.any()
    fast = flt(p, np.array([[0.0, 5.0], [0.0, -5.0]]))  # apart-ish, far over the limit
    assert fast.speed_limited.all()


def test_a_disabled_filter_only_limits_speed(exp2):
    flt = SafetyFilter(exp2, np.array([1, 2]), FilterConfig(enabled=False), DT)
    out = flt(np.array([[1.2, -0.5], [0.0, 0.0]]), np.array([[-0.01, -0.01], [3.0, 4.0]]))
    assert out.speed_limited.tolist() == [False, True] and not out.barrier_active.any()


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), speed=st.floats(0.05, 20.0))
def test_one_step_never_leaves_the_safe_set(exp2, seed, speed):
    """From states on or near the boundary, any nominal input: h >= 0 after the Euler step."""
    rng = np.random.default_rng(seed)
    p, acc = rabbits_near_edges(exp2, 40, rng, band=0.01)
    flt = SafetyFilter(exp2, acc, FilterConfig(), DT)
    angle = rng.uniform(0, 2 * np.pi, len(p))
    u_hat = speed * np.column_stack([np.cos(angle), np.sin(angle)])
    out = flt(p, u_hat)
    after = all_barriers(flt, p + DT * out.u)
    assert np.nanmin(after) >= 0.0
    assert np.all(np.linalg.norm(out.u, axis=1) <= 0.2 + 1e-12)


@pytest.mark.parametrize("combine", ["each", "min"])
def test_closed_loop_pull_outwards_keeps_every_rabbit_on_ground(exp2, combine):
    """Hundreds of rabbits pulled hard towards targets in the water, for 600 steps."""
    rng = np.random.default_rng(7)
    p, acc = rabbits_near_edges(exp2, 100, rng, band=0.3)
    target = np.where(acc[:, None] == 0, [[0.2, 0.0]], [[-1.0, -0.9]])
    flt = SafetyFilter(exp2, acc, FilterConfig(combine=combine), DT)
    worst = np.inf
    for _ in range(600):
        out = flt(p, 5.0 * (target - p))
        p = p + DT * out.u
        worst = min(worst, float(np.nanmin(all_barriers(flt, p))))
        assert not out.fallback.any()
    assert worst >= 0.0
    for d in {0, 1}:
        geom = exp2.domains[d].geometry
        dist = shapely.distance(geom, shapely.points(p[acc == d]))
        assert dist.max() <= exp2.locate_tolerance


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_filter_is_the_closest_safe_input(exp2, seed):
    """Against DAQP on the same rows, the speed disc replaced by its tangent at the answer.

    For a convex problem, ``u*`` is optimal iff it is optimal once the disc is replaced by its
    tangent half-plane at ``u*`` (or dropped, if ``|u*| < v``): the KKT conditions are the same.
    """
    rng = np.random.default_rng(seed)
    p, acc = rabbits_near_edges(exp2, 3, rng, band=0.01)
    flt = SafetyFilter(exp2, acc, FilterConfig(), DT)
    u_hat = rng.normal(scale=0.5, size=p.shape)
    qp, _ = flt.build(p, u_hat)
    out = flt(p, u_hat)
    for i in range(len(p)):
        rows = qp.mask[i]
        G, lower = qp.A[i][rows], qp.b[i][rows]
        speed = np.linalg.norm(out.u[i])
        assert speed <= 0.2 + 1e-12
        assert np.all(G @ out.u[i] >= lower - 1e-10)
        if speed > 0.2 - 1e-9:
            G = np.vstack([G, -out.u[i] / speed])
            lower = np.append(lower, -0.2)
        ref = solve_qp(build_qp(2 * np.eye(2), -2 * u_hat[i], G, lower, None))
        np.testing.assert_allclose(out.u[i], ref, atol=1e-8)


def test_min_combination_is_the_papers_h(exp2):
    d = exp2.domains[1]
    parts = [TerrainBarrier(c) for c in d.constraints]
    m = MinBarrier(parts)
    pts = np.array([[1.3, 0.5], [0.9, 0.9], [1.5, -0.7]])
    expected = np.minimum(pts[:, 0] + pts[:, 1] ** 2 - 1, pts[:, 0] + pts[:, 1] - 0.7)
    np.testing.assert_allclose(m.value(pts), expected)


def test_terrain_barrier_gradient_is_exact():
    b = TerrainBarrier(
        load_scenario("paper-exp2").world.domains[0].constraints[0]  # 2x^2 - y^2 - 1
    )
    p = np.array([[-1.2, 0.3]])
    np.testing.assert_allclose(b.gradient(p), [[4 * -1.2, -2 * 0.3]])
    np.testing.assert_allclose(b.curvature(p), [2.0])  # Hessian diag(4, -2)


def test_walls_close_the_right_ground_region(exp2):
    """The right region's inequalities alone extend above y = 1; the wall stops the robot."""
    flt = SafetyFilter(exp2, np.array([1]), FilterConfig(), DT)
    p = np.array([[0.2, 0.99]])  # on ground.2, near the top edge of the arena
    for _ in range(200):
        p = p + DT * flt(p, np.array([[-0.5, 5.0]])).u
    assert p[0, 1] <= 1.0
    no_walls = SafetyFilter(exp2, np.array([1]), FilterConfig(walls=False), DT)
    q = np.array([[0.2, 0.99]])
    for _ in range(200):
        q = q + DT * no_walls(q, np.array([[-0.5, 5.0]])).u
    assert q[0, 1] > 1.0  # without walls the robot leaves the arena through the top


def test_turtles_get_walls_and_speed_limit(exp2):
    flt = SafetyFilter(exp2, np.array([2]), FilterConfig(), DT)
    p = np.array([[1.55, 0.0]])
    for _ in range(100):
        out = flt(p, np.array([[10.0, 0.0]]))
        assert np.linalg.norm(out.u) <= 0.2 + 1e-12
        p = p + DT * out.u
    assert p[0, 0] <= 1.6


def wavy_world():
    ground = TerrainSpec("ground", regions=((parse_inequality("y - 0.3*sin(3*x) >= 0"),),))
    water = TerrainSpec("water", rest=True)
    return build_world(
        [ground, water],
        [Species("rabbit", ("ground",))],
        Gaussian([0.0, 0.0], [[0.3, 0.0], [0.0, 0.3]]),
    )


def test_non_quadratic_barrier_is_kept_by_the_step_check():
    world = wavy_world()
    rng = np.random.default_rng(3)
    p = sample_in(world.domains[0].geometry, 200, rng, near_boundary=0.05)
    flt = SafetyFilter(world, np.zeros(len(p), dtype=np.intp), FilterConfig(), DT)
    assert not flt.exact
    for _ in range(300):
        out = flt(p, np.column_stack([rng.normal(size=len(p)), -5.0 * np.ones(len(p))]))
        p = p + DT * out.u
        assert np.nanmin(all_barriers(flt, p)) >= 0.0


def test_infeasible_qp_raises_with_the_problem_or_holds():
    """A robot far outside its region cannot get back at 0.2 m/s as fast as alpha demands."""
    ground = TerrainSpec("ground", regions=((parse_inequality("-(x - 0.5)**2 + 0.25 >= 0"),),))
    world = build_world(
        [ground, TerrainSpec("water", rest=True)],
        [Species("rabbit", ("ground",))],
        Gaussian([0.0, 0.0], [[0.3, 0.0], [0.0, 0.3]]),
    )
    inside = np.array([[0.5, 0.0]])
    outside = np.array([[1.5, 0.0]])  # h = -0.75: the row asks for -2 u_x >= 42
    strict = SafetyFilter(world, np.array([0]), FilterConfig(on_infeasible="raise"), DT)
    assert not strict(inside, np.array([[1.0, 0.0]])).fallback.any()
    with pytest.raises(SafetyFilterError, match=r"infeasible for robot\(s\) \[0\]") as info:
        strict(outside, np.array([[0.0, 0.0]]))
    assert info.value.problem is not None and info.value.problem.n == 1
    hold = SafetyFilter(world, np.array([0]), FilterConfig(on_infeasible="hold"), DT)
    out = hold(outside, np.array([[0.0, 0.0]]))
    assert out.fallback.all() and np.all(out.u == 0.0)


def test_domain_without_closed_form_barrier_gets_a_synthesised_one():
    # Two touching regions next to a 'rest' terrain: no smooth description of their union.
    ground = TerrainSpec(
        "ground",
        regions=(
            (parse_inequality("x >= 0"), parse_inequality("y >= 0")),
            (parse_inequality("x >= 0"), parse_inequality("y < 0"), parse_inequality("x < 1")),
        ),
    )
    world = build_world(
        [ground, TerrainSpec("water", rest=True)],
        [Species("rabbit", ("ground",))],
        Gaussian([0.0, 0.0], [[0.3, 0.0], [0.0, 0.3]]),
    )
    assert world.domains[0].constraints is None
    flt = SafetyFilter(world, np.zeros(50, dtype=np.intp), FilterConfig(), DT)
    report = flt.synthesised[0]
    # The L-shaped domain has a reflex corner at (1, 0): smoothing spills over it.
    assert 0 < report.margin < 0.02 and report.worst_outside < 0
    rng = np.random.default_rng(0)
    p = sample_in(world.domains[0].geometry, 50, rng, near_boundary=0.05)
    p = p[flt.barrier_values(p) > 0][:50]
    flt = SafetyFilter(world, np.zeros(len(p), dtype=np.intp), FilterConfig(), DT)
    for _ in range(300):
        p = p + DT * flt(p, 5.0 * (np.array([[0.5, -0.9]]) - p) + [[-3.0, 0.0]]).u
    dist = shapely.distance(world.domains[0].geometry, shapely.points(p))
    assert dist.max() == 0.0


def test_walls_helper():
    from terracover import Arena

    ws = walls(Arena())
    vals = np.array([w.value(np.array([[0.0, 0.0]]))[0] for w in ws])
    np.testing.assert_allclose(vals, [1.6, 1.6, 1.0, 1.0])
