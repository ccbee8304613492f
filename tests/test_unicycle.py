"""Unicycle robots (the Robotarium's): bodies stay on their terrain and never collide."""

from __future__ import annotations

import dataclasses
from functools import lru_cache

import numpy as np
import pytest
import shapely

from terracover import FilterConfig, PlacementError, load_scenario, simulate_world
from terracover.dynamics import Unicycle


@lru_cache
def scenario(name):
    """One world per scenario, so that its synthesised barriers are built once."""
    return load_scenario(name)


def test_uniform_scaling_keeps_the_direction():
    uni = Unicycle()
    pose = np.array([[0.0, 0.0, 0.3]])
    u = np.array([[5.0, 3.0]])  # far over both limits
    vw = uni.commands(pose, u)
    v, w = vw[0]
    assert abs(v) <= uni.max_linear + 1e-12 and abs(w) <= uni.max_angular + 1e-12
    # The look-ahead point's velocity under (v, w) is parallel to u.
    c, s = np.cos(0.3), np.sin(0.3)
    zdot = v * np.array([c, s]) + w * uni.lookahead * np.array([-s, c])
    assert abs(zdot[0] * u[0, 1] - zdot[1] * u[0, 0]) < 1e-12 and zdot @ u[0] > 0


def test_arc_integration_matches_fine_euler():
    uni = Unicycle()
    pose = np.array([[0.1, -0.2, 1.0]])
    u = np.array([[0.1, 0.15]])
    exact = uni.step(pose, u, 0.033)
    vw = uni.commands(pose, u)
    fine = pose.copy()
    for _ in range(10_000):
        th = fine[0, 2]
        fine = fine + 0.033 / 10_000 * np.array(
            [[vw[0, 0] * np.cos(th), vw[0, 0] * np.sin(th), vw[0, 1]]]
        )
    np.testing.assert_allclose(exact, fine, atol=1e-7)


def body_clearance(world, access, poses):
    """Each rabbit's smallest signed distance (m) of its centre inside its terrain over the run."""
    out = {}
    for i in range(poses.shape[1]):
        d = world.domains[int(access[i])]
        if d.constraints == ():
            continue
        c = shapely.points(poses[:, i, :2])
        dist = shapely.distance(d.geometry.boundary, c)
        out[i] = float(np.where(shapely.contains(d.geometry, c), dist, -dist).min())
    return out


@pytest.fixture(scope="module", params=["paper-exp1", "paper-exp2"])
def unicycle_run(request):
    sc = scenario(request.param)
    p = sc.positions
    heading = np.arctan2(-p[:, 1], -p[:, 0])  # facing the arena's centre
    result = simulate_world(
        sc.world,
        sc.species_of_team,
        p,
        gain=sc.gains,
        config=dataclasses.replace(sc.simulation, steps=400, record_both=False),
        filter_config=dataclasses.replace(sc.filter, collisions=True),
        dynamics=Unicycle(),
        headings=heading,
    )
    return sc, result


def test_unicycle_bodies_stay_on_ground(unicycle_run):
    sc, result = unicycle_run
    uni = result.dynamics
    clear = body_clearance(sc.world, result.access, result.poses)
    assert min(clear.values()) >= uni.body_radius
    a = sc.world.arena
    xy = result.poses[..., :2]
    r = uni.body_radius
    assert xy[..., 0].min() >= a.xmin + r and xy[..., 0].max() <= a.xmax - r
    assert xy[..., 1].min() >= a.ymin + r and xy[..., 1].max() <= a.ymax - r
    assert np.all(result.h >= 0.0)


def test_unicycles_never_collide(unicycle_run):
    _, result = unicycle_run
    z = result.positions
    d = np.linalg.norm(z[:, :, None] - z[:, None, :], axis=-1) + 9 * np.eye(result.n)
    assert d.min() >= 0.17
    cost = result.cost[result.definition]
    assert cost[-1] < 0.6 * cost[0]


def test_start_inside_the_margin_is_refused():
    sc = scenario("paper-exp2")
    with pytest.raises(PlacementError, match=r"robot 8 .* starts outside its safe set"):
        simulate_world(
            sc.world,
            sc.species_of_team,
            sc.positions,
            config=dataclasses.replace(sc.simulation, steps=1),
            filter_config=FilterConfig(),
            dynamics=Unicycle(),
        )
