"""Physics layer of neony_ros: the MuJoCo infant humanoid, its gait postures and rendering.

Nothing here imports rclpy; the sim node wraps :class:`Robot`.
"""

from neony_ros.physics.robot import (
    ARM_JOINT_NAMES,
    DEFAULT_MODEL_PATH,
    LEG_JOINT_NAMES,
    MotionResult,
    Robot,
)

__all__ = [
    'ARM_JOINT_NAMES',
    'DEFAULT_MODEL_PATH',
    'LEG_JOINT_NAMES',
    'MotionResult',
    'Robot',
]
