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

The server advertises the ``time`` capability and sends the time of every ``/clock`` message
(sim time); a message's log time is the node's clock when it arrived (sim time under
``use_sim_time``, which ``neony_launch --view`` sets).

A port in use is one sentence and exit 2 (:func:`port_in_use`).
"""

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


class _Listener:
    """The server's callbacks (its own thread): note which channels a client subscribed to."""

    def __init__(self, wake):
        self.lock = threading.Lock()
        self.subscribed = []  # channel ids a client subscribed to, not yet answered
        self._wake = wake

    def on_subscribe(self, client, channel) -> None:
        with self.lock:
            self.subscribed.append(channel.id)
        self._wake()


class _Forwarded:
    """One served topic: its channel, raw subscription and (latched) last message."""

    def __init__(self, channel, subscription, type_name: str, latched: bool):
        self.channel = channel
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
        fg = self._foxglove
        channel = fg.Channel(topic, schema=fg.Schema(name=type_name, encoding=encoding,
                                                     data=text.encode()),
                             message_encoding=MESSAGE_ENCODING, context=self._fg_context)
        qos = request_for_offers(offers, QUEUE_DEPTH)
        latched = qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
        served = _Forwarded(channel, None, type_name, latched)
        served.subscription = self.create_subscription(
            cls, topic, lambda data, s=served: self._forward(s, data), qos, raw=True,
            event_callbacks=_NO_EVENTS)
        self._served[topic] = served
        self._by_channel[channel.id()] = topic
        self.get_logger().info(f'serving {topic} ({type_name}, {qos.durability.name.lower()})')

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
        """Send a latched topic's last message again to the channel a client subscribed to."""
        with self._listener.lock:
            ids, self._listener.subscribed = self._listener.subscribed, []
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
        return super().destroy_node()


def main(args=None):
    """Console script ``viewer_node``."""
    end_process(run_node(ViewerNode, args))


if __name__ == '__main__':
    main()
