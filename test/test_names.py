"""neony_ros.names holds the graph's names as plain data: importable without rclpy."""

import subprocess
import sys

import pytest

from neony_ros import names


@pytest.mark.parametrize('module', ['neony_ros.names', 'neony_ros.analysis.report'])
def test_module_imports_without_rclpy(module):
    """A fresh interpreter that imports the module has no rclpy in sys.modules."""
    code = f'import sys, {module}; print("rclpy" in sys.modules)'
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == 'False'


def test_interfaces_take_their_names_from_names():
    """Every Topic and Service of interfaces has the name names.py gives it."""
    from neony_ros.ros import topics as ifc
    for key in dir(ifc):
        value = getattr(ifc, key)
        if isinstance(value, (ifc.Topic, ifc.Service)):
            assert getattr(names, key) == value.name, key


def test_the_groups_are_the_modelled_ones():
    from neony_ros.model.protocol import GROUPS
    assert tuple(GROUPS) == names.GROUP_NAMES


def test_every_motion_result_topic_name_has_its_topic_and_each_commander_its_own():
    from neony_ros.ros import topics as ifc
    assert set(ifc.MOTION_RESULTS) == {names.MOTION_RESULT, *names.MOTION_RESULT_OF.values()}
    assert names.motion_result_topic('/walking/ab12cd34/3') == names.WALKING_MOTION_RESULT
    assert names.motion_result_topic('/reaching/ab12cd34/1') == names.REACHING_MOTION_RESULT
    for other in ('', 'test/1', '/walkingfast/x/1', '/my_arm/ab/2'):
        assert names.motion_result_topic(other) == names.MOTION_RESULT
