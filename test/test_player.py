"""player_node: a subscriber cannot tell the replay from the recorded run.

The player runs as its own process (the ``player_node`` executable) and the subscribers are
in this one; the bags are written here with BagWriter from known messages.
"""

import subprocess
import time

import pytest
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64, Int32MultiArray

from harness import CONFIG, executable, start_process, stop_process
from neony_ros.bag import BagReader, BagWriter, QosRecord
from neony_ros.nodes.player import PlayerNode, Timeline
from neony_ros.params import UsageError
from neony_ros.ros import topics as ifc
from neony_ros.ros.inprocess import InProcessGraph
from neony_ros.ros.parameters import set_parameter

T0 = 1_765_000_000_000_000_000  # ns since the epoch
STEP_NS = 50_000_000  # 20 Hz, as /affect/frustration might come in a fast run
LATCHED = [QosRecord(history='unknown', depth=0, durability='transient_local')]


def frustration_values(n):
    return [round(1 - 0.9 ** k, 6) for k in range(n)]


def write_bag(folder, n):
    """Write a bag like a run's: latched /object/distance first, then n frustration values."""
    with BagWriter(folder) as w:
        w.add_topic(ifc.OBJECT_DISTANCE.name, 'std_msgs/msg/Float64', LATCHED)
        w.add_topic(ifc.FRUSTRATION.name, 'std_msgs/msg/Float64', LATCHED)
        w.write(ifc.OBJECT_DISTANCE.name, serialize_message(Float64(data=0.4)), T0)
        for k, v in enumerate(frustration_values(n)):
            w.write(ifc.FRUSTRATION.name, serialize_message(Float64(data=v)),
                    T0 + (k + 1) * STEP_NS)
    return folder


def player(bag, *params):
    argv = [executable('player_node'), '--ros-args', '-p', f'bag:={bag}']
    for p in params:
        argv += ['-p', p]
    return start_process(argv)


@pytest.fixture
def graph():
    g = InProcessGraph(probe_name='player_test_probe')
    yield g
    g.close()


class Listener:
    """Frustration values with the time the player sent each, and /clock values, in order.

    The sending time is the DDS source timestamp (s): on a loaded machine this process may
    take its messages late and in a burst, which says nothing about the player's timing.
    """

    def __init__(self, graph, clock=False):
        self.values, self.arrivals, self.clock = [], [], []
        graph.probe.create_subscription(Float64, ifc.FRUSTRATION.name, self._on,
                                        ifc.FRUSTRATION.qos)
        if clock:
            graph.probe.create_subscription(
                Clock, ifc.CLOCK.name,
                lambda m: self.clock.append(m.clock.sec * 10**9 + m.clock.nanosec), 1000)

    def _on(self, msg, info):
        self.values.append(msg.data)
        self.arrivals.append(info['source_timestamp'] * 1e-9)


def ended(graph, proc, timeout_s=30.0):
    graph.spin_until(lambda: proc.poll() is not None, timeout_s)
    graph.spin_until(lambda: False, 0.2)  # take what is still queued in this process
    try:
        out, _ = proc.communicate(timeout=30.0)
    except subprocess.TimeoutExpired:
        out = stop_process(proc, timeout_s=30.0)
    return out


def test_a_subscriber_in_another_process_sees_every_recorded_frustration_in_order(
        graph, tmp_path):
    n = 40
    bag = write_bag(tmp_path / 'run', n)
    listener = Listener(graph)  # started before the player: it must get every message
    # start_delay_s alone (1 s) was too short for discovery on this loaded VM now and then
    proc = player(bag, 'wait_for_subscribers:=1')
    out = ended(graph, proc)
    assert proc.returncode == 0, out
    assert listener.values == frustration_values(n)
    span = listener.arrivals[-1] - listener.arrivals[0]
    recorded = (n - 1) * STEP_NS * 1e-9
    print(f'40 messages recorded over {recorded:.2f} s went out over {span:.3f} s')
    assert span == pytest.approx(recorded, abs=0.4), span
    assert 'replay finished: 41 messages' in out


def test_a_recorded_affect_node_run_replays_value_for_value_to_another_process(graph, tmp_path):
    affect = start_process([executable('affect_node'), '--ros-args', '--params-file', CONFIG])
    folder = tmp_path / 'run'
    recorder = start_process([executable('recorder_node'), '--ros-args', '-p',
                              f'output:={folder}', '-p', 'max_chunk_age_s:=0.1', '-p',
                              f'topics:=[{ifc.FRUSTRATION.name},{ifc.OUTCOME.name}]'])
    try:
        live = Listener(graph)
        outcome = graph.probe.create_publisher(Int32MultiArray, ifc.OUTCOME.name,
                                               ifc.OUTCOME.qos)
        assert graph.spin_until(lambda: outcome.get_subscription_count() == 2, 20.0)
        for trial, o in enumerate([-1, -1, 1, 0, -1, 1, 1, -1], start=1):
            outcome.publish(Int32MultiArray(data=[trial, o, 1, 0]))  # [trial, outcome, run, state]
        assert graph.spin_until(lambda: len(live.values) == 9, 10.0)  # the first + 8

        def recorded():  # chunks reach the file at 0.1 s of age
            try:
                return BagReader(folder).topics[ifc.FRUSTRATION.name].message_count == 9
            except Exception:
                return False
        assert graph.spin_until(recorded, 10.0)
    finally:
        stop_process(affect, timeout_s=30.0)
        out = stop_process(recorder, timeout_s=30.0)
    assert recorder.returncode == 0, out
    in_bag = [m.data for _t, m, _ in BagReader(folder).deserialized([ifc.FRUSTRATION.name])]
    assert in_bag == live.values

    replayed = Listener(graph)  # affect_node is gone: only the player can feed it
    proc = player(folder, f'topics:=[{ifc.FRUSTRATION.name}]', 'rate:=5.0',
                  'wait_for_subscribers:=2')  # live and replayed
    out = ended(graph, proc)
    assert proc.returncode == 0, out
    assert replayed.values == in_bag


def test_rate_10_takes_a_tenth_of_the_recorded_duration_and_clock_follows_the_bag(
        graph, tmp_path):
    n = 201  # 10 s recorded
    bag = write_bag(tmp_path / 'run', n)
    listener = Listener(graph, clock=True)
    proc = player(bag, 'rate:=10.0', 'clock:=true', 'wait_for_subscribers:=2')
    out = ended(graph, proc)
    assert proc.returncode == 0, out
    assert listener.values == frustration_values(n)
    span = listener.arrivals[-1] - listener.arrivals[0]
    print(f'10 s of messages at rate 10 went out over {span:.3f} s')
    assert span == pytest.approx(1.0, abs=0.3), span  # give or take the machine's load
    clock = listener.clock
    assert clock == sorted(clock)
    assert clock[0] >= T0 and clock[-1] == T0 + n * STEP_NS
    # every message's own log time went out on /clock before it
    assert {T0 + (k + 1) * STEP_NS for k in range(n)} <= set(clock)


def test_a_paused_player_steps_one_message_and_latched_topics_are_latched_again(
        graph, tmp_path):
    bag = write_bag(tmp_path / 'run', 5)
    listener = Listener(graph)
    proc = player(bag, 'paused:=true', 'start_delay_s:=0.0')
    try:
        step = graph.trigger(ifc.PLAYER_STEP.name, timeout_s=20.0)
        assert step.success and step.message.startswith(ifc.OBJECT_DISTANCE.name)
        # A subscriber that comes after the latched value was published still gets it.
        late = []
        graph.probe.create_subscription(Float64, ifc.OBJECT_DISTANCE.name,
                                        lambda m: late.append(m.data), ifc.OBJECT_DISTANCE.qos)
        assert graph.spin_until(lambda: late == [0.4], 10.0)
        assert graph.trigger(ifc.PLAYER_STEP.name).success
        assert graph.spin_until(lambda: listener.values == frustration_values(1), 10.0)
        assert not graph.trigger(ifc.PLAYER_PAUSE.name).success  # already paused
        assert graph.trigger(ifc.PLAYER_RESUME.name).success
        out = ended(graph, proc)
    finally:
        stop_process(proc)
    assert proc.returncode == 0, out
    assert listener.values == frustration_values(5)


@pytest.mark.parametrize('params, fragment', [
    (['bag:=/nonexistent/run'], '/nonexistent/run does not exist'),
    (['topics:=[/no/such/topic]'], '/no/such/topic not in the bag'),
    (['rate:=0.0'], "parameter 'rate' is 0.0, below 0.001"),
])
def test_a_bad_bag_topic_or_rate_exits_2_with_one_sentence(tmp_path, params, fragment):
    bag = write_bag(tmp_path / 'run', 3)
    proc = player(bag, *params)
    out, _ = proc.communicate(timeout=30.0)
    assert proc.returncode == 2, out
    assert fragment in out
    assert 'Traceback' not in out
    assert len([line for line in out.splitlines() if line.startswith('error:')]) == 1


# -- in one process -----------------------------------------------------------------------------

def player_node(graph, bag, **params):
    overrides = [Parameter('bag', value=str(bag)), Parameter('start_delay_s', value=0.0),
                 Parameter('wait_for_subscribers', value=1)]
    overrides += [Parameter(k, value=v) for k, v in params.items()]
    return graph.add(PlayerNode(exit_at_end=False, context=graph.context,
                                parameter_overrides=overrides))


def test_no_bag_or_an_offset_past_the_end_is_refused_with_one_sentence(graph, tmp_path):
    with pytest.raises(UsageError) as info:
        graph.add(PlayerNode(exit_at_end=False, context=graph.context))
    assert str(info.value) == ("parameter 'bag' is empty; give a bag folder or an .mcap file "
                               '(-p bag:=PATH).')
    bag = write_bag(tmp_path / 'run', 3)
    with pytest.raises(UsageError) as info:
        player_node(graph, bag, start_offset_s=60.0)
    assert str(info.value) == (
        "parameter 'start_offset_s' is 60: no message of /affect/frustration, /object/distance "
        'is left after it (the bag lasts 0.15 s).')


def test_start_offset_skips_the_first_seconds_of_the_bag(graph, tmp_path):
    bag = write_bag(tmp_path / 'run', 10)
    listener = Listener(graph)
    # message k is logged at T0 + (k+1) * 50 ms: an offset of 0.26 s starts at k = 5
    node = player_node(graph, bag, start_offset_s=0.26, rate=10.0,
                       topics=[ifc.FRUSTRATION.name])
    assert graph.spin_until(lambda: node.finished and len(listener.values) == 5, 20.0)
    assert listener.values == frustration_values(10)[5:]


def test_loop_plays_the_bag_again_until_stopped(graph, tmp_path):
    bag = write_bag(tmp_path / 'run', 4)
    listener = Listener(graph)
    node = player_node(graph, bag, loop=True, rate=20.0, topics=[ifc.FRUSTRATION.name])
    assert graph.spin_until(lambda: len(listener.values) >= 12, 20.0)
    assert listener.values[:12] == frustration_values(4) * 3
    assert not node.finished


def test_rate_can_change_while_playing_and_a_bad_rate_is_refused(graph, tmp_path):
    bag = write_bag(tmp_path / 'run', 400)  # 20 s at rate 1
    listener = Listener(graph)
    node = player_node(graph, bag, topics=[ifc.FRUSTRATION.name])
    assert graph.spin_until(lambda: listener.values, 20.0)
    refused = set_parameter(node, 'rate', -1.0)
    assert not refused.successful and 'rate' in refused.reason and node.config.rate == 1.0
    assert set_parameter(node, 'rate', 100.0).successful
    changed = time.monotonic()
    assert graph.spin_until(lambda: node.finished, 10.0)
    assert time.monotonic() - changed < 5.0  # the rest of 20 s at rate 100: 0.2 s
    assert graph.spin_until(lambda: len(listener.values) == 400, 10.0)
    assert listener.values == frustration_values(400)


# -- the timeline (pure) ------------------------------------------------------------------------

def test_each_message_is_due_against_the_start_so_delays_do_not_add_up():
    line = Timeline(rate=2.0, bag_ns=1000, paused=False)
    line.start(wall_ns=10**9)
    assert [line.due(1000 + k * 10**9) for k in range(4)] == \
        [10**9 + k * 5 * 10**8 for k in range(4)]


def test_pause_holds_the_bag_time_and_resume_plays_on_from_it():
    line = Timeline(rate=1.0, bag_ns=0, paused=False)
    line.start(wall_ns=0)
    line.pause(wall_ns=300, limit_ns=10**9)
    assert line.now(wall_ns=900) == 300
    line.resume(wall_ns=1000)
    assert line.due(500) == 1200
    line.pause(wall_ns=1100, limit_ns=350)  # never past the next unpublished message
    assert line.now(wall_ns=5000) == 350


def test_a_rate_change_reanchors_at_the_current_bag_time():
    line = Timeline(rate=1.0, bag_ns=0, paused=False)
    line.start(wall_ns=0)
    line.set_rate(wall_ns=100, rate=10.0)
    assert line.now(wall_ns=100) == 100
    assert line.due(1100) == 200


def test_a_player_started_paused_stands_at_its_start():
    line = Timeline(rate=1.0, bag_ns=42, paused=True)
    line.start(wall_ns=0)
    assert not line.playing and line.now(wall_ns=10**9) == 42
