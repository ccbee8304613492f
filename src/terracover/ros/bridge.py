"""``terracover ros2``: one node that drives a live team with the online Controller.

At ``--rate`` it takes each robot's latest pose, runs :class:`~terracover.ros.loop.SafeLoop`
(the :class:`~terracover.control.Controller` with the holds of a live team) and publishes each
robot's command, then ``/terracover/status``; ``/terracover/cells`` at 1 Hz. On SIGINT/SIGTERM
it publishes a zero command to every robot, gives the middleware a moment to deliver it, and
exits 0. Topics and formats: docs/ros2.md.

The node handles a hundred messages each way per tick, so no message becomes a Python object:
poses are subscribed raw and read from their bytes into the loop's preallocated arrays (one
``struct`` read, a yaw and two stores per message; :mod:`terracover.ros.cdr`), and the
commands are written, all at once, into one preallocated array of their bytes and published
raw, row by row. Receipt times come from ``time.time`` (the node's clock without
``--use-sim-time``), not from a ROS ``Time`` object per message.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import TYPE_CHECKING, Any

import numpy as np
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA, String
from visualization_msgs.msg import Marker, MarkerArray

from terracover.ros._common import (
    CMD_QOS,
    POSE_QOS,
    POSE_TOPIC,
    cmd_class,
    finish,
    pose_class,
    read_pose_message,
    spin,
    start,
)
from terracover.ros.cdr import Batch
from terracover.ros.loop import SafeLoop, Tick

if TYPE_CHECKING:
    from terracover.control.controller import Controller
    from terracover.scenario.model import Scenario

__all__ = ["CELLS_PERIOD", "Bridge", "run_bridge"]

#: Seconds between two ``/terracover/cells`` messages: sent after a tick's status, in the gap
#: before the next frame of poses (building the markers takes milliseconds at 100 robots).
CELLS_PERIOD = 1.0
#: With ``--sync poses``, a tick comes early (when every live robot's new pose is in) only
#: after this fraction of the period, so that faster poses cannot drive the loop much faster
#: (a frame that comes sooner is taken by the watchdog, every quarter period).
EARLY = 0.5
#: With ``--sync poses``, the tick that does not wait longer for a late frame, in periods.
LATE = 1.25
#: The watchdog's shortest period (s), so that a high --rate does not spin the CPU.
WATCH = 0.002
#: How long the zero commands are given to reach the robots before the node exits (s).
DRAIN = 0.3
_PALETTE = [(0.85, 0.45, 0.1), (0.1, 0.45, 0.85), (0.2, 0.7, 0.3), (0.7, 0.2, 0.7)]


class Bridge:
    """The node's state: subscriptions, publishers and the loop (see the module)."""

    def __init__(
        self,
        node: Any,
        ctrl: Controller,
        names: list[str],
        args: argparse.Namespace,
    ) -> None:
        self.node = node
        self.log = node.get_logger()
        self.loop = SafeLoop(ctrl, args.stale, on_event=self.log.warning)
        self.species = ctrl.species
        self.frame = args.frame
        self.stamped = args.cmd_type == "twist-stamped"
        self.unicycle = self.loop.unicycle
        self.names = names
        self.cmd_type = cmd_class(args.cmd_type)
        self.pubs = [node.create_publisher(self.cmd_type, f"{ns}/cmd_vel", CMD_QOS) for ns in names]
        #: Every robot's command as CDR bytes (Twist: linear.x/y or linear.x, angular.z).
        self.out = Batch(ctrl.n, 6, (self.frame,) if self.stamped else ())
        self._columns = [0, 5] if self.unicycle else [0, 1]
        #: The loop's clock: the node's, read once per message only under --use-sim-time.
        self._clock = self._now if args.use_sim_time else time.time
        #: Monotonic receipt times, for the latency in the status (the loop uses its clock).
        self.arrived = np.full(ctrl.n, np.nan)
        #: When each robot's last command was published (same clock).
        self.sent = np.full(ctrl.n, np.nan)
        self._previous = -np.inf
        # --sync poses: tick as soon as every live robot has a new pose (see _receiver).
        self.sync = args.sync == "poses"
        self.period = 1.0 / args.rate
        self._new = [False] * ctrl.n
        self._live = np.zeros(ctrl.n, dtype=bool)
        self._live_list = [False] * ctrl.n
        self._n_live = 0
        self._count = 0
        self._frames_warned: set[bytes] = set()
        self._frame = self.frame.lstrip("/").encode()
        self._kind = pose_class(args.pose_type)
        self.subs = [
            node.create_subscription(
                self._kind,
                f"{ns}/{POSE_TOPIC[args.pose_type]}",
                self._receiver(i),
                POSE_QOS,
                raw=True,
            )
            for i, ns in enumerate(names)
        ]
        self.status = node.create_publisher(String, "/terracover/status", 10)
        self.cells = node.create_publisher(MarkerArray, "/terracover/cells", 1)
        self.last: Tick | None = None
        self._reported: tuple[int, ...] = ()
        self.stale = args.stale
        if self.sync:  # a watchdog: tick if the frame is late, or a live robot went stale
            node.create_timer(max(self.period / 4, WATCH), self._watch)
        else:
            node.create_timer(self.period, self.tick)
        self._cells_at = -np.inf

    def _now(self) -> float:
        return float(self.node.get_clock().now().nanoseconds) * 1e-9

    def _receiver(self, i: int) -> Any:
        kind, update, arrived = self._kind, self.loop.update, self.arrived
        clock, perf_counter = self._clock, time.perf_counter

        def receive(data: bytes) -> None:
            got = read_pose_message(data, kind)
            if got is None:
                return
            frame, x, y, yaw = got
            if frame and frame != self._frame and frame not in self._frames_warned:
                self._check_frame(i, frame)
            update(i, (x, y, yaw), clock())
            now = arrived[i] = perf_counter()
            if not self.sync or self._new[i]:
                return
            self._new[i] = True
            self._count += self._live_list[i]
            if self._count >= self._n_live and now - self._previous >= EARLY * self.period:
                self.tick()  # the whole frame is in: no need to wait

        return receive

    def _check_frame(self, i: int, frame: bytes) -> None:
        if frame.lstrip(b"/") == self._frame:
            return
        self._frames_warned.add(frame)
        self.log.warning(
            f"robot {i}: pose in frame {frame.decode(errors='replace')!r}, not --frame "
            f"{self.frame!r}; used as it is"
        )

    def _watch(self) -> None:
        now = time.perf_counter()
        since = now - self._previous
        due = self._count >= self._n_live and since >= EARLY * self.period
        stale = (now - self.arrived[self._live] > self.stale).any()
        if due or since >= LATE * self.period or stale:
            self.tick()

    def _publish(self, commands: np.ndarray) -> None:
        """Every robot's command: one write of the array, then one raw publish per robot."""
        self.out.values[:, self._columns] = commands
        if self.stamped:
            self.out.stamp(self.node.get_clock().now().nanoseconds)
        message, sent, perf_counter = self.out.message, self.sent, time.perf_counter
        for i, pub in enumerate(self.pubs):
            pub.publish(message(i))
            sent[i] = perf_counter()

    def tick(self) -> None:
        """One sample: the loop, the commands, the status."""
        t0 = time.perf_counter()
        tick = self.loop.tick(self._clock())
        self._publish(tick.commands)
        t1 = time.perf_counter()
        self.last = tick
        # Poses that arrived since the last tick: this tick's commands are the first from them.
        fresh = ~tick.held & (self.arrived > self._previous)
        self._previous = t0
        live = [r is None or r == "outside" for r in tick.reason]
        self._live = np.array(live, dtype=bool)
        self._live_list = live
        self._n_live = sum(live)
        self._new = [False] * len(live)
        self._count = 0
        status = tick.status(self.species, compute_ms=1e3 * (t1 - t0))
        if fresh.any():  # each robot's pose in to its own command out
            ages = 1e3 * (self.sent[fresh] - self.arrived[fresh])
            status["pose_to_cmd_ms"] = float(np.median(ages))
            status["pose_to_cmd_max_ms"] = float(ages.max())
        else:
            status["pose_to_cmd_ms"] = status["pose_to_cmd_max_ms"] = None
        self.status.publish(String(data=json.dumps(status)))
        held = tuple(i for i in range(len(tick.held)) if tick.held[i])
        if held != self._reported:
            self.log.info(
                "held: " + (", ".join(f"{i} ({tick.reason[i]})" for i in held) if held else "none")
            )
            self._reported = held
        if t1 - self._cells_at >= CELLS_PERIOD:  # in the gap before the next frame of poses
            self._cells_at = t1
            self.publish_cells()

    def publish_cells(self) -> None:
        """The last tick's cells as line strips in ``--frame``, one colour per species."""
        if self.last is None or self.last.command is None:
            return
        cells = self.last.command.partition.cells
        kinds = sorted(set(self.species))
        stamp = self.node.get_clock().now().to_msg()
        out = MarkerArray()
        clear = Marker()
        clear.action = Marker.DELETEALL
        out.markers.append(clear)
        mid = 0
        for i, cell in enumerate(cells):
            r, g, b = _PALETTE[kinds.index(self.species[i]) % len(_PALETTE)]
            polys = getattr(cell, "geoms", [cell])
            for poly in polys:
                if poly.is_empty or not hasattr(poly, "exterior"):
                    continue
                m = Marker()
                m.header.frame_id = self.frame
                m.header.stamp = stamp
                m.ns = f"cell_{i}"
                m.id = mid
                mid += 1
                m.type = Marker.LINE_STRIP
                m.action = Marker.ADD
                m.scale.x = 0.01
                m.pose.orientation.w = 1.0
                m.color = ColorRGBA(r=r, g=g, b=b, a=1.0)
                m.lifetime = Duration(sec=2)
                m.points = [Point(x=float(x), y=float(y), z=0.0) for x, y in poly.exterior.coords]
                out.markers.append(m)
        self.cells.publish(out)

    def zero_all(self) -> None:
        self._publish(np.zeros((len(self.pubs), 2)))


def run_bridge(
    scenario: Scenario, ctrl: Controller, names: list[str], args: argparse.Namespace
) -> int:
    """Run the bridge node until SIGINT/SIGTERM; returns the exit code (0)."""
    node, stop = start("terracover", args.use_sim_time)
    bridge = Bridge(node, ctrl, names, args)
    node.get_logger().info(
        f"{scenario.name}: {ctrl.n} robots ({type(ctrl.dynamics).__name__}) at "
        f"{args.rate:g} Hz, poses on {names[0] if names else ''}/{POSE_TOPIC[args.pose_type]}"
        f", commands on .../cmd_vel"
    )
    try:
        spin(node, stop)
    finally:
        # Stop the robots before anything else: several times, over DRAIN seconds, so that a
        # subscriber that misses one (best effort on its side) still hears a zero.
        end = time.monotonic() + DRAIN
        while time.monotonic() < end:
            bridge.zero_all()
            time.sleep(0.05)
        node.get_logger().info("stopped: sent zero commands to every robot")
        finish(node)
    return 0
