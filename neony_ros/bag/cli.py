"""``neony_bag``: the verbs of ``ros2 bag`` for this project's bags (info, export, record, play).

``info``, ``export`` and ``recover`` (copy a killed recorder's bag into a finished one) work on
bags here (``info`` and ``recover`` need no ROS at all; ``export`` decodes a type that is not
installed from the definition the bag carries); ``record`` and ``play``
run the recorder and player nodes' ``main`` with the matching ROS parameters, so
``neony_bag record -o out /a`` is ``recorder_node --ros-args -p output:=out -p topics:=['/a']``.
Bad input (not a bag, a truncated file, an unknown topic) gets one sentence on stderr and
exit code 2.
"""

import argparse
import csv
import dataclasses
from pathlib import Path
import sys
import time

from neony_ros.bag.errors import BagError
from neony_ros.bag.reader import BagReader

USAGE_ERROR = 2


# -- info ----------------------------------------------------------------------------------

def _size(n: int) -> str:
    """Bytes as rosbag2 prints them (B, KiB, MiB, ...; one decimal above bytes)."""
    size, units = float(n), ['B', 'KiB', 'MiB', 'GiB', 'TiB']
    index = 0
    while size >= 1024 and index < 4:
        size /= 1024
        index += 1
    return f'{size:.0f} {units[index]}' if index == 0 else f'{size:.1f} {units[index]}'


def _seconds(ns: int) -> str:
    return f'{ns // 1_000_000_000}.{ns % 1_000_000_000:09d}'


def _time_point(ns: int) -> str:
    """``Dec 13 2026 14:16:24.000001000 (1765635384.000001000)`` in local time, as rosbag2."""
    local = time.localtime(ns // 1_000_000_000)
    return (f'{time.strftime("%b %e %Y %H:%M:%S", local)}.{ns % 1_000_000_000:09d} '
            f'({_seconds(ns)})')


SERVICE_EVENT_SUFFIX = '/_service_event'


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
        f'Bag size:          {_size(reader.size_bytes)}',
        'Storage id:        mcap',
        f'ROS Distro:        {reader.ros_distro or "unknown"}',
        f'Duration:          {_seconds(reader.duration_ns)}s',
        f'Start:             {_time_point(reader.start_ns)}',
        f'End:               {_time_point(reader.end_ns)}',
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


def _file_names(reader: BagReader, bags: list[Path]) -> list[str]:
    """Files as rosbag2 lists them: relative to their bag folder, or as given."""
    names = []
    for path in reader.files:
        folder = next((b for b in bags if b.is_dir() and path.parent == b), None)
        names.append(path.name if folder is not None and len(bags) == 1 else str(path))
    return names


def cmd_info(args) -> int:
    bags = [Path(b) for b in args.bag]
    reader = BagReader(bags)
    if args.topic_name:  # as ros2 bag info -t: the topic names, sorted, no service events
        print('\n'.join(sorted(t.name for t in reader.topics.values()
                               if not is_service_event_topic(t.name, t.type_name))))
        return 0
    sys.stdout.write(format_info(reader, _file_names(reader, bags)))
    return 0


# -- export --------------------------------------------------------------------------------

def flatten(msg, prefix: str = '') -> dict:
    """Return a message's fields as ``{column: value}``: nested joined by '.', arrays by index.

    ``header.stamp.sec``, ``position.0``, ``layout.dim.0.label``: the names pandas users
    expect from ``json_normalize``-style flattening.
    """
    out = {}
    if hasattr(msg, 'get_fields_and_field_types'):
        for name in msg.get_fields_and_field_types():
            out.update(flatten(getattr(msg, name), f'{prefix}{name}.'))
        return out
    if dataclasses.is_dataclass(msg) and not isinstance(msg, type):  # decoded from the bag
        for f in dataclasses.fields(msg):
            # rosbags annotates constants and __msgtype__ as 'ClassVar[...]' strings, which
            # dataclasses takes for fields: they are not (rclpy lists no constants either)
            if 'ClassVar' not in str(f.type):
                out.update(flatten(getattr(msg, f.name), f'{prefix}{f.name}.'))
        return out
    key = prefix[:-1]
    if isinstance(msg, (bytes, bytearray)):
        msg = list(msg)
    if hasattr(msg, 'item') and getattr(msg, 'ndim', 1) == 0:  # a numpy scalar
        msg = msg.item()
    if isinstance(msg, str):
        out[key] = msg
    elif hasattr(msg, '__len__') and hasattr(msg, '__getitem__'):
        for i, item in enumerate(msg):
            out.update(flatten(item, f'{prefix}{i}.'))
    elif isinstance(msg, float):
        out[key] = repr(float(msg))  # the shortest text that reads back as the same float
    else:
        out[key] = msg
    return out


def merge_columns(columns: list[str], row_keys) -> None:
    """Add a row's new columns to ``columns``, each right after the row's previous column.

    Rows of a variable-length array (``position.0`` in one row, ``position.0..2`` in the next)
    keep an array's columns together, in the message's field order.
    """
    known = set(columns)
    previous = None
    for key in row_keys:
        if key not in known:
            columns.insert(columns.index(previous) + 1 if previous is not None else 0, key)
            known.add(key)
        previous = key


def csv_paths(out: Path, topics: list[str]) -> dict[str, Path]:
    """One topic: ``out`` itself. Several: ``<out stem>_<topic with / as _>.csv`` beside it."""
    if len(topics) == 1:
        return {topics[0]: out}
    stem = out.stem if out.suffix == '.csv' else out.name
    return {t: out.with_name(f'{stem}_{t.strip("/").replace("/", "_")}.csv') for t in topics}


def cmd_export(args) -> int:
    reader = BagReader([Path(b) for b in args.bag])
    topics = list(dict.fromkeys(args.topics))
    # An unknown topic, or a type neither installed nor defined in the bag (or whose
    # definition does not parse), is refused before anything is written.
    reader.decoders(topics)
    paths = csv_paths(Path(args.csv), topics)
    for path in paths.values():  # a path that cannot be written is refused before any is
        if path.is_dir():
            raise BagError(f'--csv {path} is a folder; give the name of a .csv file.')
        above = next((d for d in path.parents if d.exists()), None)
        if above is not None and not above.is_dir():
            raise BagError(f'--csv {path} cannot be written: {above} is a file, not a folder.')
    if reader.notice:
        print(reader.notice, file=sys.stderr)
    rows: dict[str, list[dict]] = {t: [] for t in topics}
    for topic, msg, log_time in reader.deserialized(topics):
        row = {'log_time_ns': log_time, 'log_time_s': _seconds(log_time)}
        row.update(flatten(msg))
        rows[topic].append(row)
    for topic, path in paths.items():
        columns = ['log_time_ns', 'log_time_s']
        shapes = set()
        for row in rows[topic]:
            shape = tuple(row)
            if shape not in shapes:  # rows of one shape add nothing new
                shapes.add(shape)
                merge_columns(columns, shape)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            with path.open('w', newline='') as stream:
                writer = csv.DictWriter(stream, fieldnames=columns, restval='')
                writer.writeheader()
                writer.writerows(rows[topic])
        except OSError as exc:
            raise BagError(f'Cannot write {path}: {exc.strerror}.') from None
        print(f'{topic}: {len(rows[topic])} rows x {len(columns)} columns -> {path}')
    return 0


# -- recover -------------------------------------------------------------------------------------

def cmd_recover(args) -> int:
    from neony_ros.bag.recover import recover
    reader = recover([Path(b) for b in args.bag], Path(args.output),
                     compression=args.compression_format or 'none',
                     progress=lambda n: print(f'  {n} messages copied', flush=True))
    if reader.notice:
        print(reader.notice)
    topics = len(reader.topics)
    print(f'{args.output}: {reader.message_count} messages on {topics} '
          f'topic{"" if topics == 1 else "s"}, a finished bag.')
    return 0


# -- record and play ---------------------------------------------------------------------------

def _yaml_strings(values) -> str:
    """Return a ROS string-array parameter value: ``['a', 'b']``, YAML single-quoted."""
    return '[' + ', '.join("'" + v.replace("'", "''") + "'" for v in values) + ']'


def record_ros_args(args) -> list[str]:
    """Return the recorder_node ROS arguments matching ``neony_bag record``'s options."""
    params = []
    if args.output:
        params.append(f'output:={args.output}')
    if args.topics:
        params.append(f'topics:={_yaml_strings(args.topics)}')
    if args.exclude:
        params.append(f'exclude:={_yaml_strings(args.exclude)}')
    if args.compression_format:
        params.append(f'compression:={args.compression_format}')
    if args.chunk_size is not None:
        params.append(f'chunk_size:={args.chunk_size}')
    if args.use_sim_time:
        params.append('use_sim_time:=true')
    return _ros_args(params, args.ros_args)


def play_ros_args(args) -> list[str]:
    """Return the player_node ROS arguments matching ``neony_bag play``'s options."""
    params = [f'bag:={args.bag}', f'rate:={float(args.rate)!r}']
    if args.loop:
        params.append('loop:=true')
    if args.topics:
        params.append(f'topics:={_yaml_strings(args.topics)}')
    if args.start_offset:
        params.append(f'start_offset_s:={float(args.start_offset)!r}')
    if args.clock:
        params.append('clock:=true')
    if args.paused:
        params.append('paused:=true')
    return _ros_args(params, args.ros_args)


def _ros_args(params: list[str], extra: list[str]) -> list[str]:
    out = ['--ros-args']
    for p in params:
        out += ['-p', p]
    extra = list(extra or [])
    if extra[:1] == ['--ros-args']:
        extra = extra[1:]
    return out + extra


def _run_node(module: str, ros_args: list[str]) -> int:
    """Run a node module's console-script ``main`` here; return its exit code."""
    import importlib

    from neony_ros.nodes.process import inside_command
    node_main = importlib.import_module(module).main
    try:
        with inside_command():
            code = node_main(args=['neony_bag'] + ros_args)
    except SystemExit as exit_:  # inside a command the node mains end with SystemExit(code)
        code = exit_.code
    return 0 if code is None else int(code)


def cmd_record(args) -> int:
    return _run_node('neony_ros.nodes.recorder', record_ros_args(args))


def cmd_play(args) -> int:
    if not args.view:
        return _run_node('neony_ros.nodes.player', play_ros_args(args))
    viewer = _start_viewer(args)
    if isinstance(viewer, int):
        return viewer
    try:
        return _run_node('neony_ros.nodes.player', play_ros_args(args))
    finally:
        _stop_viewer(viewer)


#: How long ``play --view`` waits for its viewer to listen (s).
VIEWER_START_S = 20.0


def _start_viewer(args):
    """Start viewer_node beside the player; return its process, or an exit code (2: port)."""
    import socket
    import subprocess
    import time

    from neony_ros.launch.processes import executable_path, node_env
    from neony_ros.names import VIEWER
    argv = [executable_path(VIEWER[0]), '--ros-args', '-p', f'port:={args.view_port}']
    if args.clock:  # log times and the clients' time follow the bag's /clock
        argv += ['-p', 'use_sim_time:=true']
    proc = subprocess.Popen(argv, env=node_env(None))
    deadline = time.monotonic() + VIEWER_START_S
    while proc.poll() is None and time.monotonic() < deadline:
        try:
            with socket.create_connection(('127.0.0.1', args.view_port), timeout=0.5):
                print(f'neony_bag play: viewer: ws://127.0.0.1:{args.view_port}', flush=True)
                return proc
        except OSError:
            time.sleep(0.1)  # not listening yet: nothing to await but the port
    if proc.poll() is None:
        _stop_viewer(proc)
        print(f'neony_bag play: the viewer did not listen on port {args.view_port} within '
              f'{VIEWER_START_S:g} s.', file=sys.stderr)
        return 1
    return 2 if proc.returncode == 2 else 1  # it said why (a port in use: one sentence)


def _stop_viewer(proc) -> None:
    import signal
    import subprocess
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


# -- the command line ----------------------------------------------------------------------------

def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f'{text} is not a positive number of bytes')
    return value


def _positive_float(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f'{text} is not a positive factor')
    return value


def _non_negative_float(text: str) -> float:
    value = float(text)
    if not value >= 0:
        raise argparse.ArgumentTypeError(f'{text} is not a non-negative number of seconds')
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='neony_bag', description='Inspect, export, record and replay rosbag2 MCAP bags '
        '(the verbs of ros2 bag).')
    verbs = parser.add_subparsers(dest='verb', required=True, metavar='VERB')

    info = verbs.add_parser('info', help='what ros2 bag info prints')
    info.add_argument('bag', nargs='+', help='bag folder(s) or .mcap file(s), read as one')
    info.add_argument('-t', '--topic-name', action='store_true',
                      help='only print the topic names')
    info.set_defaults(run=cmd_info)

    export = verbs.add_parser(
        'export', help='topics as CSV (fields flattened into columns, plus the log time)',
        description="Write each topic's messages as CSV rows: log_time_ns, log_time_s, then "
        'every field flattened (header.stamp.sec, position.0, ...). With one topic --csv is '
        'the file; with several, each goes to <csv stem>_<topic with / as _>.csv beside it.')
    export.add_argument('bag', nargs='+', help='bag folder(s) or .mcap file(s)')
    export.add_argument('--topics', nargs='+', required=True, metavar='TOPIC')
    export.add_argument('--csv', required=True, metavar='OUT', help='the CSV file to write')
    export.set_defaults(run=cmd_export)

    recover = verbs.add_parser(
        'recover', help='copy a bag (also one whose recorder was killed) into a finished one',
        description='Copy every readable message, with its times, topics, definitions and '
        'QoS, into a new bag folder with a summary in each file and metadata.yaml, so that '
        'rosbags, ros2 bag and Foxglove open it. The original is not changed.')
    recover.add_argument('bag', nargs='+', help='bag folder(s) or .mcap file(s)')
    recover.add_argument('-o', '--output', required=True, help='the new bag folder')
    recover.add_argument('--compression-format', choices=['none', 'zstd', 'lz4'],
                         help='MCAP chunk compression of the copy')
    recover.set_defaults(run=cmd_recover)

    record = verbs.add_parser('record', help='run recorder_node (every topic by default)')
    record.add_argument('topics', nargs='*', metavar='TOPIC',
                        help='topics to record; none = every topic, also ones appearing later')
    record.add_argument('-o', '--output', help='bag folder to create (default runs/<date>/bag)')
    record.add_argument('--exclude', action='append', metavar='PATTERN',
                        help='a regular expression of topics not to record (repeatable)')
    record.add_argument('--compression-format', choices=['none', 'zstd', 'lz4'],
                        help='MCAP chunk compression')
    record.add_argument('--chunk-size', type=_positive_int, metavar='BYTES',
                        help='MCAP chunk size in bytes')
    record.add_argument('--use-sim-time', action='store_true',
                        help='log times on /clock (use_sim_time)')
    record.add_argument('--ros-args', nargs=argparse.REMAINDER, default=[],
                        help='further ROS arguments for the node')
    record.set_defaults(run=cmd_record)

    play = verbs.add_parser('play', help='run player_node on a bag')
    play.add_argument('bag', help='bag folder or .mcap file')
    play.add_argument('-r', '--rate', type=_positive_float, default=1.0,
                      help='speed factor (default 1)')
    play.add_argument('-l', '--loop', action='store_true', help='start again at the end')
    play.add_argument('--topics', nargs='+', metavar='TOPIC', help='replay only these topics')
    play.add_argument('--start-offset', type=_non_negative_float, default=0.0,
                      metavar='SECONDS', help='start this many seconds into the bag')
    play.add_argument('--clock', action='store_true',
                      help='publish /clock from the bag log times')
    play.add_argument('--paused', action='store_true',
                      help='start paused (/player/resume, /player/step)')
    play.add_argument('--view', action='store_true',
                      help='start viewer_node beside the player: the replay live in Foxglove '
                           'or Lichtblick (docs/viewer.md)')
    play.add_argument('--view-port', type=int, default=8765, metavar='PORT',
                      help='--view: the viewer port on 127.0.0.1 (default 8765)')
    play.add_argument('--ros-args', nargs=argparse.REMAINDER, default=[],
                      help='further ROS arguments for the node')
    play.set_defaults(run=cmd_play)
    return parser


def _check_bag_arg(args) -> None:
    """play: refuse a path that is not a readable bag here, with the reader's sentence."""
    if args.verb == 'play':
        reader = BagReader(Path(args.bag))
        if args.topics:
            reader.messages(args.topics)  # unknown topics: one sentence


def main(argv=None) -> int:
    """Console script ``neony_bag``; returns the exit code (2: bad input, one sentence)."""
    args = build_parser().parse_args(argv)
    try:
        _check_bag_arg(args)
        return args.run(args)
    except BagError as exc:
        print(f'neony_bag {args.verb}: {exc}', file=sys.stderr)
        return USAGE_ERROR


if __name__ == '__main__':
    sys.exit(main())
