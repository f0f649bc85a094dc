"""recorder_node: what the graph published is what the bag holds, however the recorder stops.

The recorder runs as its own process (the ``recorder_node`` executable) wherever the claim is
about processes (QoS matching across DDS participants, rates, signals); the services, the
sim clock and topic selection are checked with the node on an in-process executor.
"""

from pathlib import Path
import signal
import subprocess

import pytest
from rclpy.duration import Duration
from rclpy.parameter import Parameter
from rclpy.qos import (
    DurabilityPolicy,
    qos_profile_sensor_data,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.serialization import deserialize_message
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader as RosbagsReader
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Int32MultiArray

from harness import CONFIG, executable, start_process, stop_process
from neony_ros.bag import BagReader, QosRecord
from neony_ros.bench.recorder_throughput import index_of, publish_counting
from neony_ros.nodes.recorder import RecorderNode
from neony_ros.params import UsageError
from neony_ros.ros import topics as ifc
from neony_ros.ros.bag_qos import (
    offer_for_records,
    qos_to_record,
    record_to_qos,
    request_for_offers,
)
from neony_ros.ros.inprocess import InProcessGraph
from neony_ros.ros.parameters import set_parameter

ACKED = Duration(seconds=10)


def recorder_process(folder, *params):
    argv = [executable('recorder_node'), '--ros-args', '-p', f'output:={folder}']
    for p in params:
        argv += ['-p', p]
    return start_process(argv)


def finish(proc, sig=signal.SIGINT) -> str:
    """Send one signal (a second Ctrl-C is a different story) and return the output."""
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        out, _ = proc.communicate(timeout=30.0)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
    return out


@pytest.fixture
def graph():
    g = InProcessGraph(probe_name='recorder_test_probe')
    yield g
    g.close()


def tap(graph, cls, topic, qos):
    """Raw subscription on the probe: the exact bytes that reached a subscriber."""
    got = []
    graph.probe.create_subscription(cls, topic, got.append, qos, raw=True)
    return got


def matched(graph, pubs, n, timeout_s=15.0):
    assert graph.spin_until(lambda: all(p.get_subscription_count() >= n for p in pubs),
                            timeout_s), [p.get_subscription_count() for p in pubs]


# -- across processes ---------------------------------------------------------------------------

def test_round_trip_records_latched_best_effort_and_late_topics_byte_for_byte(graph, tmp_path):
    probe = graph.probe
    deep_latched = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.TRANSIENT_LOCAL)
    deep = QoSProfile(depth=100)
    best_effort = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)
    # Latched before the recorder exists: only transient-local can bring it into the bag.
    distance = probe.create_publisher(Float64, ifc.OBJECT_DISTANCE.name, ifc.OBJECT_DISTANCE.qos)
    distance_bytes = tap(graph, Float64, ifc.OBJECT_DISTANCE.name, deep_latched)
    distance.publish(Float64(data=0.4))
    frustration = probe.create_publisher(Float64, ifc.FRUSTRATION.name, ifc.FRUSTRATION.qos)
    frustration_bytes = tap(graph, Float64, ifc.FRUSTRATION.name, deep_latched)
    joints = probe.create_publisher(JointState, ifc.JOINT_STATES.name, qos_profile_sensor_data)
    joint_bytes = tap(graph, JointState, ifc.JOINT_STATES.name, best_effort)
    matched(graph, [distance, frustration, joints], 1)
    assert graph.spin_until(lambda: distance_bytes, 5.0)

    folder = tmp_path / 'bag'
    proc = recorder_process(folder)
    try:
        matched(graph, [distance, frustration, joints], 2)
        assert graph.spin_until(lambda: distance.wait_for_all_acked(Duration(seconds=0)), 10.0)
        values = [0.0, 0.632, 0.865, 0.95, 0.3, 1e-300]
        for v in values:
            frustration.publish(Float64(data=v))
        for k in range(8):
            joints.publish(JointState(name=['hip', 'knee'][:k % 3], position=[0.1] * (k % 3)))
        # A topic that appears after the recorder started.
        outcome = probe.create_publisher(Int32MultiArray, ifc.OUTCOME.name, ifc.OUTCOME.qos)
        outcome_bytes = tap(graph, Int32MultiArray, ifc.OUTCOME.name, deep)
        matched(graph, [outcome], 2)
        outcomes = [[1, -1], [2, 1], [3, 0]]
        for o in outcomes:
            outcome.publish(Int32MultiArray(data=o))
        for pub in (frustration, outcome):
            assert pub.wait_for_all_acked(ACKED)
        assert graph.spin_until(lambda: len(frustration_bytes) == len(values) and len(
            joint_bytes) == 8 and len(outcome_bytes) == len(outcomes), 10.0)
    finally:
        out = finish(proc)
    assert proc.returncode == 0, out
    assert f'bag finished: {folder}' in out

    published = {ifc.OBJECT_DISTANCE.name: distance_bytes,
                 ifc.FRUSTRATION.name: frustration_bytes,
                 ifc.JOINT_STATES.name: joint_bytes, ifc.OUTCOME.name: outcome_bytes}
    bag = BagReader(folder)
    assert bag.complete and bag.notice is None
    # ros2 bag record -a records /rosout and /parameter_events too; so does the recorder.
    assert {'/rosout', '/parameter_events'} <= set(bag.topics)
    recorded = {t: [] for t in published}
    times = []
    for topic, data, t in bag.messages(topics=list(published)):
        recorded[topic].append(bytes(data))
        times.append(t)
    assert recorded == {t: [bytes(b) for b in v] for t, v in published.items()}
    assert times == sorted(times)
    for topic, data in published.items():
        assert bag.topics[topic].message_count == len(data)
    assert [deserialize_message(b, Float64).data for b in recorded[ifc.FRUSTRATION.name]] == \
        values
    offered = {t: bag.topics[t].offered_qos[0] for t in published}
    assert offered[ifc.FRUSTRATION.name].durability == 'transient_local'
    assert offered[ifc.JOINT_STATES.name].reliability == 'best_effort'
    assert offered[ifc.OUTCOME.name].durability == 'volatile'

    # The independent implementation reads the same bag: same counts, bytes, times, values.
    with RosbagsReader(folder) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert all(counts[t] == len(d) for t, d in published.items())
        theirs = [(c.topic, bytes(raw), t) for c, t, raw in reader.messages()
                  if c.topic in published]
    ours = [(topic, bytes(data), t) for topic, data, t in bag.messages(topics=list(published))]
    assert theirs == ours
    with AnyReader([folder]) as reader:  # from the definitions stored in the bag
        every = [(c.topic, reader.deserialize(raw, c.msgtype)) for c, _t, raw in
                 reader.messages()]
    assert len(every) == bag.message_count  # /rosout and /parameter_events too
    assert [m.data for topic, m in every if topic == ifc.FRUSTRATION.name] == values


def test_nothing_published_at_a_high_rate_is_lost_and_sigterm_finalises_the_bag(graph, tmp_path):
    folder = tmp_path / 'bag'
    topics = ['/count/a', '/count/b']
    proc = recorder_process(folder, f'topics:=[{",".join(topics)}]')
    rate_hz, count = 2000, 2000
    try:
        took = publish_counting(graph.probe, lambda t: graph.executor.spin_once(timeout_sec=t),
                                topics, rate_hz, count, 64)
    finally:
        out = finish(proc, signal.SIGTERM)
    assert proc.returncode == 0, out
    assert (folder / 'metadata.yaml').is_file()
    bag = BagReader(folder)
    assert bag.complete, bag.notice
    for topic in topics:
        assert [index_of(d) for _t, d, _ in bag.messages(topics=[topic])] == list(range(count))
    print(f'recorded {len(topics)} x {count} messages at {count / took:.0f} msg/s each '
          'without loss')


def test_sigkill_mid_run_leaves_complete_chunks_readable_with_a_notice(graph, tmp_path):
    folder = tmp_path / 'bag'
    proc = recorder_process(folder, 'topics:=[/count/k]', 'max_chunk_age_s:=0.2')
    try:
        publish_counting(graph.probe, lambda t: graph.executor.spin_once(timeout_sec=t),
                         ['/count/k'], 1000, 300, 16)

        def flushed():  # the open chunk reaches the file once it is 0.2 s old
            try:
                return BagReader(folder).message_count == 300
            except Exception:
                return False
        assert graph.spin_until(flushed, 10.0)
        assert proc.poll() is None
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10.0)
    finally:
        stop_process(proc)
    assert not (folder / 'metadata.yaml').exists()
    bag = BagReader(folder)
    assert not bag.complete
    assert 'not finished' in bag.notice
    assert [index_of(d) for _t, d, _ in bag.messages()] == list(range(300))


def test_an_existing_non_empty_output_folder_is_refused_with_one_sentence(tmp_path):
    (tmp_path / 'old.txt').write_text('a previous run')
    proc = recorder_process(tmp_path)
    out, _ = proc.communicate(timeout=30.0)
    assert proc.returncode == 2, out
    assert 'already exists and is not an empty folder' in out
    assert 'Traceback' not in out
    assert (tmp_path / 'old.txt').read_text() == 'a previous run'


def test_an_output_folder_that_cannot_be_created_is_refused_with_one_sentence():
    proc = recorder_process(Path('/proc/nope'))
    out, _ = proc.communicate(timeout=30.0)
    assert proc.returncode == 2, out
    assert ('error: The bag folder /proc/nope cannot be created (no such file or directory): '
            'choose a folder where you can write.') in out
    assert 'Traceback' not in out


# -- in one process -----------------------------------------------------------------------------

def recorder_node(graph, folder, **params):
    overrides = [Parameter('output', value=str(folder))] + [
        Parameter(k, value=v) for k, v in params.items()]
    return graph.add(RecorderNode(context=graph.context, parameter_overrides=overrides))


def test_pause_resume_and_split_services(graph, tmp_path):
    rec = recorder_node(graph, tmp_path / 'run', topics=['/count'])
    pub = graph.probe.create_publisher(Float64, '/count', ifc.EVENTS)
    matched(graph, [pub], 1)

    def send(values, until):
        for v in values:
            pub.publish(Float64(data=float(v)))
        assert graph.spin_until(until, 10.0)
    written = lambda n: lambda: rec.writer.message_counts.get('/count') == n  # noqa: E731
    send([1, 2, 3], written(3))
    assert graph.trigger(ifc.RECORDER_PAUSE.name).success
    assert not graph.trigger(ifc.RECORDER_PAUSE.name).success  # already paused
    send([4, 5, 6], lambda: rec.dropped_while_paused == 3)
    assert graph.trigger(ifc.RECORDER_RESUME.name).success
    send([7, 8, 9], written(6))
    split = graph.trigger(ifc.RECORDER_SPLIT.name)
    assert split.success and split.message.endswith('run_1.mcap')
    send([10, 11], written(8))
    rec.finish()

    bag = BagReader(tmp_path / 'run')
    meta = bag.metadata[tmp_path / 'run']
    assert [f.path for f in meta.files] == ['run_0.mcap', 'run_1.mcap']
    assert [f.message_count for f in meta.files] == [6, 2]
    assert [deserialize_message(d, Float64).data for _t, d, _ in bag.messages()] == \
        [1, 2, 3, 7, 8, 9, 10, 11]


def test_log_time_is_the_receive_time_on_the_sim_clock(graph, tmp_path):
    rec = recorder_node(graph, tmp_path / 'bag', topics=['/count'], use_sim_time=True)
    clock = graph.probe.create_publisher(Clock, ifc.CLOCK.name, ifc.CLOCK.qos)
    pub = graph.probe.create_publisher(Float64, '/count', ifc.EVENTS)
    matched(graph, [clock, pub], 1)
    sim_ns = 100 * 10**9 + 5 * 10**8
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = divmod(sim_ns, 10**9)
    clock.publish(msg)
    assert graph.spin_until(lambda: rec.get_clock().now().nanoseconds == sim_ns, 10.0)
    pub.publish(Float64(data=1.0))
    assert graph.spin_until(lambda: rec.writer.message_counts.get('/count') == 1, 10.0)
    rec.finish()
    (_topic, _data, log_time), = BagReader(tmp_path / 'bag').messages()
    assert log_time == sim_ns


def test_hidden_and_excluded_topics_are_left_out_unless_named(graph, tmp_path):
    rec = recorder_node(graph, tmp_path / 'bag', exclude=['^/debug/', 'raw$'])
    assert rec.selected('/affect/frustration')
    assert rec.selected('/rosout') and rec.selected('/parameter_events')
    assert not rec.selected('/debug/anything')
    assert not rec.selected('/camera/raw')
    assert not rec.selected('/sim/_service_event')  # hidden, as ros2 bag record -a does
    rec.finish()
    named = recorder_node(graph, tmp_path / 'named', topics=['/sim/_service_event'])
    assert named.selected('/sim/_service_event')
    assert not named.selected('/affect/frustration')
    named.finish()


def test_the_shipped_params_file_gives_empty_topic_lists_that_stay_read_only(tmp_path):
    # YAML's [] reaches rclpy as a parameter not set; the recorder reads it as "every topic"
    g = InProcessGraph(['--ros-args', '--params-file', CONFIG, '-p',
                        f'recorder:output:={tmp_path / "bag"}'])
    try:
        rec = g.add(RecorderNode(context=g.context))
        assert rec.folder == tmp_path / 'bag'
        assert rec.config.topics == () and rec.config.exclude == ()
        assert rec.selected('/affect/frustration')
        refused = set_parameter(rec, 'topics', ['/only/this'])
        assert not refused.successful
        assert rec.config.topics == ()
        rec.finish()
    finally:
        g.close()


def test_a_bad_exclude_pattern_is_refused_with_one_sentence(graph, tmp_path):
    with pytest.raises(UsageError, match=r"parameter 'exclude' has '\(', not a regular"):
        RecorderNode(context=graph.context, parameter_overrides=[
            Parameter('output', value=str(tmp_path / 'bag')), Parameter('exclude', value=['('])])
    assert not (tmp_path / 'bag').exists()


def test_a_topic_name_that_is_not_absolute_is_refused_with_one_sentence(graph, tmp_path):
    with pytest.raises(UsageError) as info:
        RecorderNode(context=graph.context, parameter_overrides=[
            Parameter('output', value=str(tmp_path / 'bag')), Parameter('topics', value=['foo'])])
    assert str(info.value) == ("parameter 'topics' has 'foo', not absolute topic names; "
                               'allowed: a list of strings, absolute topic names.')
    assert not (tmp_path / 'bag').exists()


# -- QoS adaptation (rosbag2's rules) ------------------------------------------------------------

def offer(reliability, durability):
    return QoSProfile(depth=5, reliability=reliability, durability=durability)


R, BE = ReliabilityPolicy.RELIABLE, ReliabilityPolicy.BEST_EFFORT
TL, VOL = DurabilityPolicy.TRANSIENT_LOCAL, DurabilityPolicy.VOLATILE


@pytest.mark.parametrize('offers, reliability, durability', [
    ([offer(R, TL)], R, TL),
    ([offer(R, TL), offer(R, TL)], R, TL),
    ([offer(R, TL), offer(R, VOL)], R, VOL),  # a transient-local request misses the volatile one
    ([offer(R, VOL), offer(BE, VOL)], BE, VOL),  # a reliable request misses the best-effort one
    ([offer(BE, TL)], BE, TL),
])
def test_the_subscription_matches_every_offer(offers, reliability, durability):
    qos = request_for_offers(offers, depth=10000)
    assert (qos.reliability, qos.durability, qos.depth) == (reliability, durability, 10000)


def test_a_player_offers_the_recorded_profile_again_and_latches_mixed_ones():
    latched = QosRecord(history='unknown', depth=0, durability='transient_local')
    qos = offer_for_records([latched], depth=1000)
    assert (qos.reliability, qos.durability, qos.depth) == (R, TL, 1000)
    mixed = offer_for_records([latched, QosRecord(reliability='best_effort')], depth=1000)
    assert (mixed.reliability, mixed.durability) == (R, TL)


def test_qos_profiles_survive_the_trip_through_the_bag_form():
    for profile in (ifc.LATCHED, ifc.STREAM, ifc.EVENTS, qos_profile_sensor_data):
        back = record_to_qos(qos_to_record(profile))
        assert qos_to_record(back) == qos_to_record(profile)



def _throttled_fast_and_slow(graph, tmp_path):
    """Return a sim-time recorder of /fast (throttled to 2 Hz) and /slow, and its publishers.

    The probe's publishers of /clock, /fast and /slow, each matched to the recorder.
    """
    rec = recorder_node(graph, tmp_path / 'bag', topics=['/fast', '/slow'], use_sim_time=True,
                        throttle='/fast=2')
    clock = graph.probe.create_publisher(Clock, ifc.CLOCK.name, ifc.CLOCK.qos)
    fast = graph.probe.create_publisher(Float64, '/fast', ifc.EVENTS)
    slow = graph.probe.create_publisher(Float64, '/slow', ifc.EVENTS)
    matched(graph, [clock, fast, slow], 1)
    return rec, clock, fast, slow


def test_a_throttled_topic_is_recorded_at_most_at_its_rate_in_the_recorders_clock(graph,
                                                                                  tmp_path):
    rec, clock, fast, slow = _throttled_fast_and_slow(graph, tmp_path)
    sent = 0
    for k in range(21):  # 2 s of sim time in 0.1 s steps, one message per topic per step
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(10**9 + k * 10**8, 10**9)
        clock.publish(msg)
        assert graph.spin_until(
            lambda: rec.get_clock().now().nanoseconds == 10**9 + k * 10**8, 10.0)
        fast.publish(Float64(data=float(k)))
        slow.publish(Float64(data=float(k)))
        sent += 1
        assert graph.spin_until(lambda: rec.writer.message_counts.get('/slow') == sent, 10.0)
    rec.finish()
    times = [t for topic, _d, t in BagReader(tmp_path / 'bag').messages() if topic == '/fast']
    assert [t - 10**9 for t in times] == [0, 5 * 10**8, 10**9, 15 * 10**8, 2 * 10**9]
    assert rec.throttled == 21 - 5
    assert rec.writer.message_counts['/slow'] == 21  # other topics: every message


def test_one_clock_reading_per_drain_logs_and_throttles_every_message_taken_alike(graph,
                                                                                tmp_path):
    rec, clock, fast, slow = _throttled_fast_and_slow(graph, tmp_path)
    msg = Clock()
    msg.clock.sec = 7
    clock.publish(msg)
    assert graph.spin_until(lambda: rec.get_clock().now().nanoseconds == 7 * 10**9, 10.0)
    for k in range(40):  # sim time stands still: one log time, whichever drains take them
        fast.publish(Float64(data=float(k)))
        slow.publish(Float64(data=float(k)))
    assert graph.spin_until(lambda: rec.writer.message_counts.get('/slow') == 40, 10.0)
    assert graph.spin_until(lambda: rec.throttled == 39, 10.0)
    rec.finish()
    got = [(topic, deserialize_message(d, Float64).data, t)
           for topic, d, t in BagReader(tmp_path / 'bag').messages()]
    assert {t for _, _, t in got} == {7 * 10**9}
    assert [v for topic, v, _ in got if topic == '/fast'] == [0.0]  # the first, as before
    assert [v for topic, v, _ in got if topic == '/slow'] == [float(k) for k in range(40)]


def test_an_empty_throttle_records_every_message(graph, tmp_path):
    rec = recorder_node(graph, tmp_path / 'bag', throttle='')
    assert rec.config.throttle == '' and not rec._throttle
    rec.finish()


@pytest.mark.parametrize('item', ['/fast', 'fast=2', '/fast=0', '/fast=x', '/a=1,/a=2'])
def test_a_bad_throttle_is_refused_with_one_sentence(graph, tmp_path, item):
    with pytest.raises(UsageError, match=r"parameter 'throttle' (has .*not TOPIC=HZ|names /a)"):
        RecorderNode(context=graph.context, parameter_overrides=[
            Parameter('output', value=str(tmp_path / 'bag')), Parameter('throttle', value=item)])
    assert not (tmp_path / 'bag').exists()
