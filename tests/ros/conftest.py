"""Live ROS 2 tests: the nodes run as separate processes on the loopback, one domain per test.

Each test gets its own ``ROS_DOMAIN_ID`` (offset by the xdist worker), discovery limited to
this machine, and an in-process observer node (its own rclpy context) that listens to the
topics and can play a team by publishing poses itself.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

SRC = Path(__file__).resolve().parents[2] / "src"
_COUNTER = itertools.count()


def _domain() -> int:
    worker = os.environ.get("PYTEST_XDIST_WORKER", "gw0").removeprefix("gw")
    base = 40 + 25 * (int(worker) % 2 if worker.isdigit() else 0)
    return base + next(_COUNTER) % 25


class Harness:
    """Processes and an observer node in one ROS domain."""

    def __init__(self, domain: int) -> None:
        self.domain = domain
        self.env = dict(os.environ)
        self.env.update(
            PYTHONPATH=str(SRC) + os.pathsep + self.env.get("PYTHONPATH", ""),
            ROS_DOMAIN_ID=str(domain),
            ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
            PYTHONUNBUFFERED="1",
        )
        self.procs: list[subprocess.Popen[str]] = []
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        import rclpy
        import rclpy.context
        import rclpy.executors
        from std_msgs.msg import String

        self.context = rclpy.context.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node("observer", context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.status: list[dict[str, Any]] = []
        self.cmds: dict[int, list[tuple[float, float, float]]] = {}
        #: Each command's angular.z, in the order of ``cmds`` (the unicycles' turn rate).
        self.turns: dict[int, list[float]] = {}
        self.truth: dict[int, list[tuple[float, float, float]]] = {}
        self.node.create_subscription(String, "/terracover/status", self._status, 100)

    def _status(self, msg: Any) -> None:
        self.status.append(json.loads(msg.data))

    def spawn(self, *args: str) -> subprocess.Popen[str]:
        proc = subprocess.Popen(
            [sys.executable, "-m", "terracover.cli", *args],
            env=self.env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        self.procs.append(proc)
        return proc

    def listen(self, n: int, truth: bool = False) -> None:
        """Record each robot's commands (and true poses) with the time they arrived."""
        from geometry_msgs.msg import Twist
        from nav_msgs.msg import Odometry
        from rclpy.qos import QoSProfile

        for i in range(n):
            self.cmds[i] = []
            self.turns[i] = []
            self.node.create_subscription(
                Twist, f"/robot_{i}/cmd_vel", self._cmd(i), QoSProfile(depth=50)
            )
            if truth:
                self.truth[i] = []
                self.node.create_subscription(
                    Odometry, f"/robot_{i}/ground_truth", self._truth(i), QoSProfile(depth=50)
                )

    def _cmd(self, i: int) -> Any:
        def f(msg: Any) -> None:
            self.cmds[i].append((time.monotonic(), msg.linear.x, msg.linear.y))
            self.turns[i].append(msg.angular.z)

        return f

    def _truth(self, i: int) -> Any:
        def f(msg: Any) -> None:
            p = msg.pose.pose.position
            self.truth[i].append((time.monotonic(), p.x, p.y))

        return f

    def spin(self, seconds: float, every: Any = None) -> None:
        """Spin the observer for ``seconds``; ``every()`` is called between callbacks."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.005)
            if every is not None:
                every()

    def wait_for(self, cond: Any, timeout: float, every: Any = None) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)
            if every is not None:
                every()
            if cond():
                return True
        return False

    def close(self) -> None:
        for proc in self.procs:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        for proc in self.procs:
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.shutdown()


class FakeTeam:
    """The observer playing a team: poses published at a rate, robots that can be muted.

    Each pose is ``(x, y)`` (heading 0) or ``(x, y, yaw)``.
    """

    def __init__(self, harness: Harness, poses: list[tuple[float, ...]], rate: float = 30.0):
        from nav_msgs.msg import Odometry

        self.h = harness
        self.odometry = Odometry
        self.poses = [list(p) for p in poses]
        self.pubs = [
            harness.node.create_publisher(Odometry, f"/robot_{i}/odom", 10)
            for i in range(len(poses))
        ]
        self.muted: set[int] = set()
        self.period = 1.0 / rate
        self.next = 0.0
        self.last_sent: dict[int, float] = {}
        self.last_sent_wall: dict[int, float] = {}

    def __call__(self) -> None:
        now = time.monotonic()
        if now < self.next:
            return
        self.next = now + self.period
        for i, pose in enumerate(self.poses):
            if i in self.muted:
                continue
            msg = self.odometry()
            msg.header.frame_id = "map"
            msg.pose.pose.position.x, msg.pose.pose.position.y = float(pose[0]), float(pose[1])
            yaw = float(pose[2]) if len(pose) > 2 else 0.0
            msg.pose.pose.orientation.z = math.sin(yaw / 2.0)
            msg.pose.pose.orientation.w = math.cos(yaw / 2.0)
            self.pubs[i].publish(msg)
            self.last_sent[i] = time.monotonic()
            self.last_sent_wall[i] = time.time()  # the bridge's status clock


@pytest.fixture
def ros() -> Iterator[Harness]:
    """A harness in a domain of its own; the test skips where rclpy cannot be imported."""
    pytest.importorskip("rclpy", reason="the ros extra (rclpy) is not installed")
    harness = Harness(_domain())
    try:
        yield harness
    finally:
        harness.close()


@pytest.fixture
def fake_team() -> type[FakeTeam]:
    return FakeTeam
