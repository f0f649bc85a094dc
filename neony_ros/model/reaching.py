"""The reaching module (the paper's Fig. 5): a predefined, not learned, two-arm reach.

Both arms go forward and in (shoulder pitch, shoulder adduction, elbow) while the hips flex by
``lean_deg`` to bring the trunk forward, hold, then the arms and hips return to where they
were. Success is a hand touching the ball during the reach (the sim's ``/neony/touch``).
Measured on the model (ball at chest height, straight ahead, horizontal distance from the
torso centre): arms only touch 0.10-0.18 m, with a 10 deg lean 0.13-0.22 m, with 20 deg
0.17-0.23 m. The default 10 deg lean covers the walking module's goal distance (0.20 m) and
the scaled infant-study close distances (docs/walking_reaching.md).
"""

from dataclasses import dataclass
import math

import numpy as np

from neony_ros.joints import ARM_JOINT_NAMES, HIP_PITCH_JOINT_NAMES
from neony_ros.params import param

ARM_JOINTS = ARM_JOINT_NAMES
HIP_JOINTS = HIP_PITCH_JOINT_NAMES


@dataclass(frozen=True)
class ReachingConfig:
    """Parameters of the reaching module; ``config/neony.yaml`` mirrors these defaults."""

    arm_reach_deg: tuple = param(
        [90.0, 22.0, 0.0], 'Arm posture of the reach, the same for both arms (deg: shoulder '
        'pitch, shoulder roll (+ adduction), elbow); about 22 deg adduction brings the hands '
        'onto the midline.', low=-90.0, high=170.0, length=3)
    arm_rest_deg: tuple = param(
        [0.0, -8.0, 10.0], 'Arm posture the arms return to after the reach (deg: shoulder '
        'pitch, shoulder roll, elbow; the stand pose).', low=-90.0, high=170.0, length=3)
    lean_deg: float = param(10.0, 'Extra hip flexion (deg) that leans the trunk forward during '
                            'the reach (0 = arms only).', low=0.0, high=30.0)
    reach_s: float = param(0.8, 'Sim time (s) of the move into the reach.', low=0.005,
                           high=60.0)
    hold_s: float = param(0.4, 'Sim time (s) the reach is held.', low=0.0, high=60.0)
    return_s: float = param(0.6, 'Sim time (s) of the move back to the rest posture.',
                            low=0.005, high=60.0)
    motion_timeout_s: float = param(
        5.0, 'Wall-clock limit (s) for the sim to finish one motion; past it the reach fails.',
        low=0.001, high=3600.0)


def reach_motion(config: ReachingConfig, hip_targets_rad):
    """Return (joint names, times, positions) of the reach from the given hip targets."""
    arm = np.radians(np.asarray(config.arm_reach_deg * 2, dtype=float))
    names, point = ARM_JOINTS, arm
    if config.lean_deg > 0.0:
        names = ARM_JOINTS + HIP_JOINTS
        hips = np.asarray(hip_targets_rad, dtype=float) + math.radians(config.lean_deg)
        point = np.concatenate([arm, hips])
    times = [config.reach_s] if config.hold_s == 0 else [config.reach_s,
                                                          config.reach_s + config.hold_s]
    return names, np.asarray(times), np.vstack([point] * len(times))


def return_motion(config: ReachingConfig, hip_targets_rad):
    """Return (joint names, times, positions) back to the rest arms and the original hips."""
    rest = np.radians(np.asarray(config.arm_rest_deg * 2, dtype=float))
    names, point = ARM_JOINTS, rest
    if config.lean_deg > 0.0:
        names = ARM_JOINTS + HIP_JOINTS
        point = np.concatenate([rest, np.asarray(hip_targets_rad, dtype=float)])
    return names, np.asarray([config.return_s]), point.reshape(1, -1)
