"""Pre-serialised messages for the sim node's hot path: the CDR bytes of what it publishes.

rclpy's ``publish(msg)`` converts the Python message to a C struct and serialises it on every
call (12-18 us of CPU per JointState of 14 joints, about 3x the publish of the same message
as bytes). The sim publishes both topics at every state sample, so a lockstep motion pays
that hundreds of times per second of wall time. These encoders lay out the CDR once (XCDR1
little endian, the ROS 2 wire format: 4-byte encapsulation header, each primitive aligned to
its size from the end of that header) and patch only the stamp and the numbers into it;
``Publisher.publish(bytes)`` sends them unchanged. Padding is zeroed, so equal values give
equal bytes (rclpy's serializer leaves whatever was in memory there). test_wire checks the bytes
against an independent CDR implementation (``rosbags``) and rclpy's deserializer.

Besides /clock and /joint_states (every state sample): what a motion's end publishes once per
motion (/neony/joint_targets, /neony/odom, /neony/touch, /neony/fallen, /object/distance and the
motion's result, a DiagnosticStatus of 33 key/value strings, which rclpy converts from 33
Python KeyValue objects in about 0.25 ms), and the reading of a result's bytes by the client.
"""

import struct
from typing import Sequence

import numpy as np

_STAMP = struct.Struct('<iI')  # builtin_interfaces/Time: int32 sec, uint32 nanosec
_STAMP_AT = 4  # after the 4-byte CDR encapsulation header; both types begin with a stamp
_LITTLE_ENDIAN_CDR = b'\x00\x01'  # CDR_LE representation id; two option bytes follow


class ClockWire:
    """rosgraph_msgs/Clock as CDR bytes."""

    def __init__(self):
        self._template = bytearray(_LITTLE_ENDIAN_CDR + b'\x00\x00' + _STAMP.pack(0, 0))

    def encode(self, sec: int, nanosec: int) -> bytes:
        """Return the serialised Clock of ``sec`` s + ``nanosec`` ns."""
        buf = self._template
        _STAMP.pack_into(buf, _STAMP_AT, sec, nanosec)
        return bytes(buf)


class JointStateWire:
    """sensor_msgs/JointState for fixed joint names and frame as CDR bytes.

    Position, velocity and effort hold one float64 per name; with ``arrays=1`` only position
    does (velocity and effort empty, as the sim's /neony/joint_targets).
    """

    def __init__(self, names: Sequence[str], frame_id: str = '', arrays: int = 3):
        n = len(names)
        if n == 0:
            raise ValueError('a JointState template needs at least one joint name.')
        self.n = n
        out = bytearray(_LITTLE_ENDIAN_CDR + b'\x00\x00')
        out.extend(_STAMP.pack(0, 0))  # header.stamp
        _string(out, frame_id)  # header.frame_id
        _aligned(out, 4)
        out.extend(struct.pack('<I', n))  # name
        for name in names:
            _string(out, name)
        if arrays not in (1, 3):
            raise ValueError('a JointState template fills 1 (position) or 3 arrays.')
        self._offsets = []
        for k in range(3):  # position, velocity, effort: uint32 count, then 8-aligned doubles
            _aligned(out, 4)
            if k >= arrays:
                out.extend(struct.pack('<I', 0))
                continue
            out.extend(struct.pack('<I', n))
            _aligned(out, 8)
            self._offsets.append(len(out))
            out.extend(bytes(8 * n))
        self._template = out
        self._view = memoryview(out)
        self._size = 8 * n

    def encode(self, sec: int, nanosec: int, position: np.ndarray, velocity: np.ndarray = None,
               effort: np.ndarray = None) -> bytes:
        """Return the serialised JointState; each array is ``n`` float64 values."""
        buf, view, size = self._template, self._view, self._size
        _STAMP.pack_into(buf, _STAMP_AT, sec, nanosec)
        for at, values in zip(self._offsets, (position, velocity, effort)):
            data = np.ascontiguousarray(values, dtype=np.float64).data.cast('B')
            if data.nbytes != size:
                raise ValueError(f'a JointState array must hold {self.n} values, got '
                                 f'{data.nbytes // 8}.')
            view[at:at + size] = data
        return bytes(buf)


def _aligned(out: bytearray, k: int) -> None:
    """Pad ``out`` with zeros to a multiple of ``k`` counted from the end of the CDR header."""
    out.extend(b'\x00' * (-(len(out) - 4) % k))


def _string(out: bytearray, text: str) -> None:
    """Append a CDR string at the next 4-aligned place (:func:`_padded`)."""
    _aligned(out, 4)
    out.extend(_padded(text))


def scalar_bytes(fmt: str, value) -> bytes:
    """Return a message of one primitive field (std_msgs/Bool ``'?'``, Float64 ``'d'``)."""
    return _LITTLE_ENDIAN_CDR + b'\x00\x00' + struct.pack('<' + fmt, value)


class DiagnosticStatusWire:
    """diagnostic_msgs/DiagnosticStatus as CDR bytes, and read back (the motion results).

    Every string after ``level`` starts 4-aligned (the level byte and 3 bytes of padding come
    first), so each string is its length, its bytes, a NUL and zeros up to a multiple of 4; the
    message ends at the last NUL. The keys' encodings are kept between calls (a result's 33 keys
    are always the same).
    """

    def __init__(self):
        self._keys = {}

    def encode(self, level: int, name: str, message: str, hardware_id: str,
               values: dict) -> bytes:
        """Return the serialised status; ``values`` maps key to value strings, in order."""
        parts = [_LITTLE_ENDIAN_CDR, bytes((0, 0, level & 0xFF, 0, 0, 0)), _padded(name),
                 _padded(message), _padded(hardware_id), _U32.pack(len(values))]
        keys = self._keys
        for key, value in values.items():
            encoded = keys.get(key)
            if encoded is None:
                encoded = keys[key] = _padded(key)
            parts.append(encoded)
            parts.append(_padded(value))
        out = b''.join(parts)
        if not values:  # it ends with the count, 4-aligned
            return out
        pad = -(len(value.encode()) + 1) % 4  # the last string's padding: not sent
        return out[:len(out) - pad] if pad else out


def _padded(text: str) -> bytes:
    """Return a CDR string padded with zeros to a multiple of 4 bytes."""
    data = text.encode()
    n = len(data) + 1
    return _U32.pack(n) + data + b'\x00' * (1 + (-n) % 4)


_U32 = struct.Struct('<I')


def decode_diagnostic_status(data) -> tuple[int, str, str, str, dict]:
    """Read (level, name, message, hardware_id, {key: value}) from a DiagnosticStatus's CDR.

    Only little-endian CDR (what every ROS 2 Jazzy writer sends); anything else raises
    ValueError.
    """
    data = bytes(data)
    if data[:2] != _LITTLE_ENDIAN_CDR:
        raise ValueError('not little-endian CDR')
    at = 5
    level = data[4]

    def string() -> str:
        nonlocal at
        at += -(at - 4) % 4
        (n,) = _U32.unpack_from(data, at)
        text = data[at + 4:at + 3 + n].decode()
        at += 4 + n
        return text

    name, message, hardware_id = string(), string(), string()
    at += -(at - 4) % 4
    (count,) = _U32.unpack_from(data, at)
    at += 4
    values = {}
    for _ in range(count):
        key = string()
        values[key] = string()
    return level, name, message, hardware_id, values


class OdometryWire:
    """nav_msgs/Odometry for fixed frames as CDR bytes: stamp, pose and twist patched in.

    The covariances stay zero (unknown), as the sim has always sent them.
    """

    def __init__(self, frame_id: str, child_frame_id: str):
        out = bytearray(_LITTLE_ENDIAN_CDR + b'\x00\x00')
        out.extend(_STAMP.pack(0, 0))
        _string(out, frame_id)
        _string(out, child_frame_id)
        _aligned(out, 8)
        self._pose_at = len(out)  # position xyz, orientation xyzw
        out.extend(bytes(8 * (7 + 36)))
        self._twist_at = len(out)  # linear xyz, angular xyz
        out.extend(bytes(8 * (6 + 36)))
        self._template = out

    def encode(self, sec: int, nanosec: int, position, quaternion_wxyz, linear,
               angular) -> bytes:
        """Return the serialised Odometry (``quaternion_wxyz`` in MuJoCo's order)."""
        buf = self._template
        _STAMP.pack_into(buf, _STAMP_AT, sec, nanosec)
        w, x, y, z = quaternion_wxyz
        _POSE7.pack_into(buf, self._pose_at, *position, x, y, z, w)
        _TWIST6.pack_into(buf, self._twist_at, *linear, *angular)
        return bytes(buf)


_POSE7 = struct.Struct('<7d')
_TWIST6 = struct.Struct('<6d')
