"""The docs' physical facts are what ``make facts`` prints (720 orders apart: too slow here).

The script runs with ``--orders 6`` (a few seconds); every other figure it prints must appear,
with the same digits, in the physics paragraph of docs/results.md or the reach ranges of
docs/nodes.md (the reaching node's section).
"""

import contextlib
import io
import os
import re

import pytest

from harness import REPO
from neony_ros.experiments import physics_facts


@pytest.fixture(scope='module')
def printed():
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert physics_facts.main(['--orders', '6']) == 0
    return out.getvalue()


def docs() -> str:
    """Return docs/results.md and docs/nodes.md, whitespace collapsed."""
    text = ''
    for page in ('results.md', 'nodes.md'):
        with open(os.path.join(REPO, 'docs', page)) as f:
            text += ' '.join(f.read().split()) + ' '
    return text


def test_the_designed_gait_walks_and_the_docs_say_what_the_script_prints(printed):
    line = re.search(r'designed gait, 10 cycles: ([\d.]+) m, no fall, torso tilt at most '
                     r'([\d.]+) deg, leg torque at most ([\d.]+) N m', printed)
    assert line, printed
    distance, tilt, torque = line.groups()
    text = docs()
    assert f'walks {distance} m in 10 cycles without falling' in text
    assert f'torso tilt at most {tilt} deg and leg torque at most {torque} N m' in text
    mass = re.search(r'robot mass: ([\d.]+) kg', printed).group(1)
    assert f'robot {mass} kg' in text


def test_the_reversed_cycle_and_the_young_robot_figures_are_the_docs(printed):
    text = docs()
    reversed_m = re.search(r'reversed cycle, 10 cycles: (-[\d.]+) m, no fall', printed)
    assert reversed_m and f'walks backwards ({reversed_m.group(1)} m)' in text, printed
    young = re.search(r'young robot \(tie on\), 10 cycles: ([\d.]+) mm, no fall', printed)
    assert young and f'moves {young.group(1)} mm in 10 cycles' in text, printed


def test_the_falling_transitions_and_reach_ranges_are_the_docs(printed):
    text = docs()
    falls = re.search(r'single transitions from settled postures: (\d+) of 30 fall', printed)
    assert falls and f'{falls.group(1)} of the 30 single transitions' in text, printed
    ranges = dict(re.findall(r'reach, (.+?): touches at ([\d.]+-[\d.]+ m), no fall', printed))
    assert f"arms only {ranges['arms only']}" in text, ranges
    assert f"10 deg lean {ranges['default lean 10 deg']}" in text, ranges
    assert f"20 deg lean {ranges['20 deg lean']}" in text, ranges
    assert f"young robot's arms {ranges['young robot, arms only']}" in text, ranges
