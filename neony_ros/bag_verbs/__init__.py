"""``neony_bag``: the verbs of ``ros2 bag`` for this project's bags.

``neony_bag VERB ...``, one verb per module here (as ``ros2bag/verb/*.py``), each with
``add_arguments(parser)`` and ``main(args) -> int``:

- ``info``: what ``ros2 bag info`` prints (no ROS needed);
- ``export``: topics as CSV (a type that is not installed is decoded from the definition the
  bag carries);
- ``recover``: copy a killed recorder's bag into a finished one (no ROS needed);
- ``record``, ``play``: run the recorder and player nodes' ``main`` with the matching ROS
  parameters, so ``neony_bag record -o out /a`` is
  ``recorder_node --ros-args -p output:=out -p topics:=['/a']``.

Exit codes: 0 done, 1 failure (a node failed, the viewer did not start), 2 usage error (bad
options, or bad input: not a bag, a truncated file, an unknown topic, an output path that
cannot be written). Errors are one sentence on stderr, ``neony_bag VERB: ...``.
"""

import argparse
import sys

from neony_ros.bag.errors import BagError
from neony_ros.bag_verbs import export, info, play, record, recover
from neony_ros.bag_verbs.common import check_bag_arg, USAGE_ERROR
from neony_ros.params import CommandLine

__all__ = ['build_parser', 'main']

#: The verbs, in the order ``neony_bag --help`` lists them.
VERBS = {'info': info, 'export': export, 'recover': recover, 'record': record, 'play': play}


def build_parser() -> argparse.ArgumentParser:
    parser = CommandLine(
        prog='neony_bag', description='Inspect, export, record and replay rosbag2 MCAP bags '
        '(the verbs of ros2 bag).')
    verbs = parser.add_subparsers(dest='verb', required=True, metavar='VERB')
    for name, verb in VERBS.items():
        sub = verbs.add_parser(name, help=verb.HELP, description=verb.DESCRIPTION)
        verb.add_arguments(sub)
        sub.set_defaults(run=verb.main)
    return parser


def main(argv=None) -> int:
    """Console script ``neony_bag``; returns the exit code (2: bad input, one sentence)."""
    args = build_parser().parse_args(argv)
    try:
        check_bag_arg(args)
        return args.run(args)
    except BagError as exc:
        print(f'neony_bag {args.verb}: {exc}', file=sys.stderr)
        return USAGE_ERROR


if __name__ == '__main__':
    sys.exit(main())
