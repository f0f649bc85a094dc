"""The walking module's transitions run on a :class:`~neony_ros.physics.robot.Robot` directly.

The walking node sends a transition to the sim node as a trajectory message and reads its
outcome (fell, the torso's end position and heading, the ball) from ``/neony/motion_result``;
code that drives the physics in-process (the Gymnasium env ``neony_ros.gym``) needs the same
two facts without ROS: what one transition commands, and the torso's heading as the sim node
reports it. They are here, next to the walking module, so both sides build them the same way.

The walking curve's episode start is here too (``walking_curve`` through the nodes, the env
``neony/Walk-v0`` in-process): the reset noise and ball jitter it uses, and how it draws the
ball's place (:func:`ball_offset` from a generator seeded ``PLACEMENT_SEED_BASE + seed``).
No rclpy and no gymnasium here.
"""

from __future__ import annotations

import math

import numpy as np

from neony_ros.joints import LEG_JOINT_NAMES
from neony_ros.model.walking import WalkingConfig

#: The walking curve's reset noise (deg, the sim node's ``reset_noise_deg``; its own default
#: is 0) and ball jitter (+- m around the sim node's ``object_distance_m``).
CURVE_RESET_NOISE_DEG = 0.2
CURVE_JITTER_M = 0.01
#: The walking curve's ball placements of seed ``s`` come from numpy ``default_rng`` seeded
#: ``PLACEMENT_SEED_BASE + s``, a stream of their own (the sim node's reset noise has its own).
PLACEMENT_SEED_BASE = 1000


def transition_trajectory(config: WalkingConfig, posture: int, target_rad=None):
    """Return ``(joint_names, times_s, positions)`` of one move to posture ``posture``.

    As the walking node commands it: the 8 leg joints move to the posture in
    ``transition_s`` and, when ``hold_s`` > 0, hold it until ``transition_s + hold_s``.
    ``target_rad`` (8 angles) is the posture as executed (``Execution.executed``); without
    it, the posture itself.
    """
    target = config.postures_rad()[posture] if target_rad is None else \
        np.asarray(target_rad, dtype=float)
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


def ball_offset(rng: np.random.Generator, distance_m: float, jitter_m: float,
                sideways: bool = False) -> tuple:
    """Draw the ball's offset ``(dx, dy)`` from the torso for one episode (metres).

    ``dx`` = ``distance_m`` + uniform(-``jitter_m``, ``jitter_m``) and, when ``sideways``,
    ``dy`` = uniform(-``jitter_m``, ``jitter_m``), else 0: one draw (two) per episode, also
    when ``jitter_m`` is 0, as ``walking_curve`` places the ball after every ``/sim/reset``.
    """
    dx = distance_m + rng.uniform(-jitter_m, jitter_m)
    dy = rng.uniform(-jitter_m, jitter_m) if sideways else 0.0
    return dx, dy
