"""The sim's pre-serialised messages are the CDR any ROS 2 reader expects.

Checked byte for byte against an independent CDR implementation (``rosbags``, which zeroes
padding as the encoders do) and read back with rclpy's own deserializer.
"""

from diagnostic_msgs.msg import DiagnosticStatus
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import get_typestore, Stores
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64

from neony_ros.joints import ARM_JOINT_NAMES, LEG_JOINT_NAMES
from neony_ros.ros.wire import (
    ClockWire,
    decode_diagnostic_status,
    DiagnosticStatusWire,
    JointStateWire,
    OdometryWire,
    scalar_bytes,
)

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


def test_joint_targets_bytes_hold_positions_only_like_an_independent_cdr_writer():
    names = LEG_JOINT_NAMES + ARM_JOINT_NAMES
    wire = JointStateWire(names, arrays=1)
    q = np.linspace(-1.0, 1.0, len(names))
    data = wire.encode(7, 5_000_000, q)
    empty = np.zeros(0)
    assert data == rosbags_joint_state(names, 7, 5_000_000, q, empty, empty, '')
    back = deserialize_message(data, JointState)
    assert list(back.position) == q.tolist() and list(back.velocity) == [] == list(back.effort)


@pytest.mark.parametrize('values', [
    {'status': 'rejected'},
    {'status': 'done', 'touched': 'false', 'advance_m': '-0.0012345678901234567',
     'target_left_knee_rad': '1.104793', 'k': ''},
    {}])
@pytest.mark.parametrize('name,message', [('/walking/ab12cd34/7', 'motion done.'), ('', ''),
                                          ('x', 'rejected a trajectory: ümlaut, 3 chars')])
def test_a_result_is_the_cdr_of_an_independent_writer_and_reads_back_both_ways(
        values, name, message):
    t = STORE.types
    wire = DiagnosticStatusWire()
    for level in (0, 1, 2):
        data = wire.encode(level, name, message, 'sim', values)
        theirs = t['diagnostic_msgs/msg/DiagnosticStatus'](
            level=level, name=name, message=message, hardware_id='sim',
            values=[t['diagnostic_msgs/msg/KeyValue'](key=k, value=v)
                    for k, v in values.items()])
        assert data == bytes(STORE.serialize_cdr(theirs,
                                                 'diagnostic_msgs/msg/DiagnosticStatus'))
        back = deserialize_message(data, DiagnosticStatus)
        assert (ord(back.level), back.name, back.message, back.hardware_id) == (
            level, name, message, 'sim')
        assert {kv.key: kv.value for kv in back.values} == values
        assert decode_diagnostic_status(data) == (level, name, message, 'sim', values)
        # and rclpy's own bytes (end padding, garbage in the padding) read the same
        assert decode_diagnostic_status(serialize_message(back)) == decode_diagnostic_status(
            data)


def test_a_result_in_another_encoding_is_refused():
    data = bytearray(DiagnosticStatusWire().encode(0, 'a', 'b', 'c', {'k': 'v'}))
    data[1] = 0  # big-endian CDR
    with pytest.raises(ValueError):
        decode_diagnostic_status(bytes(data))


def test_odometry_bytes_match_an_independent_cdr_writer_and_read_back_in_rclpy():
    t = STORE.types
    wire = OdometryWire('world', 'torso')
    position, quat, linear, angular = (0.1, -0.2, 0.33), (0.9, 0.1, -0.3, 0.2), (1, 2, 3), (
        -4, 5.5, 6e-9)
    data = wire.encode(3, 999, position, quat, linear, angular)
    w, x, y, z = quat
    vec, zero = t['geometry_msgs/msg/Vector3'], np.zeros(36)
    theirs = t['nav_msgs/msg/Odometry'](
        header=t['std_msgs/msg/Header'](stamp=t['builtin_interfaces/msg/Time'](sec=3,
                                                                                nanosec=999),
                                        frame_id='world'),
        child_frame_id='torso',
        pose=t['geometry_msgs/msg/PoseWithCovariance'](
            pose=t['geometry_msgs/msg/Pose'](
                position=t['geometry_msgs/msg/Point'](x=0.1, y=-0.2, z=0.33),
                orientation=t['geometry_msgs/msg/Quaternion'](x=x, y=y, z=z, w=w)),
            covariance=zero),
        twist=t['geometry_msgs/msg/TwistWithCovariance'](
            twist=t['geometry_msgs/msg/Twist'](linear=vec(x=1.0, y=2.0, z=3.0),
                                               angular=vec(x=-4.0, y=5.5, z=6e-9)),
            covariance=zero))
    assert data == bytes(STORE.serialize_cdr(theirs, 'nav_msgs/msg/Odometry'))
    back = deserialize_message(data, Odometry)
    o = back.pose.pose.orientation
    assert (o.w, o.x, o.y, o.z) == quat and back.child_frame_id == 'torso'
    assert back.twist.twist.angular.z == 6e-9


def test_bool_and_float64_bytes_match_an_independent_cdr_writer():
    t = STORE.types
    for value in (True, False):
        data = scalar_bytes('?', value)
        assert data == bytes(STORE.serialize_cdr(t['std_msgs/msg/Bool'](data=value),
                                                 'std_msgs/msg/Bool'))
        assert deserialize_message(data, Bool).data is value
    data = scalar_bytes('d', 0.123456789)
    assert data == bytes(STORE.serialize_cdr(t['std_msgs/msg/Float64'](data=0.123456789),
                                             'std_msgs/msg/Float64'))
    assert deserialize_message(data, Float64).data == 0.123456789
