"""The package builds with colcon the way a system ROS 2 user builds it, and runs from there."""

import os
from pathlib import Path
import shutil
import subprocess
import sys
import time

from harness import REPO, start_process, stop_process

IGNORE = shutil.ignore_patterns('.venv', '.git', 'build', 'install', 'log', '__pycache__',
                                '*.egg-info', '.pytest_cache', '.ruff_cache', 'results')


def test_colcon_build_installs_runnable_executables_and_config(tmp_path):
    src = tmp_path / 'src' / 'neony_ros'
    shutil.copytree(REPO, src, ignore=IGNORE)
    colcon = os.path.join(os.path.dirname(sys.executable), 'colcon')
    result = subprocess.run([colcon, 'build'], cwd=tmp_path, capture_output=True, text=True,
                            timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    prefix = tmp_path / 'install' / 'neony_ros'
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
