"""The sim's pre-serialised /clock and /joint_states are the CDR any ROS 2 reader expects.

Checked byte for byte against an independent CDR implementation (``rosbags``, which zeroes
padding as the encoders do) and read back with rclpy's own deserializer.
"""

import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from rosbags.typesys import get_typestore, Stores
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from neony_ros.joints import ARM_JOINT_NAMES, LEG_JOINT_NAMES
from neony_ros.nodes.wire import ClockWire, JointStateWire

STORE = get_typestore(Stores.ROS2_JAZZY)
STAMPS = [(0, 0), (12, 5_000_000), (2**31 - 1, 999_999_999)]


def rosbags_joint_state(names, sec, nanosec, q, v, e, frame_id) -> bytes:
    t = STORE.types
    msg = t['sensor_msgs/msg/JointState'](
        header=t['std_msgs/msg/Header'](
            stamp=t['builtin_interfaces/msg/Time'](sec=sec, nanosec=nanosec),
            frame_id=frame_id),
        name=list(names), position=q, velocity=v, effort=e)
    return bytes(STORE.serialize_cdr(msg, 'sensor_msgs/msg/JointState'))


@pytest.mark.parametrize('names,frame_id', [
    (LEG_JOINT_NAMES + ARM_JOINT_NAMES, ''), (('a',), 'world'),
    (('hip', 'knee_long_name', 'x'), 'base_link_')])
def test_joint_state_bytes_match_an_independent_cdr_writer_and_read_back_in_rclpy(
        names, frame_id):
    wire = JointStateWire(names, frame_id)
    rng = np.random.default_rng(3)
    for sec, nanosec in STAMPS:
        q, v, e = (rng.normal(size=len(names)) * 10 for _ in range(3))
        data = wire.encode(sec, nanosec, q, v, e)
        assert data == rosbags_joint_state(names, sec, nanosec, q, v, e, frame_id)
        back = deserialize_message(data, JointState)
        assert list(back.name) == list(names) and back.header.frame_id == frame_id
        assert (back.header.stamp.sec, back.header.stamp.nanosec) == (sec, nanosec)
        assert (list(back.position), list(back.velocity), list(back.effort)) == (
            q.tolist(), v.tolist(), e.tolist())


def test_clock_bytes_match_an_independent_cdr_writer_and_read_back_in_rclpy():
    wire = ClockWire()
    t = STORE.types
    for sec, nanosec in STAMPS:
        msg = t['rosgraph_msgs/msg/Clock'](
            clock=t['builtin_interfaces/msg/Time'](sec=sec, nanosec=nanosec))
        assert wire.encode(sec, nanosec) == bytes(
            STORE.serialize_cdr(msg, 'rosgraph_msgs/msg/Clock'))
        back = deserialize_message(wire.encode(sec, nanosec), Clock)
        assert (back.clock.sec, back.clock.nanosec) == (sec, nanosec)


def test_a_joint_state_array_of_the_wrong_length_is_refused_with_a_sentence():
    wire = JointStateWire(('a', 'b'))
    with pytest.raises(ValueError, match='must hold 2 values, got 3'):
        wire.encode(0, 0, np.zeros(2), np.zeros(3), np.zeros(2))
