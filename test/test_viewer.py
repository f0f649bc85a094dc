"""viewer_node over the Foxglove WebSocket protocol, checked with a client of the test's own.

The viewer runs as its own process (``viewer_node``, as the launcher starts it); the test's
rclpy node publishes real graph topics and hears them too, and a ``websockets`` client speaks
the protocol (subprotocol ``foxglove.sdk.v1``: JSON ``serverInfo``/``advertise``/
``unadvertise`` from the server, ``subscribe`` from the client, binary ``messageData``
(op 0x01: uint32 subscription id, uint64 log time, payload) and ``time`` (op 0x02: uint64)).
"""

from contextlib import ExitStack
from dataclasses import replace
import json
import socket
import struct
import time

import pytest
import rclpy
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64, String
from visualization_msgs.msg import MarkerArray
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from harness import executable, start_process, stop_process
from neony_ros.bag.definitions import message_definition
from neony_ros.nodes.viewer import port_in_use
from neony_ros.ros import topics as ifc
from neony_ros.ros.executor import LeanExecutor

SUBPROTOCOL = 'foxglove.sdk.v1'
OP_MESSAGE_DATA, OP_TIME = 0x01, 0x02


def free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


class Client:
    """A Foxglove WebSocket client: collects what the server sends, bounded by deadlines."""

    def __init__(self, port: int, timeout_s: float = 20.0):
        self._stack = ExitStack()
        deadline = time.monotonic() + timeout_s
        while True:  # the server process may still be starting
            try:
                self.ws = self._stack.enter_context(connect(
                    f'ws://127.0.0.1:{port}', subprotocols=[SUBPROTOCOL], open_timeout=2.0))
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.1)  # nothing to await: the port is not open yet
        assert self.ws.subprotocol == SUBPROTOCOL
        self.info = None
        self.channels = {}      # channel id -> its advertisement
        self.unadvertised = []  # channel ids
        self.messages = {}      # subscription id -> [(log time, payload)]
        self.times = []
        self.closed = False
        self._next_sub = 1

    def pump(self, timeout_s: float = 0.05) -> None:
        """Take what the server sent within ``timeout_s``."""
        if self.closed:
            return
        try:
            frame = self.ws.recv(timeout=timeout_s)
        except TimeoutError:
            return
        except ConnectionClosed:  # the server stopped (the end of a replay)
            self.closed = True
            return
        if isinstance(frame, str):
            msg = json.loads(frame)
            if msg['op'] == 'serverInfo':
                self.info = msg
            elif msg['op'] == 'advertise':
                self.channels.update({c['id']: c for c in msg['channels']})
            elif msg['op'] == 'unadvertise':
                self.unadvertised.extend(msg['channelIds'])
            return
        if frame[0] == OP_MESSAGE_DATA:
            sub, log_time = struct.unpack_from('<IQ', frame, 1)
            self.messages.setdefault(sub, []).append((log_time, bytes(frame[13:])))
        elif frame[0] == OP_TIME:
            self.times.append(struct.unpack_from('<Q', frame, 1)[0])

    def channel(self, topic: str):
        return next((c for cid, c in self.channels.items()
                     if c['topic'] == topic and cid not in self.unadvertised), None)

    def subscribe(self, channel_id: int) -> int:
        sub = self._next_sub
        self._next_sub += 1
        self.ws.send(json.dumps({'op': 'subscribe',
                                 'subscriptions': [{'id': sub, 'channelId': channel_id}]}))
        return sub

    def close(self) -> None:
        self._stack.close()


class Probe:
    """The test's rclpy node, spun only inside :meth:`until` (with the client pumped too)."""

    def __init__(self):
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('viewer_test_probe', context=self.context)
        self.executor = LeanExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.client = None

    def until(self, predicate, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while not predicate():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.01)
            if self.client is not None:
                self.client.pump(0.01)
        return True

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def viewer():
    port = free_port()
    proc = start_process([executable('viewer_node'), '--ros-args', '-p', f'port:={port}',
                          '-p', 'polling_interval_s:=0.05'])
    probe = Probe()
    probe.client = Client(port)
    yield probe, probe.client, port, proc
    probe.client.close()
    probe.close()
    stop_process(proc)


def test_topics_are_channels_with_the_bag_schemas_and_the_ros_messages(viewer):
    probe, client, _port, _ = viewer
    node = probe.node
    choice = ifc.advertise(node, ifc.CHOICE)
    frustration = ifc.advertise(node, ifc.FRUSTRATION)  # latched (transient-local)
    heard = []
    ifc.subscribe(node, ifc.CHOICE, heard.append)
    assert probe.until(lambda: client.info is not None and client.channel(ifc.CHOICE.name)
                       and client.channel(ifc.FRUSTRATION.name), 15.0)
    assert 'time' in client.info['capabilities']
    for topic in (ifc.CHOICE, ifc.FRUSTRATION):
        adv = client.channel(topic.name)
        type_name = {ifc.CHOICE.name: 'std_msgs/msg/String',
                     ifc.FRUSTRATION.name: 'std_msgs/msg/Float64'}[topic.name]
        assert (adv['encoding'], adv['schemaEncoding'], adv['schemaName']) == (
            'cdr', 'ros2msg', type_name)
        assert adv['schema'] == message_definition(type_name)  # what the recorder writes
    # The viewer's subscriptions are matched once it advertised and the DDS match is done.
    assert probe.until(lambda: choice.get_subscription_count() >= 2
                       and frustration.get_subscription_count() >= 1, 10.0)
    sub = client.subscribe(client.channel(ifc.CHOICE.name)['id'])
    # A subscription takes effect on the server's side: publish until messages come through.
    sent = 0

    def flowing():
        nonlocal sent
        choice.publish(String(data=f'warm-up {sent}'))
        sent += 1
        probe.until(lambda: False, 0.05)
        return bool(client.messages.get(sub))
    assert probe.until(flowing, 10.0)
    assert probe.until(lambda: len(heard) == sent, 5.0)
    first = len(client.messages[sub])
    before = len(heard)
    words = [f'{k}: {o}' for k, o in enumerate(('reach', 'walk', 'none') * 7)]
    for w in words:
        choice.publish(String(data=w))
    assert probe.until(lambda: len(client.messages[sub]) >= first + len(words)
                       and len(heard) >= before + len(words), 10.0)
    probe.until(lambda: False, 0.2)  # nothing more may come
    got = [deserialize_message(payload, String) for _, payload in client.messages[sub][first:]]
    assert got == heard[before:] == [String(data=w) for w in words]


def test_a_latched_value_reaches_a_client_that_subscribes_later(viewer):
    probe, client, *_ = viewer
    pub = ifc.advertise(probe.node, ifc.FRUSTRATION)
    pub.publish(Float64(data=0.632))  # before the viewer even serves the topic
    assert probe.until(lambda: client.channel(ifc.FRUSTRATION.name), 15.0)
    probe.until(lambda: False, 0.5)  # the viewer has taken the latched value by now
    sub = client.subscribe(client.channel(ifc.FRUSTRATION.name)['id'])
    assert probe.until(lambda: client.messages.get(sub), 10.0)
    assert deserialize_message(client.messages[sub][0][1], Float64).data == 0.632


def test_sim_time_goes_out_as_time_messages_in_order(viewer):
    probe, client, *_ = viewer
    clock = ifc.advertise(probe.node, ifc.CLOCK)
    assert probe.until(lambda: client.channel(ifc.CLOCK.name)
                       and clock.get_subscription_count() >= 1, 15.0)
    step_ns = 5_000_000
    k = 0

    def flowing():
        nonlocal k
        k += 1
        clock.publish(Clock(clock=_stamp(k * step_ns)))
        probe.until(lambda: False, 0.02)
        return bool(client.times)
    assert probe.until(flowing, 10.0)
    start = k
    for j in range(start + 1, start + 101):
        clock.publish(Clock(clock=_stamp(j * step_ns)))
    last = (start + 100) * step_ns
    assert probe.until(lambda: client.times and client.times[-1] == last, 10.0)
    assert client.times == sorted(client.times)
    # every time published once the first arrived, in order, none lost
    tail = client.times[client.times.index((start + 1) * step_ns):]
    assert tail == [j * step_ns for j in range(start + 1, start + 101)]


def _stamp(ns: int):
    from builtin_interfaces.msg import Time
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def test_a_topic_appearing_later_is_advertised_and_unadvertised_when_it_goes(viewer):
    probe, client, *_ = viewer
    assert probe.until(lambda: client.info is not None, 15.0)
    probe.until(lambda: False, 0.3)
    assert client.channel(ifc.REWARD.name) is None
    pub = ifc.advertise(probe.node, ifc.REWARD)
    assert probe.until(lambda: client.channel(ifc.REWARD.name), 10.0)
    channel_id = client.channel(ifc.REWARD.name)['id']
    assert client.channels[channel_id]['schemaName'] == 'std_msgs/msg/Float64'
    probe.node.destroy_publisher(pub)
    assert probe.until(lambda: channel_id in client.unadvertised, 10.0)
    assert client.channel(ifc.REWARD.name) is None


def _listening(port: int) -> list:
    """Return the local addresses of sockets listening on ``port`` (/proc/net/tcp, tcp6)."""
    found = []
    for table, width in (('/proc/net/tcp', 8), ('/proc/net/tcp6', 32)):
        try:
            lines = open(table).read().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            fields = line.split()
            address, hex_port = fields[1].split(':')
            if int(hex_port, 16) == port and fields[3] == '0A':  # TCP_LISTEN
                found.append(address if width == 32 else socket.inet_ntoa(
                    struct.pack('<I', int(address, 16))))
    return found


def test_the_server_listens_on_loopback_only(viewer):
    probe, client, port, _ = viewer
    assert probe.until(lambda: client.info is not None, 15.0)
    assert _listening(port) == ['127.0.0.1']


def test_a_port_in_use_is_one_sentence_and_exit_2():
    with socket.socket() as held:
        held.bind(('127.0.0.1', 0))
        held.listen()
        port = held.getsockname()[1]
        proc = start_process([executable('viewer_node'), '--ros-args', '-p',
                              f'port:={port}'])
        out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 2, out
    assert 'Traceback' not in out
    assert f'error: {port_in_use("127.0.0.1", port)}' in out
    assert f'port {port} on 127.0.0.1 is in use' in out and '--set viewer.port=N' in out


def test_each_view_run_gets_the_next_free_port_skipping_taken_and_held_ones(tmp_path):
    from neony_ros.launch.pool import with_viewer_port
    from neony_ros.launch.spec import effective_params, RunSpec, viewer_endpoint
    from neony_ros.paths import default_params_file
    with socket.socket() as held:  # another program on a port of the range
        held.bind(('127.0.0.1', 0))
        held.listen()
        base = held.getsockname()[1] - 1
        spec = RunSpec(protocol='robot', condition='elation', seed=0, epochs=1,
                       out=str(tmp_path), params_file=str(default_params_file()), view=True,
                       overrides={'viewer': {'port': base}})
        first = with_viewer_port(spec, taken=[])
        assert first.viewer_port in (base, base + 2)  # base itself, unless something holds it
        second = with_viewer_port(spec, taken=[base])
        assert second.viewer_port >= base + 2  # base taken by a run, base + 1 held
    params = effective_params(second, tmp_path / 'bag')
    assert viewer_endpoint(params) == ('127.0.0.1', second.viewer_port)
    assert params['viewer']['ros__parameters']['use_sim_time'] is True
    assert with_viewer_port(replace(spec, view=False), taken=[]).viewer_port is None


def test_the_quick_look_with_view_serves_the_scene_and_says_where(tmp_path):
    port = free_port()
    # More trials than it needs: the graph lives until the test stops it (the scene is a
    # stream: a client that subscribes after the last motion would get none)
    proc = start_process([executable('neony_launch'), '--trials', '100000', '--view', '--timeout',
                          '60', '--set', f'viewer.port={port}', '--set',
                          'viewer.polling_interval_s=0.05'])
    try:
        client = Client(port, timeout_s=60.0)
        deadline = time.monotonic() + 60.0
        while client.channel(ifc.SCENE.name) is None and time.monotonic() < deadline:
            client.pump(0.1)
        scene = client.channel(ifc.SCENE.name)
        assert scene is not None and scene['schemaName'] == 'visualization_msgs/msg/MarkerArray'
        sub = client.subscribe(scene['id'])
        while not client.messages.get(sub) and time.monotonic() < deadline:
            client.pump(0.1)
            again = client.channel(ifc.SCENE.name)
            if again is not None and again['id'] != scene['id']:  # advertised anew: subscribe
                scene, sub = again, client.subscribe(again['id'])  # again, as Foxglove does
        assert client.messages.get(sub), 'no scene within 60 s'
        markers = deserialize_message(client.messages[sub][0][1], MarkerArray).markers
        assert len(markers) == 34 and {m.header.frame_id for m in markers} == {'world'}
        client.close()
    finally:
        out = stop_process(proc, timeout_s=30.0)
    assert proc.returncode == 130, out  # stopped with Ctrl-C, as a user ends a quick look
    assert f'neony_launch: viewer: ws://127.0.0.1:{port}\n' in out


def test_the_launcher_with_a_viewer_port_in_use_exits_2_with_the_sentence():
    with socket.socket() as held:
        held.bind(('127.0.0.1', 0))
        held.listen()
        port = held.getsockname()[1]
        proc = start_process([executable('neony_launch'), '--trials', '1', '--view',
                              '--set', f'viewer.port={port}', '--timeout', '30'])
        out, _ = proc.communicate(timeout=90)
    assert proc.returncode == 2, out
    assert port_in_use('127.0.0.1', port) in out and 'Traceback' not in out


def test_bag_play_with_view_serves_the_replay(tmp_path):
    from rclpy.serialization import serialize_message

    from neony_ros.bag import BagWriter, QosRecord
    words = [String(data=f'choice {k}') for k in range(12)]
    writer = BagWriter(tmp_path / 'bag')
    writer.add_topic(ifc.CHOICE.name, 'std_msgs/msg/String', [QosRecord()])
    for k, msg in enumerate(words):
        writer.write(ifc.CHOICE.name, serialize_message(msg), (k + 1) * 400_000_000)
    writer.close()
    port = free_port()
    proc = start_process([executable('neony_bag'), 'play', str(tmp_path / 'bag'), '--view',
                          '--view-port', str(port)])
    try:
        client = Client(port, timeout_s=30.0)
        deadline = time.monotonic() + 30.0
        while client.channel(ifc.CHOICE.name) is None and time.monotonic() < deadline:
            client.pump(0.05)
        channel = client.channel(ifc.CHOICE.name)
        assert channel is not None and channel['schemaName'] == 'std_msgs/msg/String'
        sub = client.subscribe(channel['id'])
        while not client.closed and time.monotonic() < deadline:
            client.pump(0.05)
        client.close()
        out, _ = proc.communicate(timeout=30)
    finally:
        stop_process(proc)
    assert proc.returncode == 0, out
    assert f'neony_bag play: viewer: ws://127.0.0.1:{port}' in out
    got = [deserialize_message(p, String) for _, p in client.messages.get(sub, [])]
    assert got and got == words[len(words) - len(got):]  # the replay from where it was joined
