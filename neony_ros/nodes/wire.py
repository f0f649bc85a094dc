"""Pre-serialised messages for the sim node's hot path: /clock and /joint_states as CDR bytes.

rclpy's ``publish(msg)`` converts the Python message to a C struct and serialises it on every
call (measured here: 12-18 us of CPU per JointState of 14 joints, about 3x the publish of the
same message as bytes). The sim publishes both topics at every state sample, so a lockstep
motion pays that hundreds of times per second of wall time. These encoders lay out the CDR
once (XCDR1 little endian, the ROS 2 wire format: 4-byte encapsulation header, each primitive
aligned to its size from the end of that header) and patch only the stamp and the numbers into
it; ``Publisher.publish(bytes)`` sends them unchanged. Padding is zeroed, so equal values give
equal bytes (rclpy's serializer leaves whatever was in memory there). test_wire checks the bytes
against an independent CDR implementation (``rosbags``) and rclpy's deserializer.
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

    Position, velocity and effort always hold one float64 per name.
    """

    def __init__(self, names: Sequence[str], frame_id: str = ''):
        n = len(names)
        if n == 0:
            raise ValueError('a JointState template needs at least one joint name.')
        self.n = n
        out = bytearray(_LITTLE_ENDIAN_CDR + b'\x00\x00')

        def align(k: int) -> None:  # alignment counts from the end of the 4-byte header
            out.extend(b'\x00' * (-(len(out) - 4) % k))

        def string(text: str) -> None:
            data = text.encode() + b'\x00'
            align(4)
            out.extend(struct.pack('<I', len(data)) + data)

        out.extend(_STAMP.pack(0, 0))  # header.stamp
        string(frame_id)  # header.frame_id
        align(4)
        out.extend(struct.pack('<I', n))  # name
        for name in names:
            string(name)
        self._offsets = []
        for _ in range(3):  # position, velocity, effort: uint32 count, then 8-aligned doubles
            align(4)
            out.extend(struct.pack('<I', n))
            align(8)
            self._offsets.append(len(out))
            out.extend(bytes(8 * n))
        self._template = out
        self._view = memoryview(out)
        self._size = 8 * n

    def encode(self, sec: int, nanosec: int, position: np.ndarray, velocity: np.ndarray,
               effort: np.ndarray) -> bytes:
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
