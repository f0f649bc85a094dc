"""The layers a user imports without ROS or physics: the model, the names, the report."""

import subprocess
import sys

import pytest

MODEL_CODE = """
import pkgutil, sys
import neony_ros.model
for info in pkgutil.iter_modules(neony_ros.model.__path__, 'neony_ros.model.'):
    __import__(info.name)
print(sorted(m for m in ('mujoco', 'rclpy') if m in sys.modules))
print(len([m for m in sys.modules if m.startswith('neony_ros.model.')]))
"""


def test_every_model_module_imports_without_mujoco_or_rclpy():
    out = subprocess.run([sys.executable, '-c', MODEL_CODE], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    loaded, count = out.stdout.split('\n')[:2]
    assert loaded == '[]'
    assert int(count) >= 7, 'the check imported fewer model modules than there are'


@pytest.mark.parametrize('module', ['neony_ros.physics.gait', 'neony_ros.names',
                                    'neony_ros.analysis.report'])
def test_posture_data_names_and_report_import_without_mujoco(module):
    code = f'import sys, {module}; print("mujoco" in sys.modules)'
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=60, check=True).stdout.strip()
    assert out == 'False'


def test_the_physics_package_still_offers_the_robot():
    from neony_ros.physics import arm_length_m, Robot
    assert arm_length_m(Robot().model) == pytest.approx(0.165)
