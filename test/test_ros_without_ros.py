"""ROS without a system ROS: beside every ``ros2`` command the docs give, what works from the venv.

The venv has rclpy and the package's executables but no ``ros2`` command line: every
``ros2 run neony_ros ...`` and ``ros2 topic echo /...`` in the README and docs/ has a venv
form within a few lines, and docs/launch.md's rclpy one-line subscriber does echo a topic.
"""

from pathlib import Path
import re
import shlex
import sys
import time

from std_msgs.msg import Float64

from harness import Graph, REPO, start_process, stop_process
from neony_ros.ros import topics as ifc

#: A ``ros2`` command the docs tell a user to run (not a mention of the tool in prose).
ROS2_COMMAND = re.compile(r'ros2 run neony_ros [a-z_]+_node|ros2 run neony_ros neony_\w+|'
                          r'ros2 topic echo /\w')
#: What works from the venv: an executable in .venv/bin, neony_bag, or the rclpy subscriber.
VENV_FORM = re.compile(r'\.venv/bin/|neony_bag |rclpy subscriber|from `\.venv/bin`|'
                       r'neony_render --out')
NEAR = 6  # lines before or after


def _pages() -> list:
    return [Path(REPO) / 'README.md', *sorted((Path(REPO) / 'docs').glob('*.md'))]


def test_every_ros2_command_in_the_docs_has_the_venv_form_beside_it():
    missing = []
    for page in _pages():
        lines = page.read_text().splitlines()
        for i, line in enumerate(lines):
            if ROS2_COMMAND.search(line):
                near = '\n'.join(lines[max(0, i - NEAR):i + NEAR + 1])
                if not VENV_FORM.search(near):
                    missing.append(f'{page.name}:{i + 1}: {line.strip()}')
    assert not missing, missing


def _echo_line() -> list:
    text = (Path(REPO) / 'docs' / 'launch.md').read_text()
    marker = '<!-- echo: checked by test/test_ros_without_ros.py -->'
    block = re.search(re.escape(marker) + r'\n```bash\n(.*?)\n```', text, re.DOTALL)
    assert block, 'docs/launch.md has no echo line'
    argv = shlex.split(block.group(1))
    assert argv[0] == '.venv/bin/python'
    return [sys.executable, *argv[1:]]  # this suite's venv


def test_the_docs_rclpy_subscriber_echoes_a_topic_from_the_venv():
    proc = start_process(_echo_line())
    graph = Graph()
    try:
        pub = ifc.advertise(graph.probe, ifc.FRUSTRATION)
        assert graph.spin_until(lambda: pub.get_subscription_count() > 0, 30.0), \
            'the subscriber never matched'
        pub.publish(Float64(data=0.632))
        deadline = time.monotonic() + 20.0
        line = ''
        while '0.632' not in line and time.monotonic() < deadline and proc.poll() is None:
            line = proc.stdout.readline()
        assert line.strip() == '0.632', line
    finally:
        graph.close()
        stop_process(proc)
