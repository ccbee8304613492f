"""The bridge and the simulated team, live, on paper-exp2 (issue 14's tests).

Everything runs in real time: the simulated team integrates the commands at the bridge's rate,
so what the bridge sees is what a real team would give it. Tolerances are documented in
docs/ros2.md ("What the tests check").
"""

from __future__ import annotations

import math
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import shapely

import terracover as tc

Harness = Any
SRC = Path(__file__).resolve().parents[2] / "src"

SECONDS = 20.0
RATE = 30.0
#: The live loop's cost drop may fall short of simulate's by this fraction of it: the bridge
#: acts on poses up to a period old and the two processes' clocks are not in phase.
TOLERANCE = 0.05
#: Time the bridge's own ticks may add to "stale + one period" on a loaded machine (751 ms
#: seen at a load average of 9 on 2 cores, 0.22 s over): a tick runs late, it is not lost.
SLACK = 0.5
#: What a loaded machine (a load average of 8-11 on 2 cores) may add on the way to the robot.
LOADED = 1.0


@pytest.fixture(scope="module")
def scenario() -> tc.Scenario:
    return tc.load_scenario("paper-exp2")


def _running(ros: Harness, n: int, timeout: float = 30.0) -> None:
    """Wait until the bridge commands every robot (all poses heard)."""
    ok = ros.wait_for(lambda: bool(ros.status) and not ros.status[-1]["held"], timeout)
    if not ok:
        for p in ros.procs:
            p.send_signal(signal.SIGINT)
            print(p.communicate(timeout=10)[1], file=sys.stderr)
        pytest.fail(f"the bridge never commanded all {n} robots")


def _rabbits_on_ground(ros: Harness, scenario: tc.Scenario) -> None:
    world = scenario.world
    access = scenario.locate_team()
    tol = world.locate_tolerance
    worst = 0.0
    for i, robot in enumerate(scenario.team):
        track = np.array([(x, y) for _, x, y in ros.truth[i]])
        assert len(track) > 10, f"no true poses of robot {i}"
        dist = shapely.distance(world.domains[int(access[i])].geometry, shapely.points(track))
        if robot.species == "rabbit":
            worst = max(worst, float(dist.max()))
        assert dist.max() <= tol, f"robot {i} ({robot.species}) left its domain by {dist.max()}"
    assert worst <= tol


def _closed_loop(ros: Harness, scenario: tc.Scenario, *sim_args: str) -> tuple[float, float]:
    """Run sim + bridge for SECONDS; the live cost drop, and simulate's over the same time."""
    ros.listen(len(scenario.team), truth=True)
    ros.spawn("ros2-sim", "paper-exp2", "--rate", str(RATE), *sim_args)
    ros.spawn("ros2", "paper-exp2", "--rate", str(RATE))
    _running(ros, len(scenario.team))
    # From the first tick that moved anyone (robots whose first pose is late are held a tick).
    n = len(scenario.team)
    start = next(s for s in ros.status if len(s["held"]) < n)
    ros.wait_for(lambda: ros.status[-1]["time"] - start["time"] >= SECONDS, SECONDS + 20)
    end = ros.status[-1]
    assert end["time"] - start["time"] >= SECONDS
    held = [s for s in ros.status if s["time"] > start["time"] + 1.0 and s["held"]]
    steps = round((end["time"] - start["time"]) * RATE)
    ref = tc.simulate(scenario, steps=steps, dt=1.0 / RATE)
    live = float(ref.cost["capable"][0]) - end["cost"]  # both from the scenario's start
    assert not held, f"robots held during the run: {held[0]['held']}"
    return live, float(ref.cost["capable"][0] - ref.cost["capable"][-1])


def test_closed_loop_matches_simulate(ros: Harness, scenario: tc.Scenario) -> None:
    live, ref = _closed_loop(ros, scenario)
    print(f"cost drop over {SECONDS:g} s: live {live:.6f}, simulate {ref:.6f}")
    assert live >= ref - TOLERANCE * abs(ref)
    _rabbits_on_ground(ros, scenario)


def test_noise_latency_drops_keep_terrain(ros: Harness, scenario: tc.Scenario) -> None:
    live, ref = _closed_loop(
        ros, scenario, "--noise", "0.005", "--latency", "0.05", "--drop", "0.1"
    )
    print(f"cost drop with noise, 50 ms and 10% drops: live {live:.6f}, simulate {ref:.6f}")
    assert live > 0.5 * ref  # it still covers; the exact amount is not the point here
    _rabbits_on_ground(ros, scenario)


def test_stale_robot_is_stopped_others_go_on(ros, fake_team, scenario) -> None:  # type: ignore[no-untyped-def]
    n, muted = len(scenario.team), 3
    team = fake_team(ros, [tuple(p) for p in scenario.positions])
    ros.listen(n)
    ros.spawn("ros2", "paper-exp2", "--rate", str(RATE), "--stale", "0.5")
    assert ros.wait_for(lambda: bool(ros.status) and not ros.status[-1]["held"], 30, team)
    ros.spin(1.0, team)
    team.muted.add(muted)
    ros.spin(0.05, team)
    last_pose = team.last_sent[muted]
    ros.spin(1.5, team)
    zeros = [t for t, vx, vy in ros.cmds[muted] if t > last_pose and vx == 0.0 and vy == 0.0]
    assert zeros, "the muted robot's command never became zero"
    assert any(muted in s["held"] for s in ros.status), "the bridge never held the muted robot"
    # The bridge's decision, on its own clock: the first tick that held the muted robot.
    sent = team.last_sent_wall[muted]
    held_at = next(s["time"] for s in ros.status if s["time"] > sent and muted in s["held"])
    decided = held_at - sent
    delay = zeros[0] - last_pose  # as the robot sees it, through the middleware
    print(f"held {decided * 1e3:.0f} ms, zero received {delay * 1e3:.0f} ms after the last pose")
    assert decided <= 0.5 + 1.0 / RATE + SLACK, decided
    assert delay <= 0.5 + 1.0 / RATE + LOADED, delay
    # it stays zero, and the others still get their (non-zero) commands
    assert all(vx == 0.0 and vy == 0.0 for t, vx, vy in ros.cmds[muted] if t > zeros[0])
    for i in range(n):
        if i != muted:
            t, vx, vy = ros.cmds[i][-1]
            assert t > zeros[0] and math.hypot(vx, vy) > 0.0, f"robot {i} stopped too"
    last = ros.status[-1]
    assert last["held"] == [muted]
    assert last["robots"][muted]["stale"] and last["robots"][muted]["reason"] == "stale"


def test_sigint_leaves_every_robot_at_zero(ros: Harness, scenario: tc.Scenario) -> None:
    n = len(scenario.team)
    ros.listen(n)
    ros.spawn("ros2-sim", "paper-exp2", "--rate", str(RATE))
    bridge = ros.spawn("ros2", "paper-exp2", "--rate", str(RATE))
    _running(ros, n)
    ros.spin(2.0)
    assert all(math.hypot(*ros.cmds[i][-1][1:]) > 0 for i in range(n) if ros.cmds[i])
    bridge.send_signal(signal.SIGINT)
    ros.wait_for(lambda: bridge.poll() is not None, 15)
    ros.spin(0.5)
    assert bridge.returncode == 0, bridge.communicate()[1]
    for i in range(n):
        _, vx, vy = ros.cmds[i][-1]
        assert (vx, vy) == (0.0, 0.0), f"robot {i}'s last command is {(vx, vy)}"


def test_rabbit_in_water_is_held_and_reported(ros, fake_team, scenario) -> None:  # type: ignore[no-untyped-def]
    n = len(scenario.team)
    poses = [tuple(p) for p in scenario.positions]
    poses[0] = (0.0, 0.0)  # water, and robot 0 is a rabbit
    team = fake_team(ros, poses)
    ros.listen(n)
    bridge = ros.spawn("ros2", "paper-exp2", "--rate", str(RATE))
    assert ros.wait_for(lambda: bool(ros.status) and ros.status[-1]["held"] == [0], 30, team)
    ros.spin(1.5, team)
    last = ros.status[-1]
    assert last["held"] == [0] and last["robots"][0]["reason"] == "outside"
    assert last["robots"][0]["species"] == "rabbit" and last["cost"] is not None
    assert all(math.hypot(*ros.cmds[0][k][1:]) == 0.0 for k in range(len(ros.cmds[0])))
    for i in range(1, n):
        assert math.hypot(*ros.cmds[i][-1][1:]) > 0.0, f"robot {i} stopped too"
    bridge.send_signal(signal.SIGINT)
    _, err = bridge.communicate(timeout=15)
    assert err.count("holding robot 0") == 1, err  # named once in the log


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["ros2", "no-such-scenario"], "no such file"),
        (["ros2", "paper-exp2", "--team", "WATER"], "rabbit"),
        (["ros2", "paper-exp2", "--namespace", "robot-{i}"], "namespace"),
        (["ros2-sim", "paper-exp2", "--drop", "1.5"], "--drop"),
    ],
)
def test_refused_before_any_topic(argv: list[str], needle: str, tmp_path) -> None:  # type: ignore[no-untyped-def]
    team = tmp_path / "team.csv"
    team.write_text("species,x,y\nrabbit,0.0,0.0\n")
    argv = [str(team) if a == "WATER" else a for a in argv]
    env = {"PYTHONPATH": str(SRC), "ROS_DOMAIN_ID": "99", "PATH": "/usr/bin:/bin"}
    out = subprocess.run(
        [sys.executable, "-m", "terracover.cli", *argv],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], out.stderr


def test_unicycles_get_the_controllers_linear_and_angular(ros, fake_team) -> None:  # type: ignore[no-untyped-def]
    """A unicycle team through the bridge: Twist linear.x, angular.z are Controller.step's."""
    from visualization_msgs.msg import MarkerArray

    scenario = tc.load_scenario("paper-exp2-robotarium")
    ctrl = tc.Controller(scenario.with_settings({"dt": 1.0 / RATE}))  # as the bridge builds it
    n = ctrl.n
    poses = ctrl.start.copy()
    poses[:, 2] += 0.7  # turned away from the start: every robot has to turn
    expected = ctrl.step(poses)
    assert expected.linear is not None and expected.angular is not None
    assert (np.abs(expected.angular) > 0.5).all() and (expected.linear < 0).any()
    team = fake_team(ros, [tuple(p) for p in poses])
    ros.listen(n)
    cells: list[Any] = []
    ros.node.create_subscription(MarkerArray, "/terracover/cells", cells.append, 10)
    ros.spawn("ros2", "paper-exp2-robotarium", "--rate", str(RATE))
    assert ros.wait_for(lambda: bool(ros.status) and not ros.status[-1]["held"], 30, team)
    ros.spin(1.5, team)
    for i in range(n):
        _, v, lateral = ros.cmds[i][-1]
        omega = ros.turns[i][-1]
        assert v == pytest.approx(expected.linear[i], abs=1e-9), i
        assert omega == pytest.approx(expected.angular[i], abs=1e-9), i
        assert lateral == 0.0
    last = ros.status[-1]["robots"]
    np.testing.assert_allclose(
        [r["command"] for r in last],
        np.column_stack([expected.linear, expected.angular]),
        atol=1e-9,
    )
    assert cells and len(cells[-1].markers) > n  # a DELETEALL, then at least a strip per cell


def test_stamped_poses_and_commands_close_the_loop(ros: Harness, scenario: tc.Scenario) -> None:
    """PoseStamped in, TwistStamped out (both read and written as bytes): the team moves."""
    n = len(scenario.team)
    stamped = ("--pose-type", "pose-stamped", "--cmd-type", "twist-stamped")
    ros.spawn("ros2-sim", "paper-exp2", "--rate", str(RATE), *stamped)
    ros.spawn("ros2", "paper-exp2", "--rate", str(RATE), *stamped)
    _running(ros, n)
    first = ros.status[-1]
    ros.wait_for(lambda: ros.status[-1]["time"] - first["time"] >= 3.0, 20)
    last = ros.status[-1]
    assert last["held"] == [] and last["time"] - first["time"] >= 3.0
    assert last["cost"] < first["cost"] - 0.01, (first["cost"], last["cost"])
    assert any(abs(v) > 0 for r in last["robots"] for v in r["command"])
