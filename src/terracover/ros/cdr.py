"""The bytes of ROS 2 messages (plain CDR), read and written without building message objects.

A ROS 2 message crosses the middleware as CDR bytes: a 4-byte encapsulation header (``00 01``
little-endian, ``00 00`` big-endian, then two option bytes), then the fields in order, each
aligned to its own size counted from the end of that header; a string is a ``uint32`` length
(with its terminating NUL) and its bytes. rclpy turns the bytes into Python objects field by
field, which is most of a node's time at a hundred robots: measured in one process (rclpy 9.1,
Fast DDS, 2-core VM), ``deserialize_message`` of an ``Odometry`` takes 44 us, building and
publishing a ``Twist`` 6 us; reading the pose from the bytes with :func:`read_pose` takes about
1.5 us, and publishing a row of :class:`Batch` (``tobytes`` and a raw publish) 1.6 us.

The messages the bridge and the simulated team use all have the same shape: an optional
``std_msgs/Header`` (``stamp.sec`` int32, ``stamp.nanosec`` uint32, ``frame_id``), more strings
(``Odometry.child_frame_id``), then only float64s:

========================  ==========================  ================================
message                   strings                     float64s
========================  ==========================  ================================
``geometry_msgs/Twist``   none (no header)            linear x y z, angular x y z (6)
``TwistStamped``          ``frame_id``                the twist (6)
``PoseStamped``           ``frame_id``                position x y z, orientation x y z w (7)
``nav_msgs/Odometry``     ``frame_id``, child frame   pose (7), its covariance (36), twist
                                                      (6), its covariance (36): 85
========================  ==========================  ================================

Everything here is plain Python and numpy; the bytes are checked against rclpy's own
serialisation in ``tests/ros/test_cdr.py``.
"""

from __future__ import annotations

import struct
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["HEADER", "Batch", "read_pose", "read_twist"]

#: Plain CDR, little-endian, no options: what :class:`Batch` writes.
HEADER = b"\x00\x01\x00\x00"
_U32 = {1: struct.Struct("<I"), 0: struct.Struct(">I")}
_POSE = {1: struct.Struct("<7d"), 0: struct.Struct(">7d")}
_TWIST = {1: struct.Struct("<6d"), 0: struct.Struct(">6d")}


def _read(data: bytes, strings: int, fields: dict[int, struct.Struct]) -> Any:
    """``(frame_id, floats)`` after ``strings`` strings (0: no header), or None (see read_pose)."""
    if len(data) < 12 or data[0] != 0 or data[1] > 1:
        return None
    little = data[1]
    u32 = _U32[little]
    frame = b""
    try:
        p = 4  # after the encapsulation
        if strings:
            p = 12  # and the stamp
            (length,) = u32.unpack_from(data, p)
            frame = data[p + 4 : p + 3 + length]
            p += 4 + length
            for _ in range(strings - 1):
                p += -(p - 4) & 3
                (length,) = u32.unpack_from(data, p)
                p += 4 + length
            p += -(p - 4) & 7
        return frame, fields[little].unpack_from(data, p)
    except struct.error:
        return None


def read_pose(data: bytes, strings: int) -> tuple[bytes, tuple[float, ...]] | None:
    """The frame id and the 7 pose floats of a serialized ``PoseStamped`` or ``Odometry``.

    Parameters
    ----------
    data : bytes
        The message as it came off the middleware (a raw subscription).
    strings : int
        The strings before the pose: 1 for ``PoseStamped`` (``frame_id``), 2 for ``Odometry``
        (``frame_id``, ``child_frame_id``).

    Returns
    -------
    (frame_id, (x, y, z, qx, qy, qz, qw)) or None
        ``frame_id`` as bytes, without its NUL. ``None`` for bytes that are not plain CDR
        (another encapsulation, such as XCDR2) or too short: deserialize those with rclpy.

    Examples
    --------
    A ``PoseStamped`` in the frame ``map`` at (1.5, -2), turned by 90 degrees:

    >>> import math
    >>> msg = Batch(1, 7, ("map",))
    >>> msg.values[0, :2] = 1.5, -2.0
    >>> msg.values[0, 5:7] = math.sin(math.pi / 4), math.cos(math.pi / 4)
    >>> frame, (x, y, z, qx, qy, qz, qw) = read_pose(msg.message(0), strings=1)
    >>> frame, x, y, round(2 * math.degrees(math.atan2(qz, qw)), 6)
    (b'map', 1.5, -2.0, 90.0)
    >>> read_pose(b"\\x00\\x07\\x00\\x00" + bytes(60), strings=1) is None  # XCDR2: not read here
    True
    """
    result: tuple[bytes, tuple[float, ...]] | None = _read(data, strings, _POSE)
    return result


def read_twist(data: bytes, stamped: bool) -> tuple[float, ...] | None:
    """The 6 floats (linear x y z, angular x y z) of a serialized ``Twist`` or ``TwistStamped``.

    ``None`` for bytes that are not plain CDR (see :func:`read_pose`).

    Examples
    --------
    >>> cmd = Batch(1, 6)
    >>> cmd.values[0, [0, 5]] = 0.2, -1.0
    >>> read_twist(cmd.message(0), stamped=False)
    (0.2, 0.0, 0.0, 0.0, 0.0, -1.0)
    """
    got = _read(data, 1 if stamped else 0, _TWIST)
    return None if got is None else tuple(got[1])


def _string(text: str) -> bytes:
    raw = text.encode()
    return struct.pack("<I", len(raw) + 1) + raw + b"\x00"


class Batch:
    """``n`` messages of one shape as one array of their CDR bytes, written in place.

    Parameters
    ----------
    n : int
        The number of messages (one per robot).
    doubles : int
        The float64 fields after the strings (6 for a twist, 7 for a pose, 85 for an Odometry).
    strings : tuple of str, optional
        The header's ``frame_id`` and any further strings (``Odometry.child_frame_id``); empty
        for a message without a header (``Twist``).

    Attributes
    ----------
    values : (n, doubles) float64 array
        A view of the float64 fields of every message: set it, then send :meth:`message`.
    size : int
        The bytes of one message.

    Examples
    --------
    Two ``Twist`` commands, ``linear.x`` and ``angular.z``:

    >>> twists = Batch(2, 6)
    >>> twists.values[:, 0] = 0.2, -0.1
    >>> twists.values[:, 5] = 1.0, 0.5
    >>> twists.size, twists.message(0)[:4] == HEADER
    (52, True)
    >>> struct.unpack("<6d", twists.message(1)[4:])
    (-0.1, 0.0, 0.0, 0.0, 0.0, 0.5)
    """

    def __init__(self, n: int, doubles: int, strings: tuple[str, ...] = ()) -> None:
        head = bytearray(HEADER)
        if strings:
            head += bytes(8)  # stamp.sec, stamp.nanosec
            for text in strings:
                head += bytes(-(len(head) - 4) & 3)
                head += _string(text)
        head += bytes(-(len(head) - 4) & 7)
        self.offset = len(head)
        self.size = self.offset + 8 * doubles
        self.stamped = bool(strings)
        self.buffer: NDArray[np.uint8] = np.zeros((n, self.size), dtype=np.uint8)
        self.buffer[:, : self.offset] = np.frombuffer(bytes(head), dtype=np.uint8)
        self.values: NDArray[np.float64] = self.buffer[:, self.offset :].view("<f8")

    def stamp(self, nanoseconds: int) -> None:
        """Set every message's ``header.stamp`` to a time in integer nanoseconds."""
        if not self.stamped:
            return
        sec, nanosec = divmod(int(nanoseconds), 1_000_000_000)
        self.buffer[:, 4:8] = np.frombuffer(struct.pack("<i", sec), dtype=np.uint8)
        self.buffer[:, 8:12] = np.frombuffer(struct.pack("<I", nanosec), dtype=np.uint8)

    def message(self, i: int) -> bytes:
        """Message ``i``'s bytes, to publish as they are."""
        return self.buffer[i].tobytes()
