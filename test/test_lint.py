"""The code is lint-clean under the project's ament-equivalent ruff settings."""

import os
import subprocess
import sys

from harness import REPO


def test_ruff_reports_no_problems():
    ruff = os.path.join(os.path.dirname(sys.executable), 'ruff')
    result = subprocess.run([ruff, 'check', 'neony_ros', 'test', 'setup.py', 'examples'],
                            cwd=REPO,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
