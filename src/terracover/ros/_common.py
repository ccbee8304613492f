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
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions

from terracover.ros.cdr import read_pose, read_twist

__all__ = [
    "POSE_TOPIC",
    "Stop",
    "cmd_class",
    "pose_class",
    "pose_of",
    "read_command",
    "read_pose_message",
    "start",
]

#: The pose topic of each ``--pose-type``, under the robot's namespace.
POSE_TOPIC = {"odometry": "odom", "pose-stamped": "pose"}
#: Commands are reliable (a zero must arrive); poses are best effort (a late one is useless,
#: and a best-effort subscriber also hears a reliable publisher). Both keep only the latest
#: message: a command or pose that a newer one has overtaken is not worth delivering, and a
#: subscriber that fell behind takes the newest at once instead of working through a queue.
CMD_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST)
POSE_QOS = QoSProfile(
    depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT
)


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


def read_pose_message(data: bytes, kind: Any) -> tuple[bytes, float, float, float] | None:
    """``(frame_id, x, y, yaw)`` of a serialized Odometry or PoseStamped (``kind``).

    Plain CDR is read in place (:func:`~terracover.ros.cdr.read_pose`); anything else goes
    through rclpy's deserialisation; bytes that neither reads give None (the pose is dropped,
    and its robot goes stale if no good one follows).
    """
    got = read_pose(data, 2 if kind is Odometry else 1)
    if got is not None:
        frame, (x, y, _z, qx, qy, qz, qw) = got
        yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        return frame, x, y, yaw
    try:
        msg = deserialize_message(data, kind)
    except Exception:  # whatever rclpy raises for bytes it cannot read
        return None
    return (msg.header.frame_id.encode(), *pose_of(msg))


def read_command(data: bytes, kind: Any) -> tuple[float, ...] | None:
    """The 6 floats of a serialized Twist or TwistStamped (``kind``), or None (see above)."""
    stamped = kind is TwistStamped
    got = read_twist(data, stamped)
    if got is not None:
        return got
    try:
        msg = deserialize_message(data, kind)
    except Exception:  # whatever rclpy raises for bytes it cannot read
        return None
    t = msg.twist if stamped else msg
    return (t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z)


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


#: Fast DDS's publication mode, unless the environment sets one. In its default (synchronous)
#: mode a reliable publish sends the sample from the caller's thread: 31-45 us per command
#: with the subscriber in another process (100 in 3.1-4.6 ms, measured in
#: docs/ros2.md), against 13 us when the sending is left to Fast DDS's own thread, which can
#: run on another core while the node goes on with the next robot.
PUBLICATION_MODE = ("RMW_FASTRTPS_PUBLICATION_MODE", "ASYNCHRONOUS")


def start(name: str, use_sim_time: bool) -> tuple[Any, Stop]:
    """A new context and node; our own signal handlers, so we can stop the robots first."""
    os.environ.setdefault(*PUBLICATION_MODE)  # read by the rmw when the context starts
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
