"""``neony_bag record``: run recorder_node with the ROS parameters matching the options.

``neony_bag record -o out /a`` is ``recorder_node --ros-args -p output:=out -p topics:=['/a']``.
"""

import argparse

from neony_ros.bag_verbs.common import positive_int, ros_args, run_node, yaml_strings

HELP = 'run recorder_node (every topic by default)'
DESCRIPTION = None


def add_arguments(parser) -> None:
    parser.add_argument('topics', nargs='*', metavar='TOPIC',
                        help='topics to record; none = every topic, also ones appearing later')
    parser.add_argument('-o', '--output',
                        help='bag folder to create (default runs/<date>/bag)')
    parser.add_argument('--exclude', action='append', metavar='PATTERN',
                        help='a regular expression of topics not to record (repeatable)')
    parser.add_argument('--compression-format', choices=['none', 'zstd', 'lz4'],
                        help='MCAP chunk compression')
    parser.add_argument('--chunk-size', type=positive_int, metavar='BYTES',
                        help='MCAP chunk size in bytes')
    parser.add_argument('--use-sim-time', action='store_true',
                        help='log times on /clock (use_sim_time)')
    parser.add_argument('--ros-args', nargs=argparse.REMAINDER, default=[],
                        help='further ROS arguments for the node')


def record_ros_args(args) -> list[str]:
    """Return the recorder_node ROS arguments matching ``neony_bag record``'s options."""
    params = []
    if args.output:
        params.append(f'output:={args.output}')
    if args.topics:
        params.append(f'topics:={yaml_strings(args.topics)}')
    if args.exclude:
        params.append(f'exclude:={yaml_strings(args.exclude)}')
    if args.compression_format:
        params.append(f'compression:={args.compression_format}')
    if args.chunk_size is not None:
        params.append(f'chunk_size:={args.chunk_size}')
    if args.use_sim_time:
        params.append('use_sim_time:=true')
    return ros_args(params, args.ros_args)


def main(args) -> int:
    return run_node('neony_ros.nodes.recorder', record_ros_args(args))
