"""The ROS side of bags, shared by recorder_node and player_node.

rclpy ``QoSProfile`` <-> the bag's :class:`QosRecord`, the QoS a recorder requests from what
the publishers offer, the QoS a player offers from what was recorded, and which topics are
hidden. rosbag2's adaptive QoS (``rosbag2_transport/qos.cpp``) is the model; where this
differs, the docstrings say why.
"""

from typing import Sequence

from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

from neony_ros.bag import QosRecord


def qos_to_record(qos: QoSProfile) -> QosRecord:
    """Return the rosbag2 form of a profile (as ``get_publishers_info_by_topic`` reports it).

    The graph does not carry a publisher's history or depth: they come out as ``unknown``
    and 0, and rosbag2 records them so too.
    """
    return QosRecord(
        history=_name(qos.history), depth=int(qos.depth),
        reliability=_name(qos.reliability), durability=_name(qos.durability),
        deadline_ns=qos.deadline.nanoseconds, lifespan_ns=qos.lifespan.nanoseconds,
        liveliness=_name(qos.liveliness),
        liveliness_lease_duration_ns=qos.liveliness_lease_duration.nanoseconds,
        avoid_ros_namespace_conventions=bool(qos.avoid_ros_namespace_conventions))


def record_to_qos(record: QosRecord) -> QoSProfile:
    """Return the rclpy profile of a recorded one (``unknown`` history becomes keep-last)."""
    history = HistoryPolicy[record.history.upper()]
    if history == HistoryPolicy.UNKNOWN:
        history = HistoryPolicy.KEEP_LAST
    return QoSProfile(
        history=history, depth=max(1, record.depth),
        reliability=ReliabilityPolicy[record.reliability.upper()],
        durability=DurabilityPolicy[record.durability.upper()],
        deadline=Duration(nanoseconds=record.deadline_ns),
        lifespan=Duration(nanoseconds=record.lifespan_ns),
        liveliness=LivelinessPolicy[record.liveliness.upper()],
        liveliness_lease_duration=Duration(nanoseconds=record.liveliness_lease_duration_ns),
        avoid_ros_namespace_conventions=record.avoid_ros_namespace_conventions)


def _name(policy) -> str:
    return policy.name.lower()


def request_for_offers(offers: Sequence[QoSProfile], depth: int) -> QoSProfile:
    """Return a subscription QoS that matches every offered one and loses nothing it can keep.

    As rosbag2: reliable only if every publisher is reliable (a reliable request does not
    match a best-effort offer), transient-local only if every publisher offers it (so a latched
    value is received; a transient-local request does not match a volatile offer), deadline
    and liveliness left unspecified (compatible with any offer). Unlike rosbag2's depth 10,
    the history is ``depth`` deep: a Python recorder can fall behind a burst for a while, and a
    keep-last reader overwrites what it has not taken.
    """
    reliable = bool(offers) and all(q.reliability == ReliabilityPolicy.RELIABLE for q in offers)
    latched = bool(offers) and all(
        q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offers)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def offer_for_records(records: Sequence[QosRecord], depth: int) -> QoSProfile:
    """Return the publisher QoS a player offers for a topic recorded with these offers.

    One recorded profile (or several alike): that profile again, with a keep-last history
    ``depth`` deep (the graph never told the recorder the original depth; rosbag2 uses 10).
    Mixed profiles: the offer that every original subscriber accepted too, reliable and,
    if any publisher offered it, transient-local (rosbag2 falls back to its default offer,
    reliable and volatile, and loses the latched value).
    """
    if not records:
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
    first = records[0]
    alike = all((r.reliability, r.durability, r.deadline_ns, r.liveliness,
                 r.liveliness_lease_duration_ns) == (
                     first.reliability, first.durability, first.deadline_ns,
                     first.liveliness, first.liveliness_lease_duration_ns) for r in records)
    if alike:
        qos = record_to_qos(first)
        qos.history, qos.depth = HistoryPolicy.KEEP_LAST, depth
        return qos
    latched = any(r.durability == 'transient_local' for r in records)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def is_hidden(topic: str) -> bool:
    """Whether a topic is hidden by ROS convention (a name part starting with ``_``)."""
    return any(part.startswith('_') for part in topic.split('/'))


def selects(topic: str, topics: Sequence[str] = (), exclude: Sequence = ()) -> bool:
    """Whether a recorder set to ``topics`` (empty: all) and ``exclude`` records ``topic``.

    ``exclude`` holds compiled regular expressions (``re.search``); hidden topics are left out
    unless named. The recorder node and the launcher (which waits for it) decide alike.
    """
    if topics:
        if topic not in topics:
            return False
    elif is_hidden(topic):
        return False
    return not any(p.search(topic) for p in exclude)
