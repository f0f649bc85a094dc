"""Typed parameters of recorder_node, player_node and viewer_node (no rclpy), in config/neony.yaml.

The recorder follows ``ros2 bag record``'s defaults where they exist: every topic of the graph
(topics appearing later too, found by polling), hidden topics (a name part starting with ``_``)
left out, ``/rosout`` and ``/parameter_events`` recorded like any other topic, MCAP chunks of
768 KiB. The player follows ``ros2 bag play``'s: rate 1, the recorded QoS offered again,
``/clock`` at 40 Hz when asked for. The viewer selects topics as the recorder does and serves
them on loopback unless asked otherwise.
"""

from dataclasses import dataclass
import ipaddress
import re

from neony_ros.bag.writer import COMPRESSIONS, DEFAULT_CHUNK_SIZE
from neony_ros.params import param


def topic_names(value) -> str:
    bad = [v for v in value if not v.startswith('/') or v.endswith('/') or ' ' in v]
    if bad:
        return f'has {", ".join(repr(b) for b in bad)}, not absolute topic names'
    return ''


def _throttle_items(value: str) -> list:
    return [item.strip() for item in value.split(',') if item.strip()]


def _throttles(value) -> str:
    items = _throttle_items(value)
    for item in items:
        topic, sep, rate = item.partition('=')
        try:
            ok = sep and float(rate) > 0 and not topic_names([topic])
        except ValueError:
            ok = False
        if not ok:
            return f'has {item!r}, not TOPIC=HZ (an absolute topic name, a rate above 0)'
    topics = [item.partition('=')[0] for item in items]
    twice = sorted({t for t in topics if topics.count(t) > 1})
    if twice:
        return f'names {twice[0]} twice'
    return ''


def throttle_periods(value: str) -> dict:
    """Return ``{topic: least log-time interval (ns)}`` of a checked ``throttle`` value."""
    return {topic: int(1e9 / float(rate))
            for topic, _, rate in (item.partition('=') for item in _throttle_items(value))}


def _patterns(value) -> str:
    for pattern in value:
        try:
            re.compile(pattern)
        except re.error as exc:
            return f'has {pattern!r}, not a regular expression ({exc})'
    return ''


@dataclass(frozen=True)
class RecorderConfig:
    """Parameters of the recorder node; all are fixed at start-up."""

    output: str = param(
        '', 'Bag folder to create; it must not exist or be empty. Empty = '
        'runs/<date-time>/bag under the current directory.',
        words='a folder path that does not exist or is empty (empty = runs/<date-time>/bag)',
        read_only=True)
    topics: tuple = param(
        [], 'Absolute names of the topics to record; empty = every topic of the graph, '
        'including topics that appear later (hidden topics, with a name part starting with '
        "'_', are left out unless named here).", strings=True, check=topic_names,
        words='absolute topic names', read_only=True)
    exclude: tuple = param(
        [], 'Regular expressions (Python re.search); a topic matching any of them is not '
        'recorded.', strings=True, check=_patterns, words='regular expressions',
        read_only=True)
    throttle: str = param(
        '/neony/scene=1', "Topics recorded at most at a rate, as 'TOPIC=HZ' items separated by "
        "commas (per second of the recorder's clock: sim time in a run): a message comes into "
        'the bag only when that long has passed since the last one of its topic. The default '
        "keeps the scene (8 KB a message, 89 % of a run's bytes at its 10 Hz) to 1 Hz: enough "
        "to replay the robot, a fifth of the bag. '' = every message of every topic.",
        check=_throttles, words="'TOPIC=HZ' items separated by commas, each topic once, or ''",
        read_only=True)
    compression: str = param(
        'zstd', 'MCAP chunk compression (rosbag2, rosbags and Foxglove read all three). zstd '
        "by default: a 30-epoch elation run's bag is half the size of lz4's for little CPU "
        'once the scene is throttled (docs/launch.md).',
        choices=tuple(COMPRESSIONS), read_only=True)
    chunk_size: int = param(
        DEFAULT_CHUNK_SIZE, 'MCAP chunk size (bytes, uncompressed): a chunk is written when '
        'it reaches this size or max_chunk_age_s.', low=1024, high=2**30, read_only=True)
    max_chunk_age_s: float = param(
        1.0, 'Wall-clock age (s) at which an unfinished chunk is written anyway, so a killed '
        'recorder loses at most this much.', low=0.01, high=3600.0, read_only=True)
    polling_interval_s: float = param(
        0.1, 'Wall-clock period (s) of looking for new topics in the graph (ros2 bag record: '
        '0.1 s).', low=0.01, high=60.0, read_only=True)
    queue_depth: int = param(
        10000, 'History depth of each recording subscription: messages that may arrive while '
        'the recorder is busy before one is dropped.', low=1, high=1000000, read_only=True)


@dataclass(frozen=True)
class PlayerConfig:
    """Parameters of the player node; ``rate`` may change at run time."""

    bag: str = param(
        '', 'The bag to replay: a bag folder (with metadata.yaml) or one .mcap file.',
        words='a bag folder or an .mcap file', read_only=True)
    rate: float = param(
        1.0, 'Replay speed factor: 2 plays twice as fast as recorded.', low=0.001, high=1000.0)
    loop: bool = param(
        False, 'Start again from the beginning at the end, until stopped.', read_only=True)
    topics: tuple = param(
        [], 'Replay only these topics (absolute names); empty = every topic of the bag.',
        strings=True, check=topic_names, words='absolute topic names', read_only=True)
    start_offset_s: float = param(
        0.0, 'Start this many seconds after the bag start (its first message).',
        low=0.0, high=1e9, read_only=True)
    clock: bool = param(
        False, 'Publish /clock from the bag log times (each message is preceded by its own '
        'time, and the time advances at clock_rate_hz between messages), so use_sim_time '
        'nodes follow the replay; a recorded /clock is then not replayed.', read_only=True)
    clock_rate_hz: float = param(
        40.0, 'Wall-clock rate of /clock between messages when clock is on (ros2 bag play: '
        '40 Hz).', low=0.1, high=1000.0, read_only=True)
    paused: bool = param(
        False, 'Start paused: nothing is published until /player/resume or /player/step.',
        read_only=True)
    start_delay_s: float = param(
        1.0, 'Wall time (s) between creating the publishers and the first message, so '
        'subscribers already running are discovered and matched and get every message.',
        low=0.0, high=3600.0, read_only=True)
    wait_for_subscribers: int = param(
        0, 'Start only once this many subscriptions are matched, counted over all the '
        "player's publishers (/clock included); with start_delay_s, a guarantee that "
        'subscribers already running get every message. 0 = do not wait.',
        low=0, high=100000, read_only=True)
    queue_depth: int = param(
        1000, 'History depth of each replay publisher: reliable messages a slow subscriber '
        'may fall behind by without losing one, and what a late subscriber gets of a '
        'latched (transient-local) topic.', low=1, high=1000000, read_only=True)
    wait_acked_s: float = param(
        5.0, 'At the end, wait up to this long (wall time) for every reliable subscriber to '
        'acknowledge every message before exiting.', low=0.0, high=3600.0, read_only=True)


#: The viewer's default port: what Foxglove and Lichtblick open by default.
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
        check=topic_names, words='absolute topic names', read_only=True)
    polling_interval_s: float = param(
        0.2, 'Wall-clock period (s) of looking for topics that appeared or went away.',
        low=0.01, high=60.0, read_only=True)
