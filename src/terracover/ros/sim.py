"""``terracover ros2-sim``: a simulated team that answers the bridge, for demos and tests.

At ``--rate`` it integrates each robot's latest command over one period with the scenario's
dynamics (a single integrator's ``linear.x, linear.y`` world-frame velocity; a unicycle's
``linear.x`` forward speed and ``angular.z`` turn rate, along the exact arc), then publishes each
pose on ``/<ns>/odom`` (or ``/<ns>/pose``) with Gaussian noise of ``--noise`` (m on x, y; rad on
the heading), ``--latency`` seconds late, and each lost with probability ``--drop``. A command
older than ``--cmd-timeout`` is taken as zero, as a TurtleBot's firmware does. The true pose
goes, without noise, delay or loss, to ``/<ns>/ground_truth`` (nav_msgs/Odometry), for tests
and for RViz.

Like the bridge, it builds no message objects: the poses of the whole team are written into one
preallocated array of their CDR bytes and published raw, and commands are read from theirs
(:mod:`terracover.ros.cdr`), so that at a hundred robots the simulated team does not take the
CPU the bridge is being measured on.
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
    read_command,
    spin,
    start,
)
from terracover.ros.cdr import Batch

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
        # The poses' bytes: Odometry (85 floats after frame_id and child_frame_id) or
        # PoseStamped (7 after frame_id); the true poses are Odometry.
        self.poses = Batch(n, 85, (self.frame, "")) if self.odometry else Batch(n, 7, (self.frame,))
        self.truths = Batch(n, 85, (self.frame, ""))
        self.pubs = [
            node.create_publisher(kind, f"{ns}/{POSE_TOPIC[args.pose_type]}", POSE_QOS)
            for ns in names
        ]
        self.truth = [node.create_publisher(Odometry, f"{ns}/ground_truth", 10) for ns in names]
        self.subs = [
            node.create_subscription(
                cmd_class(args.cmd_type), f"{ns}/cmd_vel", self._receiver(i), CMD_QOS, raw=True
            )
            for i, ns in enumerate(names)
        ]
        #: Poses waiting out their latency: (due time, robot, message bytes).
        self.queue: collections.deque[tuple[float, int, bytes]] = collections.deque()
        node.create_timer(self.dt, self.step)
        if self.latency > 0:  # release delayed poses on time, not at the next step
            node.create_timer(min(0.005, self.latency / 4), self._release)

    def _receiver(self, i: int) -> Any:
        kind = cmd_class("twist-stamped" if self.stamped else "twist")
        use = (0, 5) if self.unicycle else (0, 1)

        def receive(data: bytes) -> None:
            got = read_command(data, kind)
            if got is None:
                return
            self.command[i] = (got[use[0]], got[use[1]])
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

    @staticmethod
    def _write(batch: Batch, pose: np.ndarray, stamp: int) -> None:
        """Poses ``(n, 3)`` into ``batch``: position x, y and the yaw's quaternion z, w."""
        batch.stamp(stamp)
        batch.values[:, 0:2] = pose[:, :2]
        half = 0.5 * pose[:, 2]
        batch.values[:, 5] = np.sin(half)
        batch.values[:, 6] = np.cos(half)

    def step(self) -> None:
        """Integrate one period, then publish (and release the poses whose delay is over)."""
        self._integrate()
        now = time.monotonic()
        stamp = self.node.get_clock().now().nanoseconds
        n = len(self.state)
        noisy = self.state + (self.rng.normal(0.0, self.noise, (n, 3)) if self.noise else 0.0)
        lost = self.rng.random(n) < self.drop if self.drop else np.zeros(n, dtype=bool)
        self._write(self.poses, noisy, stamp)
        due = now + self.latency
        self.queue.extend((due, i, self.poses.message(i)) for i in np.flatnonzero(~lost).tolist())
        self._release()  # the poses first: they are what the bridge waits for
        self._write(self.truths, self.state, stamp)
        for i, pub in enumerate(self.truth):
            pub.publish(self.truths.message(i))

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
