"""``neony_bag info``: what ``ros2 bag info`` prints (Jazzy's layout); needs no ROS."""

from pathlib import Path
import sys

from neony_ros.bag.reader import BagReader
from neony_ros.bag_verbs.common import format_seconds, format_size, format_time_point

HELP = 'what ros2 bag info prints'
DESCRIPTION = None

SERVICE_EVENT_SUFFIX = '/_service_event'


def add_arguments(parser) -> None:
    parser.add_argument('bag', nargs='+', help='bag folder(s) or .mcap file(s), read as one')
    parser.add_argument('-t', '--topic-name', action='store_true',
                        help='only print the topic names')


def is_service_event_topic(topic: str, type_name: str) -> bool:
    """rosbag2's test: the topic ends in ``/_service_event``, the type is ``*/srv/*_Event``."""
    return (len(topic) > len(SERVICE_EVENT_SUFFIX) and topic.endswith(SERVICE_EVENT_SUFFIX)
            and len(type_name) > len('_Event') and '/srv/' in type_name
            and type_name.endswith('_Event'))


def format_info(reader: BagReader, names: list[str]) -> str:
    """Return what ``ros2 bag info`` prints for this bag (Jazzy's layout, 19-column labels).

    Service event topics (``/<service>/_service_event``) are listed as rosbag2 lists them:
    not among the topics nor in the message count, but under "Service information", each
    with its service name, service type and event count.
    """
    pad = ' ' * 19
    services = [t for t in reader.topics.values()
                if is_service_event_topic(t.name, t.type_name)]
    plain = [t for t in reader.topics.values() if t.name not in {s.name for s in services}]
    lines = ['', 'Files:             ' + (names[0] if names else '')]
    lines += [pad + name for name in names[1:]]
    lines += [
        f'Bag size:          {format_size(reader.size_bytes)}',
        'Storage id:        mcap',
        f'ROS Distro:        {reader.ros_distro or "unknown"}',
        f'Duration:          {format_seconds(reader.duration_ns)}s',
        f'Start:             {format_time_point(reader.start_ns)}',
        f'End:               {format_time_point(reader.end_ns)}',
        f'Messages:          {sum(t.message_count for t in plain)}',
    ]
    topics = [f'Topic: {t.name} | Type: {t.type_name} | Count: {t.message_count} | '
              f'Serialization Format: {t.serialization_format}' for t in plain]
    lines.append('Topic information: ' + (topics[0] if topics else ''))
    lines += [pad + t for t in topics[1:]]
    events = [f'Service: {t.name[:-len(SERVICE_EVENT_SUFFIX)]} | '
              f'Type: {t.type_name[:-len("_Event")]} | Event Count: {t.message_count} | '
              f'Serialization Format: {t.serialization_format}' for t in services]
    lines += [f'Service:           {len(services)}',
              'Service information: ' + (events[0] if events else '')]
    lines += [pad + '  ' + e for e in events[1:]]  # rosbag2 indents these two more
    if reader.notice:
        lines += ['', reader.notice]
    return '\n'.join(lines) + '\n'


def file_names(reader: BagReader, bags: list[Path]) -> list[str]:
    """Files as rosbag2 lists them: relative to their bag folder, or as given."""
    names = []
    for path in reader.files:
        folder = next((b for b in bags if b.is_dir() and path.parent == b), None)
        names.append(path.name if folder is not None and len(bags) == 1 else str(path))
    return names


def main(args) -> int:
    bags = [Path(b) for b in args.bag]
    reader = BagReader(bags)
    if args.topic_name:  # as ros2 bag info -t: the topic names, sorted, no service events
        print('\n'.join(sorted(t.name for t in reader.topics.values()
                               if not is_service_event_topic(t.name, t.type_name))))
        return 0
    sys.stdout.write(format_info(reader, file_names(reader, bags)))
    return 0
