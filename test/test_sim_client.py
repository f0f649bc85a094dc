"""The sim's motion results and the shared SimClient: every motion has an owner.

A sim_node process that is killed and restarted between two reaches or two walking episodes,
two commanders at once, twenty reaches in a row, and an idle sim seen by a late subscriber.
"""

import signal

import pytest
from rclpy.node import Node
from std_srvs.srv import Trigger

from harness import CONFIG, executable, Graph, start_process, stop_process
from neony_ros.joints import ARM_JOINT_NAMES, LEG_JOINT_NAMES
from neony_ros.nodes.reaching import ReachingNode
from neony_ros.nodes.sim import SimNode
from neony_ros.nodes.walking import WalkingNode
from neony_ros.physics import gait
from neony_ros.ros import topics as ifc
from neony_ros.ros.messages import stamp_ns
from neony_ros.ros.sim_client import SimClient, SimError

CLOSE_M = 0.17  # inside the reach (docs/physics.md): every reach there touches


def start_sim(*params):
    """Start a sim_node process and wait until it says it is ready."""
    argv = [executable('sim_node'), '--ros-args', '--params-file', CONFIG]
    for p in params:
        argv += ['-p', p]
    proc = start_process(argv)
    lines = []
    for line in proc.stdout:
        lines.append(line)
        if 'ready:' in line:
            return proc
    raise AssertionError(f'sim_node did not start: {"".join(lines)}')


def kill(proc) -> None:
    """Kill a process the hard way (no clean shutdown: its DDS readers linger)."""
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=10.0)


def run(graph, coroutine, timeout_s=30.0):
    """Run a coroutine on the graph's executor and return its result (or raise its error)."""
    task = graph.executor.create_task(coroutine)
    assert graph.spin_until(task.done, timeout_s)
    return task.result()


@pytest.fixture
def graph():
    g = Graph()
    yield g
    g.close()


def test_twenty_reaches_in_a_row_all_touch_and_the_robot_never_falls(graph):
    """Reaches start from the commanded hips, so twenty in a row without a reset never drift."""
    sim = graph.add(SimNode(context=graph.context, parameter_overrides=[
        _param('object_distance_m', CLOSE_M)]))
    reaching = graph.add(ReachingNode(context=graph.context))
    client = graph.probe.create_client(Trigger, ifc.REACH.name)
    hips0 = [sim.robot.targets()[h] for h in ('left_hip_pitch', 'right_hip_pitch')]
    for i in range(20):
        response = graph.call(client, Trigger.Request(), 30.0)
        assert response.success, f'reach {i + 1}: {response.message}'
        assert not any(o.fell for o in reaching.last_outcomes), f'reach {i + 1} fell'
        assert not sim.robot.fallen()
    assert [sim.robot.targets()[h] for h in ('left_hip_pitch', 'right_hip_pitch')] == hips0


def _param(name, value):
    from rclpy.parameter import Parameter
    return Parameter(name, value=value)


def test_two_commanders_at_once_each_get_their_own_result(graph):
    """Two clients send motions of different lengths at the same time: each gets its own."""
    graph.add(SimNode(context=graph.context))
    a_node = graph.add(Node('commander_a', context=graph.context))
    b_node = graph.add(Node('commander_b', context=graph.context))
    a, b = SimClient(a_node), SimClient(b_node)
    arms = [0.3] * len(ARM_JOINT_NAMES)
    legs = [float(v) for v in gait.posture_rad('P1')]
    task_a = graph.executor.create_task(a.move(ARM_JOINT_NAMES, [0.5], [arms], 'arm move', 10.0))
    task_b = graph.executor.create_task(b.move(LEG_JOINT_NAMES, [1.0], [legs], 'leg move', 10.0))
    assert graph.spin_until(lambda: task_a.done() and task_b.done(), 20.0)
    ra, rb = task_a.result(), task_b.result()
    assert ra.command_id != rb.command_id
    assert ra.end_ns - ra.start_ns == 500_000_000
    assert rb.end_ns - rb.start_ns == 1_000_000_000
    # The sim queues them: one ran after the other, never both at once.
    assert ra.end_ns <= rb.start_ns or rb.end_ns <= ra.start_ns


def test_a_rejected_motion_fails_its_sender_with_the_sims_sentence(graph):
    graph.add(SimNode(context=graph.context))
    client = SimClient(graph.probe)
    with pytest.raises(SimError, match=r"the bad move was rejected: .*'left_elbow' is outside"):
        run(graph, client.move(['left_elbow'], [0.5], [[3.0]], 'bad move', 10.0))


def test_an_idle_sim_republishes_its_held_state_for_a_late_subscriber(graph):
    """A late subscriber gets /clock, /joint_states and /neony/odom within 1 s; time stands."""
    proc = start_sim()
    try:
        seen = {t.name: [] for t in (ifc.CLOCK, ifc.JOINT_STATES, ifc.ODOM)}
        subs = [graph.probe.create_subscription(t.type, t.name, seen[t.name].append, t.qos)
                for t in (ifc.CLOCK, ifc.JOINT_STATES, ifc.ODOM)]
        assert graph.spin_until(lambda: all(s.get_publisher_count() for s in subs), 10.0)
        assert graph.spin_until(lambda: all(seen.values()), 1.0), \
            {k: len(v) for k, v in seen.items()}
        assert graph.spin_until(lambda: all(len(v) >= 3 for v in seen.values()), 3.0)
        stamps = {stamp_ns(m.clock) for m in seen[ifc.CLOCK.name]}
        stamps |= {stamp_ns(m.header.stamp) for m in seen[ifc.JOINT_STATES.name]}
        stamps |= {stamp_ns(m.header.stamp) for m in seen[ifc.ODOM.name]}
        assert stamps == {0}  # nothing moved: every republished stamp is the held one
        positions = {tuple(m.position) for m in seen[ifc.JOINT_STATES.name]}
        assert len(positions) == 1
    finally:
        out = stop_process(proc)
    assert proc.returncode == 0, out


def call_twice_around_a_restart(graph, service: str, params=()):
    """Call ``service``, kill and restart the sim, call twice more; return the 3 responses."""
    client = graph.probe.create_client(Trigger, service)
    proc = start_sim(*params)
    try:
        first = graph.call(client, Trigger.Request(), 60.0)
        kill(proc)
        proc = start_sim(*params)
        second = graph.call(client, Trigger.Request(), 60.0)
        third = graph.call(client, Trigger.Request(), 60.0)
    finally:
        stop_process(proc)
    return first, second, third


def _one_sentence(message: str) -> bool:
    return message.count('. ') == 0 and '\n' not in message


def test_a_sim_killed_and_restarted_between_two_reaches_does_not_stop_reaching(graph):
    graph.add(ReachingNode(context=graph.context))
    first, second, third = call_twice_around_a_restart(
        graph, ifc.REACH.name, [f'object_distance_m:={CLOSE_M}'])
    assert first.success, first.message
    assert second.success or (second.message.startswith('reach aborted: ')
                              and _one_sentence(second.message)), second.message
    assert third.success, third.message


def test_a_sim_killed_and_restarted_between_two_walks_does_not_stop_walking(graph):
    graph.add(WalkingNode(context=graph.context, parameter_overrides=[
        _param('step_budget', 6)]))
    first, second, third = call_twice_around_a_restart(graph, ifc.WALK.name)
    for response in (first, third):
        assert 'aborted' not in response.message, response.message
        assert 'steps' in response.message
    assert 'aborted' not in second.message or _one_sentence(second.message), second.message



def test_the_client_places_the_ball_resets_the_robot_and_reads_the_targets(graph):
    sim = graph.add(SimNode(context=graph.context))
    client = SimClient(graph.probe)
    run(graph, client.place(0.3, 0.05, 0.3, 10.0))
    assert list(sim.robot.object_position()) == [0.3, 0.05, 0.3]
    legs = [float(v) for v in gait.posture_rad('P1')]
    run(graph, client.move(LEG_JOINT_NAMES, [0.5], [legs], 'step', 10.0))
    assert [run(graph, client.targets(5.0))[j] for j in LEG_JOINT_NAMES] == legs
    assert 'reset' in run(graph, client.reset(10.0))
    targets = run(graph, client.targets(5.0))
    assert graph.spin_until(lambda: run(graph, client.targets(5.0)) == sim.robot.targets(), 5.0)
    assert targets.keys() == sim.robot.targets().keys()


def test_a_reach_starts_from_the_targets_another_commander_left_in_force(graph):
    """The client reads the sim's latest targets before a motion sequence.

    Not the ones its own last motion left: after another commander moved the legs, the next
    reach leans from there; after that commander's reset, from the stand pose.
    """
    sim = graph.add(SimNode(context=graph.context))
    reaching = graph.add(ReachingNode(context=graph.context))
    reach = graph.probe.create_client(Trigger, ifc.REACH.name)
    other = SimClient(graph.probe)
    graph.call(reach, Trigger.Request(), 20.0)
    p3 = [float(v) for v in gait.posture_rad('P3')]
    for disturb in ('move', 'reset'):
        if disturb == 'move':
            run(graph, other.move(LEG_JOINT_NAMES, [0.5], [p3], 'step', 10.0))
        else:
            run(graph, other.reset(10.0))
        legs = [sim.robot.targets()[j] for j in LEG_JOINT_NAMES]
        assert (legs == p3) is (disturb == 'move')
        graph.call(reach, Trigger.Request(), 20.0)
        _reach, back = reaching.last_outcomes
        assert [back.targets[j] for j in LEG_JOINT_NAMES] == legs, disturb
