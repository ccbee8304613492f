"""What the two nodes share: rclpy start-up, signals, pose and command messages."""

from __future__ import annotations

import math
import os
import signal
import threading
from collections.abc import Callable
from types import FrameType
from typing import Any

import rclpy
import rclpy.context
import rclpy.executors
from geometry_msgs.msg import PoseStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from rclpy.signals import SignalHandlerOptions

__all__ = [
    "POSE_TOPIC",
    "Stop",
    "cmd_class",
    "pose_class",
    "pose_of",
    "quaternion_z",
    "start",
]

#: The pose topic of each ``--pose-type``, under the robot's namespace.
POSE_TOPIC = {"odometry": "odom", "pose-stamped": "pose"}
#: Commands are reliable (a zero must arrive); poses are best effort (a late one is useless,
#: and a best-effort subscriber also hears a reliable publisher).
CMD_QOS = QoSProfile(depth=10)
POSE_QOS = qos_profile_sensor_data


def pose_class(kind: str) -> Any:
    return Odometry if kind == "odometry" else PoseStamped


def cmd_class(kind: str) -> Any:
    return Twist if kind == "twist" else TwistStamped


def pose_of(msg: Any) -> tuple[float, float, float]:
    """``(x, y, yaw)`` of an Odometry or a PoseStamped."""
    pose = msg.pose.pose if isinstance(msg, Odometry) else msg.pose
    q = pose.orientation
    yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
    return float(pose.position.x), float(pose.position.y), yaw


def quaternion_z(yaw: float) -> tuple[float, float]:
    """``(z, w)`` of the rotation by ``yaw`` about z."""
    return math.sin(yaw / 2.0), math.cos(yaw / 2.0)


class Stop:
    """Set by SIGINT or SIGTERM (installed in place of rclpy's handlers)."""

    def __init__(self) -> None:
        self.event = threading.Event()
        self.signal: int | None = None
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._handle)

    def _handle(self, signum: int, _frame: FrameType | None) -> None:
        self.signal = signum
        self.event.set()

    @property
    def is_set(self) -> bool:
        return self.event.is_set()


def start(name: str, use_sim_time: bool) -> tuple[Any, Stop]:
    """A new context and node; our own signal handlers, so we can stop the robots first."""
    stop = Stop()
    context = rclpy.context.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(name, context=context)
    if use_sim_time:
        node.set_parameters([Parameter("use_sim_time", Parameter.Type.BOOL, True)])
    return node, stop


def _executor(context: Any) -> Any:
    """The events executor (C++, one wait per batch of callbacks) where this rclpy has it.

    The default executor rebuilds its wait set for every callback, which at 1,000 robots and
    1,000 subscriptions cost more than the control step; ``TERRACOVER_ROS_EXECUTOR=single``
    forces the default one.
    """
    if os.environ.get("TERRACOVER_ROS_EXECUTOR", "events") == "events":
        try:
            from rclpy.experimental import EventsExecutor

            return EventsExecutor(context=context)
        except ImportError:  # an rclpy before the events executor
            pass
    return rclpy.executors.SingleThreadedExecutor(context=context)


def spin(node: Any, stop: Stop, until: Callable[[], bool] | None = None) -> None:
    """Spin ``node`` until a signal (or ``until()``)."""
    executor = _executor(node.context)
    executor.add_node(node)
    try:
        while not stop.is_set and (until is None or not until()):
            executor.spin_once(timeout_sec=0.05)
    finally:
        executor.remove_node(node)


def finish(node: Any) -> None:
    context = node.context
    node.destroy_node()
    if context.ok():
        context.shutdown()
