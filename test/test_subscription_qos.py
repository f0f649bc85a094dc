"""Every subscription hears a plain default-QoS publisher and still gets a latched value.

The nodes subscribe through ``interfaces.subscribe`` (``Topic.sub_qos``); these tests check
that mechanism for every topic, and that the running nodes' subscriptions are exactly it.
The decision node hearing a default-QoS ``/object/distance`` from another process is in
test_node_processes.py.
"""

import pytest
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64

from harness import Graph
from neony_ros.ros import topics as ifc

TOPICS = [t for t in vars(ifc).values() if isinstance(t, ifc.Topic)]
LATCHED = [t for t in TOPICS if t.qos.durability == DurabilityPolicy.TRANSIENT_LOCAL]


@pytest.fixture
def graph():
    g = Graph()
    g.publisher_node = g.add(Node('plain_client', context=g.context))
    yield g
    g.close()


@pytest.mark.parametrize('topic', TOPICS, ids=lambda t: t.name)
def test_a_default_qos_publisher_that_comes_later_is_heard(graph, topic):
    got = []
    ifc.subscribe(graph.probe, topic, got.append)
    graph.spin_until(lambda: False, 0.2)  # the subscription exists before any publisher
    pub = graph.publisher_node.create_publisher(topic.type, topic.name, 10)
    assert graph.spin_until(lambda: pub.get_subscription_count() > 0, 5.0), \
        f'a default-QoS publisher of {topic.name} matched no subscription'
    pub.publish(topic.type())
    assert graph.spin_until(lambda: got, 5.0), topic.name


@pytest.mark.parametrize('topic', LATCHED, ids=lambda t: t.name)
def test_a_latched_value_reaches_a_late_subscriber_once(graph, topic):
    pub = graph.publisher_node.create_publisher(topic.type, topic.name, topic.qos)
    pub.publish(topic.type())
    graph.spin_until(lambda: False, 0.2)
    got = []
    ifc.subscribe(graph.probe, topic, got.append)
    assert graph.spin_until(lambda: got, 5.0), f'no latched {topic.name} for a late subscriber'
    for n in range(2, 5):  # a live sample reaches both readers and is delivered once
        pub.publish(topic.type())
        assert graph.spin_until(lambda: len(got) >= n, 5.0), (n, len(got))
    graph.spin_until(lambda: False, 0.3)
    assert len(got) == 4, len(got)


def test_every_node_subscribes_with_the_topic_s_sub_qos():
    from neony_ros.nodes.affect import AffectNode
    from neony_ros.nodes.decision import DecisionNode
    from neony_ros.nodes.reaching import ReachingNode
    from neony_ros.nodes.sim import SimNode
    from neony_ros.nodes.walking import WalkingNode

    g = Graph()
    try:
        nodes = [g.add(cls(context=g.context))
                 for cls in (SimNode, ReachingNode, WalkingNode, AffectNode, DecisionNode)]
        names = {n.get_name() for n in nodes}
        seen = {}

        def discovered():
            for topic in TOPICS:
                for info in g.probe.get_subscriptions_info_by_topic(topic.name):
                    if info.node_name in names:
                        seen.setdefault((info.node_name, topic.name), set()).add(
                            (info.qos_profile.reliability, info.qos_profile.durability))
            return ('decision', ifc.OBJECT_DISTANCE.name) in seen
        assert g.spin_until(discovered, 10.0), seen
        g.spin_until(lambda: False, 0.5)
        discovered()
    finally:
        g.close()
    by_name = {t.name: t for t in TOPICS}
    for (node, name), profiles in seen.items():
        wanted = {(q.reliability, q.durability) for q in by_name[name].sub_qos}
        assert profiles == wanted, (node, name, profiles)
        assert (ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE) in profiles, (node, name)
    subscribed = {name for _, name in seen}
    assert {ifc.OBJECT_DISTANCE.name, ifc.AFFECT_STATE.name, ifc.OUTCOME.name,
            ifc.JOINT_TRAJECTORY.name} <= subscribed, subscribed


def test_best_available_qos_does_not_hear_a_default_publisher_that_comes_later(graph):
    """Why ``sub_qos`` is two readers, not rclpy's BEST_AVAILABLE (Fast DDS, rclpy 7.1).

    BEST_AVAILABLE is resolved once, from the publishers discovered when the subscription is
    created: with none yet it becomes transient-local, and a later default-QoS publisher is
    refused as incompatible. Should this test ever fail, BEST_AVAILABLE could replace it.
    """
    best = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_AVAILABLE,
                      durability=DurabilityPolicy.BEST_AVAILABLE)
    got = []
    graph.probe.create_subscription(Float64, '/best_available_probe', got.append, best)
    graph.spin_until(lambda: False, 0.2)
    pub = graph.publisher_node.create_publisher(Float64, '/best_available_probe', 10)
    for _ in range(10):
        pub.publish(Float64(data=1.0))
        graph.spin_until(lambda: got, 0.1)
    assert not got and pub.get_subscription_count() == 0


def test_a_default_qos_publisher_draws_no_incompatible_qos_warning_from_our_subscription(
        graph, capfd):
    """A plain publisher of a latched topic is heard without a QoS warning from our side.

    The transient-local reader of the pair does not match a volatile writer by design; only a
    writer that no reader matches (here a best-effort one) is warned about.
    """
    warning = 'offering incompatible QoS'
    got = []
    ifc.subscribe(graph.probe, ifc.OBJECT_DISTANCE, got.append)
    plain = graph.publisher_node.create_publisher(Float64, ifc.OBJECT_DISTANCE.name, 10)
    plain.publish(Float64(data=0.3))
    assert graph.spin_until(lambda: got, 5.0)
    graph.spin_until(lambda: False, 0.3)  # discovery of every reader-writer pair
    assert warning not in capfd.readouterr().err
    best_effort = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    graph.publisher_node.create_publisher(Float64, ifc.OBJECT_DISTANCE.name, best_effort)
    said = []
    assert graph.spin_until(lambda: said.append(capfd.readouterr().err) or
                            any(warning in e for e in said), 5.0)


def test_an_in_order_reader_that_matches_late_gets_the_history_then_the_rest_in_order(graph):
    """neony_launch's reading of a run: the k-th /experiment/trial tag is the k-th trial.

    Tags sent before the reader matched (they arrive as the writer's history) and those sent
    while it matches all arrive, each once, in the order they were sent.
    """
    topic = ifc.EXPERIMENT_TRIAL
    pub = graph.publisher_node.create_publisher(topic.type, topic.name, topic.qos)
    sent = [[1, k] for k in range(1, 31)]
    for tag in sent[:20]:
        pub.publish(topic.type(data=tag))
    got = []
    reader = ifc.subscribe_in_order(graph.probe, topic, lambda m: got.append(list(m.data)),
                                    depth=1000)
    for tag in sent[20:]:  # while the reader is being matched
        pub.publish(topic.type(data=tag))
        graph.spin_until(lambda: False, 0.01)
    assert graph.spin_until(lambda: len(got) >= len(sent), 5.0), len(got)
    graph.spin_until(lambda: False, 0.2)
    assert got == sent
    assert reader.get_publisher_count() == 1
