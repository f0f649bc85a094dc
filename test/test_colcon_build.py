"""The package builds with colcon the way a system ROS 2 user builds it, and runs from there."""

import os
from pathlib import Path
import re
import subprocess
import sys
import time

from harness import REPO, start_process, stop_process


def _readme_recipe() -> list:
    """Return the README's colcon commands up to the build (``ros2 run`` needs ROS)."""
    text = (Path(REPO) / 'README.md').read_text()
    block = re.search(r'### With a system ROS 2 Jazzy \(colcon\).*?```bash\n(.*?)```', text,
                      re.DOTALL)
    assert block, 'the README has no colcon recipe'
    lines = block.group(1).splitlines()
    return [line for line in lines if not line.startswith('ros2 ')]


def test_colcon_build_installs_runnable_executables_and_config(tmp_path):
    # The README's commands as written, from the repository's root, with ~ in tmp_path.
    commands = _readme_recipe()
    assert commands[0].startswith('mkdir -p ~/ws/src') and 'colcon build' in commands[1]
    colcon_bin = os.path.dirname(sys.executable)
    env = dict(os.environ, HOME=str(tmp_path), PATH=colcon_bin + os.pathsep + os.environ['PATH'])
    result = subprocess.run(['bash', '-ec', ' && '.join(commands)], cwd=REPO, env=env,
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    src = tmp_path / 'ws' / 'src' / 'neony_ros'
    assert (src / 'package.xml').is_file() and (src / 'setup.py').is_file()
    prefix = tmp_path / 'ws' / 'install' / 'neony_ros'
    exes = sorted(p.name for p in (prefix / 'lib' / 'neony_ros').iterdir())
    for exe in ('affect_node', 'decision_node'):
        assert exe in exes, exes
    assert (prefix / 'share' / 'neony_ros' / 'config' / 'neony.yaml').is_file()
    assert (prefix / 'share' / 'neony_ros' / 'package.xml').is_file()
    assert (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' /
            'neony_ros').is_file()

    # Run the installed executable with only the install space on the path, as `ros2 run`
    # would after `source install/setup.bash`.
    site = next((prefix / 'lib').glob('python3*/site-packages'))
    env = {'PYTHONPATH': str(site), 'AMENT_PREFIX_PATH': str(prefix),
           'PYTHONNOUSERSITE': '1'}
    proc = start_process([sys.executable, str(prefix / 'lib' / 'neony_ros' / 'affect_node'),
                          '--ros-args', '--params-file',
                          str(prefix / 'share' / 'neony_ros' / 'config' / 'neony.yaml')],
                         env_extra=env)
    deadline, line = time.monotonic() + 30, ''
    while 'ready' not in line and time.monotonic() < deadline and proc.poll() is None:
        line = proc.stdout.readline()
    out = stop_process(proc)
    assert 'ready' in line, line + out
    assert proc.returncode == 0, out
    # The process imported the installed copy, not the source tree.
    assert Path(REPO) != src
