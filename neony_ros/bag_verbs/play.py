"""``neony_bag play``: run player_node on a bag, with viewer_node beside it for ``--view``."""

import argparse
import signal
import socket
import subprocess
import sys
import time

from neony_ros.bag_verbs.common import (
    non_negative_float,
    positive_float,
    ros_args,
    run_node,
    yaml_strings,
)

HELP = 'run player_node on a bag'
DESCRIPTION = None

#: How long ``play --view`` waits for its viewer to listen (s).
VIEWER_START_S = 20.0


def add_arguments(parser) -> None:
    parser.add_argument('bag', help='bag folder or .mcap file')
    parser.add_argument('-r', '--rate', type=positive_float, default=1.0,
                        help='speed factor (default 1)')
    parser.add_argument('-l', '--loop', action='store_true', help='start again at the end')
    parser.add_argument('--topics', nargs='+', metavar='TOPIC',
                        help='replay only these topics')
    parser.add_argument('--start-offset', type=non_negative_float, default=0.0,
                        metavar='SECONDS', help='start this many seconds into the bag')
    parser.add_argument('--clock', action='store_true',
                        help='publish /clock from the bag log times')
    parser.add_argument('--paused', action='store_true',
                        help='start paused (/player/resume, /player/step)')
    parser.add_argument('--view', action='store_true',
                        help='start viewer_node beside the player: the replay live in Foxglove '
                             'or Lichtblick (docs/viewer.md)')
    parser.add_argument('--view-port', type=int, default=8765, metavar='PORT',
                        help='--view: the viewer port on 127.0.0.1 (default 8765)')
    parser.add_argument('--ros-args', nargs=argparse.REMAINDER, default=[],
                        help='further ROS arguments for the node')


def play_ros_args(args) -> list[str]:
    """Return the player_node ROS arguments matching ``neony_bag play``'s options."""
    params = [f'bag:={args.bag}', f'rate:={float(args.rate)!r}']
    if args.loop:
        params.append('loop:=true')
    if args.topics:
        params.append(f'topics:={yaml_strings(args.topics)}')
    if args.start_offset:
        params.append(f'start_offset_s:={float(args.start_offset)!r}')
    if args.clock:
        params.append('clock:=true')
    if args.paused:
        params.append('paused:=true')
    return ros_args(params, args.ros_args)


def main(args) -> int:
    if not args.view:
        return run_node('neony_ros.nodes.player', play_ros_args(args))
    viewer = start_viewer(args)
    if isinstance(viewer, int):
        return viewer
    try:
        return run_node('neony_ros.nodes.player', play_ros_args(args))
    finally:
        stop_viewer(viewer)


def start_viewer(args):
    """Start viewer_node beside the player; return its process, or an exit code (2: port)."""
    from neony_ros.config.registry import VIEWER
    from neony_ros.launch.processes import executable_path, node_env
    argv = [executable_path(VIEWER.executable), '--ros-args', '-p', f'port:={args.view_port}']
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
        stop_viewer(proc)
        print(f'neony_bag play: the viewer did not listen on port {args.view_port} within '
              f'{VIEWER_START_S:g} s.', file=sys.stderr)
        return 1
    return 2 if proc.returncode == 2 else 1  # it said why (a port in use: one sentence)


def stop_viewer(proc) -> None:
    """Stop the viewer as Ctrl-C would; kill it if it has not ended within 10 s."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
