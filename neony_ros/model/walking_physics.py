"""The walking module's transitions run on a :class:`~neony_ros.physics.robot.Robot` directly.

The walking node sends a transition to the sim node as a trajectory message and reads its
outcome (fell, the torso's end position and heading, the ball) from ``/neony/motion_result``;
code that drives the physics in-process (the Gymnasium env ``neony_ros.gym``) needs the same
two facts without ROS: what one transition commands, and the torso's heading as the sim node
reports it. They are here, next to the walking module, so both sides build them the same way.
No rclpy and no gymnasium here.
"""

from __future__ import annotations

import math

import numpy as np

from neony_ros.joints import LEG_JOINT_NAMES
from neony_ros.model.walking import WalkingConfig


def transition_trajectory(config: WalkingConfig, posture: int):
    """Return ``(joint_names, times_s, positions)`` of one move to posture ``posture``.

    As the walking node commands it: the 8 leg joints move to the posture in
    ``transition_s`` and, when ``hold_s`` > 0, hold it until ``transition_s + hold_s``.
    """
    target = config.postures_rad()[posture]
    times = [config.transition_s]
    if config.hold_s > 0:
        times.append(config.transition_s + config.hold_s)
    return LEG_JOINT_NAMES, np.asarray(times, dtype=float), np.vstack([target] * len(times))


def yaw_rad(quaternion_wxyz) -> float:
    """Heading (rotation about world z, rad) of a (w, x, y, z) quaternion, as the sim reports it.

    The sim node's ``end_yaw_rad`` of a motion result is this of the torso's orientation.
    """
    qw, qx, qy, qz = (float(v) for v in quaternion_wxyz)
    return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
