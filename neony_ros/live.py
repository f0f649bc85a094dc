"""The live view without rclpy: the viewer's parameters, its sentences, schemas and ports.

``viewer_node`` (:mod:`neony_ros.nodes.viewer`) serves the graph over the Foxglove WebSocket
protocol with ``foxglove-sdk``; this module holds what needs no ROS: :class:`ViewerConfig`
(mirrored by ``config/neony.yaml``), the channel schema of a message type (the same ``ros2msg``
text and type name the recorder writes into bags, :mod:`neony_ros.bag.definitions`), the
sentence for a port in use, and :func:`free_port`, with which the launcher gives each of
several runs' viewers a port of its own.
"""

from dataclasses import dataclass
import ipaddress
import socket
from typing import Collection

from neony_ros.bag.config import _topic_names
from neony_ros.bag.definitions import message_definition
from neony_ros.params import param

#: The pip requirement of the WebSocket server (pinned as in requirements.txt).
FOXGLOVE_REQUIREMENT = 'foxglove-sdk==0.30.3'
FOXGLOVE_INSTALL = (f"the live view needs the foxglove-sdk package, which is not installed: "
                    f"pip install '{FOXGLOVE_REQUIREMENT}'.")
#: What every channel carries: the ROS 2 wire bytes, described by the .msg text.
MESSAGE_ENCODING = 'cdr'
SCHEMA_ENCODING = 'ros2msg'
DEFAULT_PORT = 8765


def _address(value) -> str:
    try:
        ipaddress.ip_address(value)
    except ValueError:
        return f'is {value!r}, not an IP address'
    return ''


@dataclass(frozen=True)
class ViewerConfig:
    """Parameters of the viewer node; all are fixed at start-up."""

    address: str = param(
        '127.0.0.1', 'IP address the WebSocket server binds to; the default keeps it on this '
        "machine (loopback), '0.0.0.0' serves every interface.",
        check=_address, words='an IPv4 or IPv6 address', read_only=True)
    port: int = param(
        DEFAULT_PORT, 'TCP port of the WebSocket server (ws://ADDRESS:PORT; 8765 is what '
        'Foxglove and Lichtblick open by default); 0 = any free port.', low=0, high=65535,
        read_only=True)
    topics: tuple = param(
        [], 'Absolute names of the topics to serve; empty = every topic of the graph, '
        'including topics that appear later (found by polling; hidden topics, with a name part '
        "starting with '_', are left out unless named here).", strings=True,
        check=_topic_names, words='absolute topic names', read_only=True)
    polling_interval_s: float = param(
        0.2, 'Wall-clock period (s) of looking for topics that appeared or went away.',
        low=0.01, high=60.0, read_only=True)


def channel_schema(type_name: str) -> tuple:
    """Return ``(schema name, schema encoding, schema text)`` of ``pkg/msg/Type``.

    The name and text are those rosbag2 (and this project's recorder) writes into a bag:
    BagError when the type's .msg files are not installed.
    """
    return type_name, SCHEMA_ENCODING, message_definition(type_name)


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
