"""terracover.ros.cdr against rclpy's own serialisation, for every message the nodes send.

Bytes are compared through rclpy's deserialisation and by length: the padding between fields
is not defined by CDR (Fast DDS leaves whatever was in its buffer there).
"""

from __future__ import annotations

import math
import struct
from typing import Any

import numpy as np
import pytest

from terracover.ros.cdr import Batch, read_pose, read_twist

pytest.importorskip("rclpy", reason="the ros extra (rclpy) is not installed")

from geometry_msgs.msg import PoseStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message

FRAMES = ["", "m", "ma", "map", "odom", "world_frame", "robot_12/base_link"]


def _pose_msg(kind: Any, frame: str, child: str, values: np.ndarray) -> Any:
    msg = kind()
    msg.header.frame_id = frame
    msg.header.stamp.sec, msg.header.stamp.nanosec = 1797535787, 230_000_123
    pose = msg.pose.pose if kind is Odometry else msg.pose
    pose.position.x, pose.position.y, pose.position.z = map(float, values[:3])
    o = pose.orientation
    o.x, o.y, o.z, o.w = map(float, values[3:7])
    if kind is Odometry:
        msg.child_frame_id = child
        msg.pose.covariance = values[7:43].tolist()
        t = msg.twist.twist
        t.linear.x, t.linear.y, t.linear.z = map(float, values[43:46])
        t.angular.x, t.angular.y, t.angular.z = map(float, values[46:49])
        msg.twist.covariance = values[49:85].tolist()
    return msg


@pytest.mark.parametrize("frame", FRAMES)
@pytest.mark.parametrize("child", ["", "base_footprint"])
def test_odometry_batch_is_rclpys_bytes_and_read_back(frame: str, child: str) -> None:
    rng = np.random.default_rng(len(frame) + 7 * len(child))
    values = rng.normal(size=(3, 85))
    batch = Batch(3, 85, (frame, child))
    batch.values[:] = values
    batch.stamp(1797535787_230_000_123)
    for i in range(3):
        msg = _pose_msg(Odometry, frame, child, values[i])
        expected = serialize_message(msg)
        assert deserialize_message(batch.message(i), Odometry) == msg
        assert len(batch.message(i)) == len(expected)
        got = read_pose(expected, strings=2)
        assert got is not None
        assert got[0] == frame.encode() and got[1] == tuple(values[i, :7])


@pytest.mark.parametrize("frame", FRAMES)
def test_pose_stamped_batch_is_rclpys_bytes_and_read_back(frame: str) -> None:
    values = np.random.default_rng(len(frame)).normal(size=(2, 7))
    batch = Batch(2, 7, (frame,))
    batch.values[:] = values
    batch.stamp(1797535787_230_000_123)
    for i in range(2):
        msg = _pose_msg(PoseStamped, frame, "", values[i])
        expected = serialize_message(msg)
        assert deserialize_message(batch.message(i), PoseStamped) == msg
        assert len(batch.message(i)) == len(expected)
        got = read_pose(expected, strings=1)
        assert got == (frame.encode(), tuple(values[i]))


@pytest.mark.parametrize("frame", [None, *FRAMES])
def test_twists_deserialize_to_what_was_written(frame: str | None) -> None:
    batch = Batch(4, 6, () if frame is None else (frame,))
    batch.values[:, 0] = [0.1, -0.2, 0.0, 3.5]
    batch.values[:, 1] = [0.05, 0.0, -1.0, 2.0]
    batch.values[:, 5] = [1.0, -2.84, 0.0, 0.25]
    batch.stamp(42_000_000_007)
    kind = Twist if frame is None else TwistStamped
    for i in range(4):
        msg = deserialize_message(batch.message(i), kind)
        twist = msg if frame is None else msg.twist
        assert (twist.linear.x, twist.linear.y, twist.angular.z) == tuple(
            batch.values[i, [0, 1, 5]]
        )
        assert (twist.linear.z, twist.angular.x, twist.angular.y) == (0.0, 0.0, 0.0)
        if frame is not None:
            assert msg.header.frame_id == frame
            assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (42, 7)
        assert len(batch.message(i)) == len(serialize_message(msg))
        assert read_twist(serialize_message(msg), stamped=frame is not None) == tuple(
            batch.values[i]
        )


def test_big_endian_is_read_and_other_encodings_are_left_to_rclpy() -> None:
    x, y, qz, qw = 0.75, -1.25, math.sin(0.3), math.cos(0.3)
    # a big-endian PoseStamped in frame "map", written by hand
    data = b"\x00\x00\x00\x00" + struct.pack(">iI", 1, 2) + struct.pack(">I", 4) + b"map\x00"
    data += struct.pack(">7d", x, y, 0.0, 0.0, 0.0, qz, qw)
    assert read_pose(data, strings=1) == (b"map", (x, y, 0.0, 0.0, 0.0, qz, qw))
    good = serialize_message(_pose_msg(PoseStamped, "map", "", np.arange(7.0)))
    assert read_pose(b"\x00\x07" + good[2:], strings=1) is None  # XCDR2
    assert read_pose(b"\x01\x01" + good[2:], strings=1) is None
    assert read_pose(good[:40], strings=1) is None  # cut short
    assert read_pose(good[:10], strings=1) is None
