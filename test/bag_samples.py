"""Known messages on several types and QoS, as the bytes a recorder receives, for bag tests.

The bytes come from DDS (a publisher and a raw subscription in one process), not from
``rclpy.serialization.serialize_message``: with rmw_fastrtps that function returns the
estimated serialized size, so a message with unbounded sequences carries 8 uninitialised bytes
after its CDR end, which strict CDR readers such as ``rosbags`` reject. A raw subscription (the
recorder's input) gets the exact CDR.
"""

from dataclasses import dataclass

from geometry_msgs.msg import Point, Pose, PoseWithCovariance, Quaternion
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension, MultiArrayLayout, String

from neony_ros.bag import QosRecord
from neony_ros.ros.inprocess import InProcessGraph

T0 = 1_765_000_000_000_000_000  # a log time in 2025, in ns since the epoch


@dataclass
class Sample:
    """One topic's messages and the QoS its publisher offered."""

    topic: str
    type_name: str
    qos: list[QosRecord]
    messages: list


def samples() -> list[Sample]:
    """Five topics of five types, each with its own offered QoS."""
    odom = []
    for i in range(4):
        o = Odometry()
        o.header.frame_id = 'odom'
        o.header.stamp.sec = 100 + i
        o.child_frame_id = 'base'
        o.pose = PoseWithCovariance(pose=Pose(position=Point(x=0.1 * i, y=-0.2, z=0.3),
                                              orientation=Quaternion(w=1.0)))
        o.pose.covariance[0] = 0.01 * (i + 1)
        o.twist.twist.linear.x = 0.5 * i
        odom.append(o)
    layout = MultiArrayLayout(dim=[MultiArrayDimension(label='q', size=3, stride=3)])
    return [
        Sample('/affect/frustration', 'std_msgs/msg/Float64',
               [QosRecord(depth=1000, durability='transient_local')],
               [Float64(data=v) for v in (0.0, 0.632, 0.865, -1.5, 1e-300)]),
        Sample('/joint_states', 'sensor_msgs/msg/JointState',
               [QosRecord(depth=100)],
               [JointState(name=['hip', 'knee'][:n], position=[0.1 * k for k in range(n)],
                           velocity=[1.0] * n, effort=[]) for n in (0, 1, 2, 2)]),
        Sample('/neony/odom', 'nav_msgs/msg/Odometry',
               [QosRecord(depth=5, reliability='best_effort')], odom),
        Sample('/neony/log', 'std_msgs/msg/String',
               [QosRecord(depth=1, durability='transient_local'),
                QosRecord(history='keep_all', depth=0, deadline_ns=1_500_000_000,
                          lifespan_ns=250, liveliness='manual_by_topic',
                          liveliness_lease_duration_ns=2_000_000_001,
                          avoid_ros_namespace_conventions=True)],
               [String(data=s) for s in ('hello', '', 'ünïcødé ✓', 'x' * 3000)]),
        Sample('/q', 'std_msgs/msg/Float64MultiArray', [QosRecord(history='keep_all', depth=0)],
               [Float64MultiArray(layout=layout, data=[float(i), 2.0, -3.5]) for i in range(3)]),
    ]


def wire_bytes(sample_list: list[Sample], timeout_s: float = 20.0) -> dict[str, list[bytes]]:
    """Publish every sample message and return the raw CDR received per topic, in order."""
    graph = InProcessGraph(probe_name='bag_samples')
    try:
        node = graph.add(Node('bag_samples_pub', context=graph.context))
        qos = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
        got: dict[str, list[bytes]] = {s.topic: [] for s in sample_list}
        pubs = []
        for s in sample_list:
            cls = type(s.messages[0])
            graph.probe.create_subscription(cls, s.topic, got[s.topic].append, qos, raw=True)
            pubs.append(node.create_publisher(cls, s.topic, qos))
        if not graph.spin_until(lambda: all(p.get_subscription_count() for p in pubs),
                                timeout_s):
            raise TimeoutError('the raw subscriptions were not matched in time')
        for s, pub in zip(sample_list, pubs):
            for m in s.messages:
                pub.publish(m)
        if not graph.spin_until(lambda: all(len(got[s.topic]) == len(s.messages)
                                            for s in sample_list), timeout_s):
            raise TimeoutError(f'not every sample came back: {[len(v) for v in got.values()]}')
        return got
    finally:
        graph.close()


def interleaved(sample_list: list[Sample], data: dict[str, list[bytes]], step_ns: int = 1000):
    """(topic, bytes, log_time) of all samples, round robin over topics, times increasing."""
    out = []
    queues = {s.topic: list(data[s.topic]) for s in sample_list}
    t = T0
    while any(queues.values()):
        for s in sample_list:
            if queues[s.topic]:
                out.append((s.topic, queues[s.topic].pop(0), t))
                t += step_ns
    return out


def messages_equal(a, b) -> bool:
    """Compare two rclpy messages field by field (arrays compared as lists)."""
    return _plain(a) == _plain(b)


def _plain(msg):
    if hasattr(msg, 'get_fields_and_field_types'):
        return {f: _plain(getattr(msg, f)) for f in msg.get_fields_and_field_types()}
    if isinstance(msg, (list, tuple)) or type(msg).__name__ in ('array', 'ndarray'):
        return [_plain(x) for x in msg]
    return msg


def write_bag(folder, sample_list, stream, **kwargs):
    """Write ``stream`` of ``sample_list``'s topics as a bag in ``folder``; return the writer."""
    from neony_ros.bag import BagWriter
    with BagWriter(folder, **kwargs) as writer:
        for s in sample_list:
            writer.add_topic(s.topic, s.type_name, s.qos)
        for topic, data, t in stream:
            writer.write(topic, data, t)
    return writer
