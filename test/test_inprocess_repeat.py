"""The in-process graph built again and again in one process, in the elation condition.

``make bench`` (bench/end_to_end.py) runs a fresh :class:`InProcessGraph` several times in one
process; some of its elation runs stopped at trial 1.1: "the decision node did not acknowledge
trial 1.1 (ball at ... m, elation True) within 60 s: it holds ... elation 0".

Why: the decision node reads ``/affect/state`` with a reader pair
(neony_ros.ros.topics.Subscriptions): a volatile reader, which gets a live sample at once, and
a transient-local one, to which Fast DDS hands the writer's history later, from its own thread.
When the experimenter's ``elation_mode: on`` reaches the affect node before that history has
arrived, the volatile reader delivers the new state (elation 1) first, then the transient-local
reader delivers the history: the affect node's start-up state (elation 0), new to the pair and
so passed on, then elation 1 again, dropped as a copy. The decision node kept the start-up
state and no further affect update comes before a trial, so every acknowledgement said elation
0.

Here the change of mode is sent right after the decision node joins (what a fast experimenter
does on a loaded machine), in a fresh graph each time, on both executors.
"""

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy

from neony_ros.nodes.affect import AffectNode
from neony_ros.nodes.decision import DecisionNode
from neony_ros.ros import topics as ifc
from neony_ros.ros.executor import executor_class
from neony_ros.ros.inprocess import InProcessGraph
from neony_ros.ros.parameters import set_parameter

GRAPHS = 12  # fresh graphs per executor, one after the other in this process


def _count_deliveries(node, topic):
    """Count what each reader of ``topic`` on ``node`` hands its callback, by durability."""
    counts = {}
    for sub in node.subscriptions:
        if sub.topic_name != topic.name:
            continue
        durability = sub.qos_profile.durability
        counts[durability] = 0

        def counted(msg, info, callback=sub.callback, durability=durability):
            counts[durability] += 1
            return callback(msg, info)
        sub.callback = counted
    assert set(counts) == {DurabilityPolicy.TRANSIENT_LOCAL, DurabilityPolicy.VOLATILE}
    return counts


@pytest.mark.parametrize('executor', ['lean', 'rclpy'])
def test_every_fresh_graph_s_decision_node_holds_the_elation_the_experimenter_set(executor):
    cls = executor_class() if executor == 'lean' else SingleThreadedExecutor
    held = []
    for k in range(GRAPHS):
        graph = InProcessGraph(probe_name='repeat_probe', executor_class=cls)
        try:
            affect = graph.add(AffectNode(context=graph.context))  # publishes elation 0
            decision = graph.add(DecisionNode(context=graph.context))
            counts = _count_deliveries(decision, ifc.AFFECT_STATE)
            # The experimenter's first call of the elation condition: elation_mode on.
            assert set_parameter(affect, 'elation_mode', 'on').successful
            # Both states reach the transient-local reader (history), the new one the volatile.
            assert graph.spin_until(
                lambda: counts[DurabilityPolicy.TRANSIENT_LOCAL] >= 2
                and counts[DurabilityPolicy.VOLATILE] >= 1, 10.0), (
                f'graph {k + 1}: /affect/state deliveries {counts}')
            held.append(decision.affect[3] if decision.affect is not None else None)
        finally:
            graph.close()
    assert held == [True] * GRAPHS, (
        f'elation the decision node held after elation_mode on, graph by graph: {held}')
