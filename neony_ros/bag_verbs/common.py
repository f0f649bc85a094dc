"""What the ``neony_bag`` verbs share: argument validators, text formats, running a node."""

import argparse
from pathlib import Path
import time

from neony_ros.bag.reader import BagReader

#: The exit code of bad input (not a bag, an unknown topic, ...), as argparse's own.
USAGE_ERROR = 2


# -- argument validators ---------------------------------------------------------------------

def positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f'{text} is not a positive number of bytes')
    return value


def positive_float(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f'{text} is not a positive factor')
    return value


def non_negative_float(text: str) -> float:
    value = float(text)
    if not value >= 0:
        raise argparse.ArgumentTypeError(f'{text} is not a non-negative number of seconds')
    return value


def check_bag_arg(args) -> None:
    """play: refuse a path that is not a readable bag here, with the reader's sentence."""
    if args.verb == 'play':
        reader = BagReader(Path(args.bag))
        if args.topics:
            reader.messages(args.topics)  # unknown topics: one sentence


# -- text as rosbag2 prints it ---------------------------------------------------------------

def format_size(n: int) -> str:
    """Bytes as rosbag2 prints them (B, KiB, MiB, ...; one decimal above bytes)."""
    size, units = float(n), ['B', 'KiB', 'MiB', 'GiB', 'TiB']
    index = 0
    while size >= 1024 and index < 4:
        size /= 1024
        index += 1
    return f'{size:.0f} {units[index]}' if index == 0 else f'{size:.1f} {units[index]}'


def format_seconds(ns: int) -> str:
    """Nanoseconds as ``<s>.<9 digits>``."""
    return f'{ns // 1_000_000_000}.{ns % 1_000_000_000:09d}'


def format_time_point(ns: int) -> str:
    """``Dec 13 2026 14:16:24.000001000 (1765635384.000001000)`` in local time, as rosbag2."""
    local = time.localtime(ns // 1_000_000_000)
    return (f'{time.strftime("%b %e %Y %H:%M:%S", local)}.{ns % 1_000_000_000:09d} '
            f'({format_seconds(ns)})')


# -- record and play: a node's main with ROS arguments ----------------------------------------

def yaml_strings(values) -> str:
    """Return a ROS string-array parameter value: ``['a', 'b']``, YAML single-quoted."""
    return '[' + ', '.join("'" + v.replace("'", "''") + "'" for v in values) + ']'


def ros_args(params: list[str], extra: list[str]) -> list[str]:
    """Return ``--ros-args -p P ...`` for ``params``, then ``extra`` (a leading --ros-args off)."""
    out = ['--ros-args']
    for p in params:
        out += ['-p', p]
    extra = list(extra or [])
    if extra[:1] == ['--ros-args']:
        extra = extra[1:]
    return out + extra


def run_node(module: str, node_ros_args: list[str]) -> int:
    """Run a node module's console-script ``main`` here; return its exit code."""
    import importlib

    from neony_ros.ros.process import inside_command
    node_main = importlib.import_module(module).main
    try:
        with inside_command():
            code = node_main(args=['neony_bag'] + node_ros_args)
    except SystemExit as exit_:  # inside a command the node mains end with SystemExit(code)
        code = exit_.code
    return 0 if code is None else int(code)
