"""The online Controller: poses in, safe commands out; the simulator is only a loop around it."""

from __future__ import annotations

import dataclasses
from functools import lru_cache

import numpy as np
import pytest
import shapely

import terracover
from terracover import (
    ArgumentError,
    Command,
    Controller,
    FilterConfig,
    PlacementError,
    SingleIntegrator,
    Unicycle,
    load_scenario,
    simulate,
    simulate_world,
)
from terracover.control.coverage import coverage_input


@lru_cache
def scenario(name):
    """One world per scenario, so that its synthesised barriers are built once."""
    return load_scenario(name)


def controller(sc, poses=None, **kwargs):
    """A controller of the scenario's team, its settings taken from the scenario."""
    sim = sc.simulation
    settings = dict(
        gain=sc.gains,
        filter_config=sc.filter,
        dynamics=sc.dynamics,
        dt=sim.dt,
        definition=sim.definition,
        backend=sim.backend,
        partition_options=sim.partition_options(),
    )
    settings.update(kwargs)
    if poses is None:
        poses = start(sc, settings["dynamics"])
    return Controller(sc.world, sc.species_of_team, poses, **settings)


def start(sc, dynamics=None):
    dynamics = sc.dynamics if dynamics is None else dynamics
    if isinstance(dynamics, Unicycle):
        return np.column_stack([sc.positions, sc.headings])
    return sc.positions.copy()


def arc(poses, v, w, dt):
    """Poses after ``dt`` at linear speed ``v`` and turn rate ``w``: the exact circular arc."""
    x, y, th = poses.T
    th1 = th + w * dt
    turning = np.abs(w * dt) > 1e-9
    r = np.divide(v, w, out=np.zeros_like(v), where=turning)
    dx = np.where(turning, r * (np.sin(th1) - np.sin(th)), v * dt * np.cos(th))
    dy = np.where(turning, -r * (np.cos(th1) - np.cos(th)), v * dt * np.sin(th))
    return np.column_stack([x + dx, y + dy, (th1 + np.pi) % (2 * np.pi) - np.pi])


def own_loop(sc, config, integrate):
    """Drive a Controller in a plain loop with the caller's integrator; stop as simulate does."""
    ctrl = controller(sc, definition=config.definition)
    state = start(sc)
    points, us, hs = [], [], []
    for step in range(config.steps + 1):
        cmd = ctrl.step(state)
        points.append(cmd.positions)
        hs.append(cmd.h)
        gap = np.linalg.norm(cmd.positions - cmd.partition.centroid, axis=1).max()
        if gap < config.tolerance or step == config.steps:
            break
        us.append(cmd.velocity)
        state = integrate(state, cmd)
    return np.array(points), np.array(us), np.array(hs), cmd


def run_simulate(sc, config):
    return simulate_world(
        sc.world,
        sc.species_of_team,
        sc.positions,
        gain=sc.gains,
        config=config,
        filter_config=sc.filter,
        dynamics=sc.dynamics,
        headings=sc.headings,
    )


def test_plain_euler_loop_reproduces_simulate_on_paper_exp2():
    sc = scenario("paper-exp2")
    config = dataclasses.replace(sc.simulation, record_both=False)
    result = run_simulate(sc, config)
    dt = config.dt
    points, us, hs, last = own_loop(sc, config, lambda p, cmd: p + dt * cmd.velocity)
    assert result.converged and len(us) == result.steps
    np.testing.assert_allclose(points, result.positions, rtol=0, atol=1e-9)
    np.testing.assert_allclose(us, result.u, rtol=0, atol=1e-9)
    np.testing.assert_allclose(hs, result.h, rtol=0, atol=1e-9)
    assert last.partition.total_cost == pytest.approx(result.final_cost, abs=1e-12)
    assert last.linear is None and last.angular is None


def test_own_arc_integration_of_wheel_commands_reproduces_simulate_on_robotarium():
    sc = scenario("paper-exp2-robotarium")
    assert isinstance(sc.dynamics, Unicycle)
    config = dataclasses.replace(sc.simulation, steps=150, record_both=False)
    result = run_simulate(sc, config)
    dt = config.dt
    poses = []

    def integrate(state, cmd):
        poses.append(state)
        return arc(state, cmd.linear, cmd.angular, dt)

    points, us, _, _ = own_loop(sc, config, integrate)
    assert len(us) == result.steps == 150
    np.testing.assert_allclose(points, result.positions, rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.array(poses), result.poses[:-1], rtol=0, atol=1e-9)
    np.testing.assert_allclose(us, result.u, rtol=0, atol=1e-9)


def test_command_is_the_filtered_coverage_input_of_its_partition():
    sc = scenario("paper-exp2")
    ctrl = controller(sc)
    p = sc.positions + 0.01
    cmd = ctrl.step(p)
    assert isinstance(cmd, Command) and cmd.n == 10
    np.testing.assert_array_equal(cmd.positions, p)
    np.testing.assert_array_equal(cmd.partition.positions, p)
    np.testing.assert_array_equal(cmd.nominal, coverage_input(cmd.partition, ctrl.gain))
    out = ctrl.filter(p, cmd.nominal)
    np.testing.assert_array_equal(cmd.velocity, out.u)
    np.testing.assert_array_equal(cmd.h, out.h)
    for name in ("intervened", "fallback", "corrected"):
        assert getattr(cmd, name).dtype == bool and getattr(cmd, name).shape == (10,)
    assert np.all(np.linalg.norm(cmd.velocity, axis=1) <= sc.filter.speed_limit + 1e-12)
    with pytest.raises(dataclasses.FrozenInstanceError):
        cmd.velocity = cmd.nominal  # type: ignore[misc]


def test_command_owns_its_arrays_and_caches_persist():
    sc = scenario("paper-exp2")
    ctrl = controller(sc)
    partitioner, flt = ctrl.partitioner, ctrl.filter
    p = sc.positions.copy()
    cmd = ctrl.step(p)
    p[:] = 0.0  # the caller reuses its buffer
    np.testing.assert_array_equal(cmd.positions, sc.positions)
    ctrl.step(sc.positions)
    assert ctrl.partitioner is partitioner and ctrl.filter is flt


def test_unicycle_margin_is_raised_and_commands_respect_the_limits():
    sc = scenario("paper-exp2-robotarium")
    slow = Unicycle(max_linear=0.05, max_angular=0.4)
    ctrl = controller(sc, dynamics=slow)
    assert ctrl.filter_config.margin == pytest.approx(slow.margin)
    assert sc.filter.margin < slow.margin  # raised, as simulate does
    state = start(sc, slow)
    scaled = False
    for _ in range(30):
        cmd = ctrl.step(state)
        v, w = cmd.linear, cmd.angular
        assert v is not None and w is not None and v.shape == w.shape == (10,)
        assert np.all(np.abs(v) <= slow.max_linear + 1e-12)
        assert np.all(np.abs(w) <= slow.max_angular + 1e-12)
        # Uniform scaling: the look-ahead point moves along the safe velocity, never against it.
        c, s = np.cos(state[:, 2]), np.sin(state[:, 2])
        zdot = v[:, None] * np.column_stack([c, s]) + (w * slow.lookahead)[
            :, None
        ] * np.column_stack([-s, c])
        u = cmd.velocity
        assert np.all(np.abs(zdot[:, 0] * u[:, 1] - zdot[:, 1] * u[:, 0]) <= 1e-12)
        assert np.all(np.einsum("ij,ij->i", zdot, u) >= -1e-15)
        scaled |= bool(np.any(np.linalg.norm(zdot - u, axis=1) > 1e-9))
        state = slow.step(state, cmd.velocity, ctrl.dt)
    assert scaled  # the limits did bind


def test_rabbit_moved_into_the_water_is_refused_naming_it():
    sc = scenario("paper-exp2")
    ctrl = controller(sc)
    p = sc.positions.copy()
    p[4] = [0.0, 0.0]  # water: rabbits cannot swim
    with pytest.raises(PlacementError, match=r"robot 4 \(rabbit\) has left its accessible") as info:
        ctrl.step(p)
    assert info.value.robot == 4
    # Even where the filter would rather fail than steer back from so deep outside.
    strict = controller(sc, filter_config=dataclasses.replace(sc.filter, on_infeasible="raise"))
    with pytest.raises(PlacementError) as info:
        strict.step(p)
    assert info.value.robot == 4


def test_rabbit_moved_to_the_other_ground_region_is_refused():
    sc = scenario("paper-exp2")
    ctrl = controller(sc)
    p = sc.positions.copy()
    p[0] = sc.positions[3]  # ground, but not the region it started on
    with pytest.raises(PlacementError, match="robot 0") as info:
        ctrl.step(p)
    assert info.value.robot == 0


def test_placement_tolerance_is_the_worlds_locate_tolerance():
    sc = scenario("paper-exp2")
    world = sc.world
    ctrl = controller(sc)
    geom = world.domains[int(ctrl.access[1])].geometry
    here = shapely.points(sc.positions[1])
    edge = np.array(shapely.get_coordinates(shapely.shortest_line(geom.boundary, here))[0])
    outward = (edge - sc.positions[1]) / np.linalg.norm(edge - sc.positions[1])
    tol = world.locate_tolerance
    p = sc.positions.copy()
    p[1] = edge + 0.5 * tol * outward  # on the boundary, within the tolerance
    cmd = ctrl.step(p)
    assert cmd.h[1] < 0.0  # outside the safe set, but not an error: the filter steers it back
    assert cmd.velocity[1] @ outward < 0.0
    p[1] = edge + 1e-3 * outward
    with pytest.raises(PlacementError, match="robot 1") as info:
        ctrl.step(p)
    assert info.value.robot == 1


def test_turtle_in_the_water_is_fine_and_outside_the_arena_is_not_even_without_walls():
    sc = scenario("paper-exp2")
    no_walls = dataclasses.replace(sc.filter, walls=False)
    ctrl = controller(sc, filter_config=no_walls)
    p = sc.positions.copy()
    p[6] = [0.0, 0.0]  # turtles swim
    assert np.isinf(ctrl.step(p).h[6])  # the whole arena, no walls: no barrier at all
    p[6] = [0.0, 1.2]
    with pytest.raises(PlacementError, match="robot 6") as info:
        ctrl.step(p)
    assert info.value.robot == 6


@pytest.mark.parametrize(
    "poses, match",
    [
        (np.zeros((10, 3)), r"shape \(10, 2\)"),
        (np.zeros((9, 2)), r"shape \(10, 2\)"),
        (np.zeros(20), r"shape \(10, 2\)"),
        (np.zeros((10, 2, 1)), r"shape \(10, 2\)"),
        ([["a", "b"]] * 10, "numeric"),
        ([[0.0, 0.0]] * 9 + [[0.0]], "numeric"),
    ],
)
def test_poses_of_the_wrong_shape_are_argument_errors(poses, match):
    ctrl = controller(scenario("paper-exp2"))
    with pytest.raises(ArgumentError, match=match):
        ctrl.step(poses)


def test_poses_that_are_not_finite_are_argument_errors():
    sc = scenario("paper-exp2")
    ctrl = controller(sc)
    for bad in (np.nan, np.inf):
        p = sc.positions.copy()
        p[3, 1] = bad
        with pytest.raises(ArgumentError, match=r"poses\[3\] is not finite"):
            ctrl.step(p)
    far = sc.positions + 1e6  # finite, but a frame mix-up: every robot far outside the arena
    with pytest.raises(PlacementError, match="robot 0"):
        ctrl.step(far)


def test_unicycle_poses_need_a_heading():
    sc = scenario("paper-exp2-robotarium")
    ctrl = controller(sc)
    with pytest.raises(ArgumentError, match=r"shape \(10, 3\), one row \(x, y, theta\)"):
        ctrl.step(sc.positions)
    with pytest.raises(ArgumentError, match=r"shape \(n, 3\)"):
        controller(sc, poses=sc.positions)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"dt": 0.0}, "dt must be"),
        ({"dt": True}, "dt must be"),
        ({"definition": "voronoi"}, "unknown partition definition"),
        ({"backend": "mesh"}, "unknown partition backend"),
        ({"partition_options": {"shap": (10, 10)}}, r"unknown partition option .shap."),
        ({"gain": [1.0, 2.0]}, "one per robot"),
        ({"gain": -1.0}, "gain of robot 0"),
        ({"dynamics": "unicycle"}, "dynamics must be"),
        ({"filter_config": {"margin": 0.1}}, "filter_config must be"),
    ],
)
def test_bad_settings_are_argument_errors(kwargs, match):
    with pytest.raises(ArgumentError, match=match):
        controller(scenario("paper-exp2"), **kwargs)


def test_species_count_and_start_are_checked():
    sc = scenario("paper-exp2")
    with pytest.raises(ArgumentError, match="9 species for 10 robots"):
        Controller(sc.world, sc.species_of_team[:9], sc.positions)
    p = sc.positions.copy()
    p[2] = [0.0, 0.0]
    with pytest.raises(PlacementError, match="robot 2") as info:
        Controller(sc.world, sc.species_of_team, p)
    assert info.value.robot == 2
    # Unicycles' default headings put robot 8's look-ahead point inside the margin.
    with pytest.raises(PlacementError, match=r"robot 8 .* starts outside its safe set"):
        Controller(
            sc.world,
            sc.species_of_team,
            np.column_stack([sc.positions, np.zeros(10)]),
            filter_config=FilterConfig(),
            dynamics=Unicycle(),
        )


def test_grid_backend_and_defaults():
    sc = scenario("paper-exp2")
    ctrl = Controller(
        sc.world, sc.species_of_team, sc.positions, backend="grid", definition="paper"
    )
    assert isinstance(ctrl.dynamics, SingleIntegrator) and ctrl.dt == 0.033
    cmd = ctrl.step(sc.positions)
    assert cmd.partition.backend == "grid" and cmd.partition.definition == "paper"
    np.testing.assert_array_equal(ctrl.gain, np.ones(10))


def test_exported_at_the_top_and_from_control():
    from terracover import control

    for name in ("Controller", "Command", "FilterConfig", "SafetyFilter", "Cubic", "Linear"):
        assert name in control.__all__ and getattr(control, name) is not None
    for name in ("Controller", "Command", "SingleIntegrator", "Unicycle"):
        assert name in terracover.__all__
    assert terracover.Controller is control.Controller


def test_controller_of_a_scenario_in_a_plain_loop_reproduces_the_front_door():
    """`Controller(scenario)` and `simulate(scenario)`: one loop body, the same numbers."""
    sc = scenario("paper-exp2").with_settings({"simulation.record_both": False})
    result = simulate(sc)
    ctrl = Controller(sc)
    p, points = sc.start_poses, []
    for _ in range(result.steps):
        cmd = ctrl.step(p)
        points.append(cmd.positions)
        p = p + sc.simulation.dt * cmd.velocity  # the caller's own Euler step
    points.append(p)
    assert result.steps == 241
    np.testing.assert_allclose(np.array(points), result.positions, rtol=0, atol=1e-9)


def test_controller_of_a_scenario_takes_nothing_else():
    sc = scenario("paper-exp2")
    with pytest.raises(ArgumentError, match=r"takes gain from the scenario"):
        Controller(sc, gain=2.0)
    with pytest.raises(ArgumentError, match=r"takes a World .* or a Scenario, got str"):
        Controller("paper-exp2")
