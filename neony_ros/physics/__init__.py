"""The MuJoCo infant humanoid, its gait postures and rendering; no rclpy (the sim node wraps it).

MuJoCo is loaded only by what needs it: ``neony_ros.physics.gait`` (posture data, used by the
model) imports without it; ``Robot`` and the names below load :mod:`neony_ros.physics.robot`
when first used.
"""

import importlib

_FROM_ROBOT = ('ARM_JOINT_NAMES', 'DEFAULT_MODEL_PATH', 'LEG_JOINT_NAMES', 'MotionResult',
               'Robot', 'arm_length_m')

__all__ = list(_FROM_ROBOT)


def __getattr__(name):
    if name in _FROM_ROBOT:
        return getattr(importlib.import_module('neony_ros.physics.robot'), name)
    raise AttributeError(f"module 'neony_ros.physics' has no attribute {name!r}")
