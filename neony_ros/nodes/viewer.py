"""viewer_node (node name ``viewer``): the graph, live, over the Foxglove WebSocket protocol.

A Foxglove WebSocket server (``foxglove-sdk``, subprotocol ``foxglove.sdk.v1``) on
``address:port`` (default ``127.0.0.1:8765``: nothing listens beyond loopback unless asked).
Every topic of the graph (or only the ``topics`` named) is a channel: message encoding ``cdr``,
schema encoding ``ros2msg`` with the schema name and text the recorder writes into bags
(:func:`neony_ros.bag.definitions.channel_schema`), so Foxglove or Lichtblick decode it as they
decode a bag. Topics are found as the recorder finds them: the graph is polled on a steady timer
(``polling_interval_s``); a topic that appears is advertised once it has a publisher, one
whose last publisher went away is unadvertised (its channel closed), hidden topics are left
out unless named. Subscriptions are raw (the received CDR bytes go to the client untouched)
with the QoS the recorder requests for the publishers' offers
(:func:`neony_ros.ros.bag_qos.request_for_offers`: transient-local for latched topics). The
last message of each latched topic is sent again when a client subscribes to it, so a view
opened later shows the latched state as a late ROS subscriber would.

A client that subscribes the moment a channel is advertised can be refused by foxglove-sdk
0.30.3 (it sends the advertisement before it records the channel for that client; the client gets
the status ``Unknown channel ID: N`` and no message ever). The SDK logs the refusal
(:data:`SDK_LOGGER`, :data:`REFUSED_SUBSCRIPTION`); the viewer hears it and advertises that
channel again (a new id, to every client), so the client subscribes once more.

The server advertises the ``time`` capability and sends the time of every ``/clock`` message
(sim time); a message's log time is the node's clock when it arrived (sim time under
``use_sim_time``, which ``neony_launch --view`` sets).

A port in use is one sentence and exit 2 (:func:`port_in_use`).
"""

import logging
import re
import socket
import threading
from typing import Collection

from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.qos import DurabilityPolicy

from neony_ros.bag import BagError, message_class
from neony_ros.bag.config import ViewerConfig
from neony_ros.bag.definitions import channel_schema, MESSAGE_ENCODING
from neony_ros.params import UsageError
from neony_ros.ros import topics as ifc
from neony_ros.ros.bag_qos import request_for_offers, selects
from neony_ros.ros.counting import CountedNode
from neony_ros.ros.parameters import declare_config
from neony_ros.ros.process import end_process, run_node
from neony_ros.ros.waiting import STEADY

#: History depth of each forwarding subscription.
QUEUE_DEPTH = 100
_NO_EVENTS = SubscriptionEventCallbacks(use_default_callbacks=False)

#: The pip requirement of the WebSocket server (pinned as in requirements.txt).
FOXGLOVE_REQUIREMENT = 'foxglove-sdk==0.30.3'
#: The logger foxglove-sdk (through pyo3-log) logs a refused subscription to, and the text.
SDK_LOGGER = 'foxglove.websocket.connected_client'
REFUSED_SUBSCRIPTION = re.compile(r'attempted to subscribe to unknown channel: (\d+)$')
FOXGLOVE_INSTALL = (f"the live view needs the foxglove-sdk package, which is not installed: "
                    f"pip install '{FOXGLOVE_REQUIREMENT}'.")


def port_in_use(address: str, port: int) -> str:
    """Return the sentence for a port another program holds, with how to choose another."""
    return (f'port {port} on {address} is in use (another viewer, a foxglove_bridge?); '
            f'choose another with --set viewer.port=N (neony_launch) or -p port:=N '
            '(viewer_node), or 0 for any free port.')


def bindable(address: str, port: int) -> bool:
    """Whether a TCP server could listen on ``address:port`` now."""
    family = socket.AF_INET6 if ':' in address else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        try:
            s.bind((address, port))
        except OSError:
            return False
    return True


def free_port(address: str, start: int, taken: Collection[int] = (), tries: int = 100) -> int:
    """Return the first port from ``start`` on that is bindable and not in ``taken``.

    ValueError (one sentence) when none of ``tries`` ports is free.
    """
    for port in range(start, min(start + tries, 65536)):
        if port not in taken and bindable(address, port):
            return port
    raise ValueError(f'no free port for a viewer in {start}..{start + tries - 1} on {address}; '
                     'choose another start with --set viewer.port=N.')


class _Listener(logging.Filter):
    """The server's callbacks (its own threads): note subscriptions and refused subscriptions.

    As a filter of :data:`SDK_LOGGER` it notes the channel id of each refused subscription
    (:data:`REFUSED_SUBSCRIPTION`) and lets every record through unchanged.
    """

    def __init__(self, wake):
        super().__init__()
        self.lock = threading.Lock()
        self.subscribed = []  # channel ids a client subscribed to, not yet answered
        self.refused = []     # channel ids a client's subscription to was refused
        self._wake = wake

    def on_subscribe(self, client, channel) -> None:
        with self.lock:
            self.subscribed.append(channel.id)
        self._wake()

    def on_unsubscribe(self, client, channel) -> None:
        """Nothing to do (defined: the server calls it, and says so when it is missing)."""

    def filter(self, record) -> bool:
        match = REFUSED_SUBSCRIPTION.search(record.getMessage())
        if match:
            with self.lock:
                self.refused.append(int(match.group(1)))
            self._wake()
        return True


class _Forwarded:
    """One served topic: its channel, raw subscription and (latched) last message."""

    def __init__(self, channel, subscription, type_name: str, latched: bool, schema):
        self.channel = channel
        self.schema = schema  # the channel's foxglove Schema, to advertise it again
        self.subscription = subscription
        self.type_name = type_name
        self.latched = latched
        self.last = None  # (bytes, log time) of a latched topic
        self.count = 0


class ViewerNode(CountedNode):
    """Holds the WebSocket server and one channel and raw subscription per served topic."""

    def __init__(self, **node_kwargs):
        super().__init__('viewer', **node_kwargs)
        self.config = c = declare_config(self, ViewerConfig)
        try:
            import foxglove
            from foxglove.websocket import Capability
        except ImportError:
            raise UsageError(FOXGLOVE_INSTALL) from None
        self._foxglove = foxglove
        self._fg_context = foxglove.Context()  # this node's channels only, not the global ones
        self._served = {}   # topic -> _Forwarded
        self._refused = {}  # topic -> the sentence said once about why it is not served
        self._by_channel = {}  # channel id -> topic
        self.last_time_ns = None
        self._resend = self.create_guard_condition(self._answer_subscriptions)
        self._listener = _Listener(self._resend.trigger)
        try:
            self.server = foxglove.start_server(
                name='neony_ros', host=c.address, port=c.port, capabilities=[Capability.Time],
                server_listener=self._listener, context=self._fg_context)
        except RuntimeError as exc:
            if c.port and not bindable(c.address, c.port):
                raise UsageError(port_in_use(c.address, c.port)) from None
            raise UsageError(f'the viewer could not serve on {c.address}:{c.port}: '
                              f'{exc}.') from None
        self.port = self.server.port
        logging.getLogger(SDK_LOGGER).addFilter(self._listener)  # hears refused subscriptions
        ifc.subscribe(self, ifc.CLOCK, self._on_clock)
        self.create_timer(c.polling_interval_s, self._poll, clock=STEADY)
        what = ', '.join(c.topics) if c.topics else 'every topic'
        self.get_logger().info(f'serving {what} on ws://{c.address}:{self.port} '
                               '(Foxglove WebSocket protocol)')
        self._poll()

    # -- topics -----------------------------------------------------------------------------

    def _poll(self) -> None:
        graph = dict(self.get_topic_names_and_types())
        for topic in list(self._served):
            # Our own subscription keeps the name on the graph: gone = no publisher left.
            if topic not in graph or self.count_publishers(topic) == 0:
                self._unserve(topic)
        for topic, types in graph.items():
            if topic in self._served or topic in self._refused or \
                    not selects(topic, self.config.topics):
                continue
            offers = [info.qos_profile for info in self.get_publishers_info_by_topic(topic)]
            if not offers:
                continue
            if len(types) != 1:
                self._refuse(topic, f'topic {topic} has several types ({", ".join(types)}); '
                             'it is not served.')
                continue
            try:
                cls = message_class(types[0])
                name, encoding, text = channel_schema(types[0])
            except BagError as exc:
                self._refuse(topic, f'topic {topic} is not served: {exc}')
                continue
            self._serve(topic, cls, name, encoding, text, offers)

    def _serve(self, topic, cls, type_name, encoding, text, offers) -> None:
        schema = self._foxglove.Schema(name=type_name, encoding=encoding, data=text.encode())
        channel = self._channel(topic, schema)
        qos = request_for_offers(offers, QUEUE_DEPTH)
        latched = qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
        served = _Forwarded(channel, None, type_name, latched, schema)
        served.subscription = self.create_subscription(
            cls, topic, lambda data, s=served: self._forward(s, data), qos, raw=True,
            event_callbacks=_NO_EVENTS)
        self._served[topic] = served
        self._by_channel[channel.id()] = topic
        self.get_logger().info(f'serving {topic} ({type_name}, {qos.durability.name.lower()})')

    def _channel(self, topic: str, schema):
        """Open (advertise to every client) a new channel of ``topic`` in the node's context."""
        return self._foxglove.Channel(topic, schema=schema, message_encoding=MESSAGE_ENCODING,
                                      context=self._fg_context)

    def _advertise_again(self, topic: str) -> None:
        """Close ``topic``'s channel and advertise a new one (a new id); the subscription stays.

        Every client sees the channel unadvertised and advertised again, and subscribes to it
        again if it wants the topic (Foxglove and Lichtblick do).
        """
        served = self._served[topic]
        old = served.channel.id()
        self._by_channel.pop(old, None)
        served.channel.close()  # first: a channel like an open one is that one, not a new one
        served.channel = self._channel(topic, served.schema)
        self._by_channel[served.channel.id()] = topic
        self.get_logger().info(
            f'a client subscribed to {topic} (channel {old}) before the server had recorded the '
            f'channel for it, and was refused: advertised again as channel '
            f'{served.channel.id()}')

    def _unserve(self, topic: str) -> None:
        served = self._served.pop(topic)
        self._by_channel.pop(served.channel.id(), None)
        self.destroy_subscription(served.subscription)
        served.channel.close()
        self.get_logger().info(f'{topic} has no publisher any more: unadvertised')

    def _refuse(self, topic: str, sentence: str) -> None:
        self._refused[topic] = sentence
        self.get_logger().warning(sentence)

    # -- messages ---------------------------------------------------------------------------

    def _forward(self, served: _Forwarded, data: bytes) -> None:
        now = self.get_clock().now().nanoseconds
        served.channel.log(data, log_time=now)
        served.count += 1
        if served.latched:
            served.last = (data, now)

    def _on_clock(self, msg) -> None:
        ns = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec
        self.last_time_ns = ns
        self.server.broadcast_time(ns)

    def _answer_subscriptions(self) -> None:
        """Answer what the server's threads noted since the last call.

        A channel of ours a client's subscription was refused for is advertised again (once
        however many clients were refused: :meth:`_advertise_again`); a latched topic's last
        message is sent again to the channel a client subscribed to (not to a channel closed
        meanwhile).
        """
        with self._listener.lock:
            ids, self._listener.subscribed = self._listener.subscribed, []
            refused, self._listener.refused = self._listener.refused, []
        for topic in dict.fromkeys(self._by_channel.get(i) for i in refused):
            if topic is not None:
                self._advertise_again(topic)
        for channel_id in ids:
            served = self._served.get(self._by_channel.get(channel_id))
            if served is not None and served.last is not None:
                served.channel.log(served.last[0], log_time=served.last[1])

    @property
    def served_topics(self) -> list:
        """The topics served now, sorted."""
        return sorted(self._served)

    def destroy_node(self):
        """Stop the server first: its clients see the connection close."""
        server = getattr(self, 'server', None)
        if server is not None:
            server.stop()
        listener = getattr(self, '_listener', None)
        if listener is not None:
            logging.getLogger(SDK_LOGGER).removeFilter(listener)
        return super().destroy_node()


def main(args=None):
    """Console script ``viewer_node``."""
    end_process(run_node(ViewerNode, args))


if __name__ == '__main__':
    main()
