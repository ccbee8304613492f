"""``terracover ros2-sim``: a simulated team that answers the bridge, for demos and tests.

At ``--rate`` it integrates each robot's latest command over one period with the scenario's
dynamics (a single integrator's ``linear.x, linear.y`` world-frame velocity; a unicycle's
``linear.x`` forward speed and ``angular.z`` turn rate, along the exact arc), then publishes each
pose on ``/<ns>/odom`` (or ``/<ns>/pose``) with Gaussian noise of ``--noise`` (m on x, y; rad on
the heading), ``--latency`` seconds late, and each lost with probability ``--drop``. A command
older than ``--cmd-timeout`` is taken as zero, as a TurtleBot's firmware does. The true pose
goes, without noise, delay or loss, to ``/<ns>/ground_truth`` (nav_msgs/Odometry), for tests
and for RViz.
"""

from __future__ import annotations

import argparse
import collections
import math
import time
from typing import TYPE_CHECKING, Any

import numpy as np
from nav_msgs.msg import Odometry

from terracover.dynamics import Unicycle
from terracover.ros._common import (
    CMD_QOS,
    POSE_QOS,
    POSE_TOPIC,
    cmd_class,
    finish,
    pose_class,
    quaternion_z,
    spin,
    start,
)

if TYPE_CHECKING:
    from terracover.control.controller import Controller
    from terracover.scenario.model import Scenario

__all__ = ["SimTeam", "run_sim"]


class SimTeam:
    """The simulated team's node state (see the module)."""

    def __init__(
        self, node: Any, ctrl: Controller, names: list[str], args: argparse.Namespace
    ) -> None:
        self.node = node
        self.dynamics = ctrl.dynamics
        self.unicycle = isinstance(self.dynamics, Unicycle)
        start_pose = ctrl.start
        n = ctrl.n
        self.state = np.zeros((n, 3))
        self.state[:, : start_pose.shape[1]] = start_pose
        self.command = np.zeros((n, 2))
        self.heard = np.full(n, -math.inf)
        self.dt = 1.0 / args.rate
        self.noise, self.latency, self.drop = args.noise, args.latency, args.drop
        self.timeout = args.cmd_timeout
        self.frame = args.frame
        self.rng = np.random.default_rng(args.seed)
        self.stamped = args.cmd_type == "twist-stamped"
        kind = pose_class(args.pose_type)
        self.kind = kind
        self.odometry = kind is Odometry
        self.pubs = [
            node.create_publisher(kind, f"{ns}/{POSE_TOPIC[args.pose_type]}", POSE_QOS)
            for ns in names
        ]
        self.truth = [node.create_publisher(Odometry, f"{ns}/ground_truth", 10) for ns in names]
        self.subs = [
            node.create_subscription(
                cmd_class(args.cmd_type), f"{ns}/cmd_vel", self._receiver(i), CMD_QOS
            )
            for i, ns in enumerate(names)
        ]
        #: Poses waiting out their latency: (due time, robot, message).
        self.queue: collections.deque[tuple[float, int, Any]] = collections.deque()
        node.create_timer(self.dt, self.step)
        if self.latency > 0:  # release delayed poses on time, not at the next step
            node.create_timer(min(0.005, self.latency / 4), self._release)

    def _receiver(self, i: int) -> Any:
        def receive(msg: Any) -> None:
            twist = msg.twist if self.stamped else msg
            if self.unicycle:
                self.command[i] = (twist.linear.x, twist.angular.z)
            else:
                self.command[i] = (twist.linear.x, twist.linear.y)
            self.heard[i] = time.monotonic()

        return receive

    def _integrate(self) -> None:
        now = time.monotonic()
        cmd = np.where((now - self.heard > self.timeout)[:, None], 0.0, self.command)
        dt = self.dt
        if not self.unicycle:
            self.state[:, :2] += dt * cmd
            return
        x, y, th = self.state.T
        v, w = cmd[:, 0], cmd[:, 1]
        th1 = th + w * dt
        straight = np.abs(w * dt) < 1e-9
        ws = np.where(straight, 1.0, w)
        dx = np.where(straight, v * dt * np.cos(th), v / ws * (np.sin(th1) - np.sin(th)))
        dy = np.where(straight, v * dt * np.sin(th), -v / ws * (np.cos(th1) - np.cos(th)))
        self.state = np.column_stack([x + dx, y + dy, (th1 + np.pi) % (2 * np.pi) - np.pi])

    def _pose_msg(self, kind: Any, pose: np.ndarray, stamp: Any) -> Any:
        msg = kind()
        msg.header.stamp = stamp
        msg.header.frame_id = self.frame
        target = msg.pose.pose if kind is Odometry else msg.pose
        target.position.x, target.position.y = float(pose[0]), float(pose[1])
        target.orientation.z, target.orientation.w = quaternion_z(float(pose[2]))
        return msg

    def step(self) -> None:
        """Integrate one period, then publish (and release the poses whose delay is over)."""
        self._integrate()
        now = time.monotonic()
        stamp = self.node.get_clock().now().to_msg()
        n = len(self.state)
        noisy = self.state + (self.rng.normal(0.0, self.noise, (n, 3)) if self.noise else 0.0)
        lost = self.rng.random(n) < self.drop if self.drop else np.zeros(n, dtype=bool)
        for i in range(n):
            self.truth[i].publish(self._pose_msg(Odometry, self.state[i], stamp))
            if not lost[i]:
                msg = self._pose_msg(self.kind, noisy[i], stamp)
                self.queue.append((now + self.latency, i, msg))
        self._release()

    def _release(self) -> None:
        now = time.monotonic()
        while self.queue and self.queue[0][0] <= now + 1e-4:
            _, i, msg = self.queue.popleft()
            self.pubs[i].publish(msg)


def run_sim(
    scenario: Scenario, ctrl: Controller, names: list[str], args: argparse.Namespace
) -> int:
    """Run the simulated team until SIGINT/SIGTERM; returns the exit code (0)."""
    node, stop = start("terracover_sim", args.use_sim_time)
    SimTeam(node, ctrl, names, args)
    node.get_logger().info(
        f"{scenario.name}: simulating {ctrl.n} robots at {args.rate:g} Hz "
        f"(noise {args.noise:g}, latency {args.latency:g} s, drop {args.drop:g})"
    )
    try:
        spin(node, stop)
    finally:
        finish(node)
    return 0
