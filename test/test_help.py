"""``--help`` on every node executable and ``neony_container``; the counts line on a terminal.

``<exe> --help`` prints what the executable is, its usage and every parameter (from the specs,
as docs/nodes.md's tables), exits 0 and starts nothing: rclpy is never initialised (rcl would
write its log file into ``ROS_LOG_DIR``), no file appears in the current folder. The counts
line a node prints when it stops (``published per topic: {...}``) goes into logs only: not on
a terminal (a pty here), still into a file (the launcher's logs).
"""

import os
import pty
import select
import signal
import subprocess
import time

import pytest

from neony_ros.config.docs import default_text, wants_help
from neony_ros.config.registry import HOSTABLE, node_parameters, NODES
from neony_ros.launch.processes import CONTAINER, executable_path
from neony_ros.ros.counting import parse_published, PUBLISHED_PREFIX

#: Every executable that answers --help: the registry's nodes and the container.
EXECUTABLES = tuple(n.executable for n in NODES) + (CONTAINER,)
#: A help must come within this (wall s); a node that starts would not exit by itself at all.
HELP_S = 20.0


def _params_of(exe: str) -> dict:
    """``{node: {param: (default, Spec)}}`` whose parameters the help of ``exe`` names."""
    table = node_parameters(graph_only=False)
    if exe == CONTAINER:
        return {node: table[node] for node in (n.name for n in NODES if n.executable in HOSTABLE)}
    return {node: table[node] for node in (n.name for n in NODES if n.executable == exe)}


def _run_help(tmp_path, *argv):
    """Run ``argv`` in an empty folder with a ROS log folder of its own; (code, out, s)."""
    cwd, logs = tmp_path / 'cwd', tmp_path / 'ros_logs'
    cwd.mkdir()
    env = dict(os.environ, ROS_LOG_DIR=str(logs), ROS_HOME=str(tmp_path / 'ros_home'))
    t0 = time.monotonic()
    done = subprocess.run(argv, cwd=cwd, env=env, stdin=subprocess.DEVNULL,
                          capture_output=True, text=True, timeout=HELP_S + 30)
    took = time.monotonic() - t0
    assert list(cwd.iterdir()) == [], 'the help wrote into the current folder'
    # rclpy.init() writes rcl's log file there at once: none = rclpy never started
    assert not logs.exists() or list(logs.iterdir()) == [], 'rclpy was initialised'
    assert not (tmp_path / 'ros_home').exists()
    return done.returncode, done.stdout + done.stderr, took


@pytest.mark.parametrize('flag', ['--help', '-h'])
@pytest.mark.parametrize('exe', EXECUTABLES)
def test_help_prints_every_parameter_exits_0_and_starts_nothing(tmp_path, exe, flag):
    code, out, took = _run_help(tmp_path, executable_path(exe), flag)
    assert code == 0, out
    assert took < HELP_S, (took, out)
    assert 'usage:' in out, out
    for node, table in _params_of(exe).items():
        assert f"ROS parameters of node '{node}'" in out, out
        for name, (default, _spec) in table.items():
            assert f'\n  {name} = ' in out, (node, name, out)
    if exe == CONTAINER:
        for hostable in HOSTABLE:
            assert f'  {hostable} ' in out, out
    else:
        assert f'ros2 run neony_ros {exe} [--ros-args' in out, out
    assert PUBLISHED_PREFIX not in out


def test_a_node_s_help_says_what_it_is_and_gives_defaults_and_ranges(tmp_path):
    code, out, _ = _run_help(tmp_path, executable_path('affect_node'), '--help')
    assert code == 0, out
    lines = out.splitlines()
    assert lines[0] == 'affect_node: frustration, elation, sense of control.'  # the registry
    assert lines[1].startswith('affect_node (node name affect): frustration')  # the docstring
    default, _ = node_parameters()['affect']['leak_rate']
    assert f'  leak_rate = {default_text(default)}  (a value in [0, 100])' in lines


def test_the_experimenter_s_help_runs_no_protocol_and_shows_no_elation_as_its_default(tmp_path):
    code, out, took = _run_help(tmp_path, executable_path('experimenter_node'), '--help')
    assert code == 0 and took < HELP_S, out
    assert "  condition = 'no_elation'  (one of 'no_elation'," in out, out


def test_the_container_s_help_for_named_nodes_gives_only_theirs(tmp_path):
    code, out, _ = _run_help(tmp_path, executable_path(CONTAINER), 'affect_node', '-h')
    assert code == 0, out
    assert "ROS parameters of node 'affect'" in out
    assert "ROS parameters of node 'sim'" not in out


def test_the_container_s_help_for_a_node_it_cannot_host_is_one_sentence_and_2(tmp_path):
    code, out, _ = _run_help(tmp_path, executable_path(CONTAINER), 'player_node', '--help')
    assert code == 2, out
    assert out.strip().startswith('neony_container: player_node cannot be hosted; allowed: ')


def test_a_help_after_ros_args_is_ros_s_argument_one_sentence_and_2(tmp_path):
    cwd = tmp_path / 'cwd'
    cwd.mkdir()
    done = subprocess.run([executable_path('affect_node'), '--ros-args', '--help'], cwd=cwd,
                          stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2, done
    assert done.stderr.strip().endswith(
        "error: could not start ROS: unknown ROS argument(s) ['--help'] after --ros-args; a "
        "node's own arguments (--help) go before --ros-args."), done.stderr
    assert 'usage:' not in done.stdout and list(cwd.iterdir()) == []


@pytest.mark.parametrize('argv, asks', [
    (['--help'], True),
    (['-h'], True),
    (['sim_node', '--help', '--ros-args', '-p', 'a:=1'], True),
    (['--ros-args', '--help'], False),           # ROS's arguments, not ours
    (['--ros-args', '-p', 'x:=1', '--', '-h'], False),
    ([], False),
    (['--ros-args', '--params-file', 'f.yaml'], False),
])
def test_only_a_help_flag_before_ros_args_asks_for_help(argv, asks):
    assert wants_help(argv) is asks


def _read_until(fd: int, word: bytes, timeout_s: float) -> bytes:
    """Read from ``fd`` until ``word`` arrives, the other end closes or ``timeout_s`` passes."""
    out, deadline = b'', time.monotonic() + timeout_s
    while word not in out and time.monotonic() < deadline:
        ready, _, _ = select.select([fd], [], [], 0.2)
        if ready:
            try:
                chunk = os.read(fd, 4096)
            except OSError:  # EIO: the pty's other end is closed
                break
            if not chunk:
                break
            out += chunk
    return out


def test_ctrl_c_on_a_terminal_prints_no_counts_line_and_into_a_file_it_still_does(tmp_path):
    main, tty = pty.openpty()
    proc = subprocess.Popen([executable_path('affect_node')], stdout=tty, stderr=tty,
                            stdin=subprocess.DEVNULL, cwd=tmp_path)
    os.close(tty)
    try:
        out = _read_until(main, b'ready', 30.0)
        assert b'ready' in out, out
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=20)
        out += _read_until(main, b'\0never', 2.0)  # the rest, up to the pty's close
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        os.close(main)
    assert proc.returncode == 0, out
    assert PUBLISHED_PREFIX.encode() not in out, out

    log = tmp_path / 'affect.log'
    with open(log, 'w') as stdout:
        proc = subprocess.Popen([executable_path('affect_node')], stdout=stdout,
                                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                cwd=tmp_path)
    try:
        deadline = time.monotonic() + 30.0
        while 'ready' not in log.read_text() and time.monotonic() < deadline:
            time.sleep(0.1)
        assert 'ready' in log.read_text(), log.read_text()
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    text = log.read_text()
    assert proc.returncode == 0, text
    assert parse_published(text)['/affect/state'] >= 1, text
