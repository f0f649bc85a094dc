"""Every channel a client subscribes to the moment it is advertised delivers.

A client that subscribes to each channel as soon as its ``advertise`` arrives (what a Foxglove
panel waiting for its topic does) can be faster than foxglove-sdk 0.30.3: the server sends the
advertisement before it records the channel for that client, and a subscription read in between
is refused (status ``Unknown channel ID: N``) and never retried. The viewer hears the refusal in
the SDK's log and advertises the channel again (:mod:`neony_ros.nodes.viewer`). The race needs the
server's thread to be held up between the two steps, which load on the 2-core machine does; a
thread of busy Python here stands for a running graph (it raises the refusals from about 1 in 300
channels to about 1 in 7).

The viewer runs in-process (its own rclpy context and executor, with the test's publishers) and
a ``websockets`` client thread speaks the protocol (subprotocol ``foxglove.sdk.v1``).
"""

from contextlib import contextmanager
import json
import logging
import struct
import threading
import time

import foxglove
import rclpy
from rclpy.parameter import Parameter
from std_msgs.msg import Float64
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from neony_ros.nodes import viewer as viewer_module
from neony_ros.ros.executor import LeanExecutor

SUBPROTOCOL = 'foxglove.sdk.v1'
RUNS = 12
TOPICS_PER_RUN = 12
SETTLE_S = 2.0  # how long a channel may take to deliver once advertised


class EagerClient:
    """A Foxglove WebSocket client (its own thread) subscribing to every channel at once."""

    def __init__(self, port: int):
        self.ws = connect(f'ws://127.0.0.1:{port}', subprotocols=[SUBPROTOCOL], open_timeout=5.0)
        self.topic_of = {}      # subscription id -> topic
        self.delivered = {}     # subscription id -> messages received
        self.refusals = []      # the server's status messages
        self.advertised = {}    # topic -> when it was last advertised (monotonic s)
        self._stop = False
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        sub = 0
        while not self._stop:
            try:
                frame = self.ws.recv(timeout=0.1)
            except TimeoutError:
                continue
            except ConnectionClosed:
                return
            if isinstance(frame, bytes):
                if frame[0] == 0x01:  # messageData: uint32 subscription id, uint64 log time
                    sid = struct.unpack_from('<I', frame, 1)[0]
                    self.delivered[sid] = self.delivered.get(sid, 0) + 1
                continue
            msg = json.loads(frame)
            if msg['op'] == 'advertise':
                for channel in msg['channels']:
                    sub += 1
                    self.topic_of[sub] = channel['topic']
                    self.advertised[channel['topic']] = time.monotonic()
                    self.ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
                        {'id': sub, 'channelId': channel['id']}]}))
            elif msg['op'] == 'status':
                self.refusals.append(msg['message'])

    def delivering(self) -> set:
        """Return the topics of which a message arrived on some subscription."""
        return {self.topic_of[s] for s, n in list(self.delivered.items()) if n}

    def close(self) -> None:
        self._stop = True
        self._thread.join(5.0)
        self.ws.close()


@contextmanager
def busy_python():
    """Run a thread of busy Python beside the server, as a graph on the 2-core machine does."""
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            sum(range(1000))
    thread = threading.Thread(target=spin, daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()


def test_every_channel_subscribed_as_it_is_advertised_delivers():
    context = rclpy.Context()
    rclpy.init(context=context)
    viewer = viewer_module.ViewerNode(context=context, parameter_overrides=[
        Parameter('port', value=0), Parameter('polling_interval_s', value=0.02)])
    probe = rclpy.create_node('viewer_channels_probe', context=context)
    executor = LeanExecutor(context=context)
    executor.add_node(viewer)
    executor.add_node(probe)
    client = EagerClient(viewer.port)
    silent = []  # (run, topic): subscribed, never delivered
    unseen = []  # (run, topic): never advertised
    try:
        with busy_python():
            for run in range(RUNS):
                topics = [f'/channels/run{run}/t{k}' for k in range(TOPICS_PER_RUN)]
                pubs = [probe.create_publisher(Float64, t, 10) for t in topics]
                deadline = time.monotonic() + 20.0  # the busy thread slows the viewer down

                def settled():  # every topic advertised SETTLE_S ago or longer
                    when = [client.advertised.get(t) for t in topics]
                    return None not in when and time.monotonic() > max(when) + SETTLE_S
                k = 0
                while not client.delivering() >= set(topics) and not settled() \
                        and time.monotonic() < deadline:
                    k += 1
                    for pub in pubs:
                        pub.publish(Float64(data=float(k)))
                    end = time.monotonic() + 0.02
                    while time.monotonic() < end:
                        executor.spin_once(timeout_sec=0.005)
                unseen += [(run, t) for t in topics if t not in client.advertised]
                silent += [(run, t) for t in topics
                           if t in client.advertised and t not in client.delivering()]
                for pub in pubs:
                    probe.destroy_publisher(pub)
    finally:
        client.close()
        executor.shutdown()
        viewer.destroy_node()
        probe.destroy_node()
        rclpy.try_shutdown(context=context)
    assert not unseen, f'never advertised within 20 s: {unseen}'
    assert not silent, (f'{len(silent)} of {RUNS * TOPICS_PER_RUN} channels subscribed as '
                        f'advertised delivered nothing: {silent}; the server said: '
                        f'{client.refusals}')


def test_the_sdk_still_logs_a_refused_subscription_as_the_viewer_reads_it():
    """The viewer's repair depends on foxglove-sdk's log line; a refusal made on purpose."""
    heard = []

    class Hear(logging.Filter):
        def filter(self, record):
            heard.append(record.getMessage())
            return True
    hear = Hear()
    logger = logging.getLogger(viewer_module.SDK_LOGGER)
    logger.addFilter(hear)
    server = foxglove.start_server(name='t', host='127.0.0.1', port=0, context=foxglove.Context())
    try:
        with connect(f'ws://127.0.0.1:{server.port}', subprotocols=[SUBPROTOCOL]) as ws:
            ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
                {'id': 1, 'channelId': 987654321}]}))
            deadline = time.monotonic() + 5.0
            status = None
            while status is None and time.monotonic() < deadline:
                msg = json.loads(ws.recv(timeout=5.0))
                status = msg if msg['op'] == 'status' else None
            while not heard and time.monotonic() < deadline:
                time.sleep(0.01)
    finally:
        server.stop()
        logger.removeFilter(hear)
    assert status and status['message'] == 'Unknown channel ID: 987654321'
    ids = [int(m.group(1)) for m in map(viewer_module.REFUSED_SUBSCRIPTION.search, heard) if m]
    assert ids == [987654321], heard
