"""``/neony/scene`` as CDR bytes: the scene's MarkerArray laid out once, poses patched in.

The shapes and their poses come from :mod:`neony_ros.physics.scene` (no rclpy); this module
only translates them into a ``visualization_msgs/MarkerArray``: one marker per shape (``ns`` =
the geom's name, ``id`` = the shape's index, ``action`` ADD, ``frame_locked`` false, lifetime 0
= until replaced), every marker stamped with the sim time. rclpy serialises the message once
with a unique sentinel pose and stamp in each marker; where those sentinels land in the bytes
is where every later publish writes the stamp and the pose (through numpy views of the
bytes), so a scene costs a few microseconds instead of converting 34 Python messages on every
sample (the same idea as :mod:`neony_ros.ros.wire`). test_scene decodes the bytes with
rclpy's deserializer.
"""

import struct
from typing import Sequence

import numpy as np
from rclpy.serialization import serialize_message
from visualization_msgs.msg import Marker, MarkerArray

from neony_ros.physics.scene import Shape

_POSE = struct.Struct('<7d')
_STAMP = struct.Struct('<iI')
_SENTINEL_SEC = 1_234_567  # stamps and poses no real marker has
_SENTINEL_NSEC = 987_654_321


def marker_array(shapes: Sequence[Shape], frame_id: str) -> MarkerArray:
    """Return the scene's MarkerArray with every fixed field set (poses at the origin)."""
    msg = MarkerArray()
    for k, shape in enumerate(shapes):
        m = Marker(ns=shape.name, id=k, type=shape.kind, action=Marker.ADD)
        m.header.frame_id = frame_id
        m.scale.x, m.scale.y, m.scale.z = (float(v) for v in shape.scale)
        m.color.r, m.color.g, m.color.b, m.color.a = (float(v) for v in shape.rgba)
        m.pose.orientation.w = 1.0
        msg.markers.append(m)
    return msg


def _sentinel_pose(k: int) -> tuple:
    return tuple(-1e6 - 7 * k - j - 0.5 for j in range(7))


def _find_once(data: bytes, needle: bytes, what: str) -> int:
    at = data.find(needle)
    if at < 0 or data.find(needle, at + 1) >= 0:
        raise ValueError(f'the scene template does not hold {what} exactly once.')
    return at


class SceneWire:
    """The scene of fixed shapes as CDR bytes; :meth:`encode` writes the stamp and the poses."""

    def __init__(self, shapes: Sequence[Shape], frame_id: str):
        if not shapes:
            raise ValueError('a scene needs at least one shape.')
        self.n = len(shapes)
        msg = marker_array(shapes, frame_id)
        for k, m in enumerate(msg.markers):
            m.header.stamp.sec, m.header.stamp.nanosec = _SENTINEL_SEC + k, _SENTINEL_NSEC
            p = _sentinel_pose(k)
            m.pose.position.x, m.pose.position.y, m.pose.position.z = p[0:3]
            (m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z,
             m.pose.orientation.w) = p[3:7]
        data = serialize_message(msg)
        self._stamp_at = [_find_once(data, _STAMP.pack(_SENTINEL_SEC + k, _SENTINEL_NSEC),
                                     f'the stamp of marker {k}') for k in range(self.n)]
        self._pose_at = [_find_once(data, _POSE.pack(*_sentinel_pose(k)),
                                    f'the pose of marker {k}') for k in range(self.n)]
        self._buf = bytearray(data)
        # CDR aligns a double to 8 and an int32 to 4 bytes from the payload's start, after the
        # 4-byte encapsulation header: every pose is 7 doubles of one float64 view, every stamp
        # two words of one int32 view (nanosec < 2**31), written in one numpy assignment each.
        if any((at - 4) % 8 for at in self._pose_at) or any((at - 4) % 4 for at in self._stamp_at):
            raise ValueError('the scene template is not CDR-aligned as expected.')
        self._doubles = np.frombuffer(self._buf, dtype='<f8', offset=4,
                                      count=(len(self._buf) - 4) // 8)
        self._words = np.frombuffer(self._buf, dtype='<i4', offset=4,
                                    count=(len(self._buf) - 4) // 4)
        self._pose_index = (np.array(self._pose_at)[:, None] - 4) // 8 + np.arange(7)
        self._sec_index = (np.array(self._stamp_at) - 4) // 4
        self._words[self._sec_index] = 0  # a valid message even before the first encode
        self._words[self._sec_index + 1] = 0
        self._doubles[self._pose_index] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)

    def encode(self, sec: int, nanosec: int, poses: np.ndarray) -> bytes:
        """Return the serialised MarkerArray; ``poses`` rows are [x, y, z, qx, qy, qz, qw]."""
        if poses.shape != (self.n, 7):
            raise ValueError(f'the scene has {self.n} markers, got poses of shape '
                             f'{poses.shape}.')
        self._words[self._sec_index] = sec
        self._words[self._sec_index + 1] = nanosec
        self._doubles[self._pose_index] = poses
        return bytes(self._buf)
