"""The reaching module (the paper's Fig. 5): a predefined, not learned, two-arm reach.

Both arms go forward and in (shoulder pitch, shoulder adduction, elbow) while the hips flex by
``lean_deg`` to bring the trunk forward, hold, then the arms and hips return to where they
were. Success is a hand touching the ball during the reach (the sim's motion result).
The hips are offset from the COMMANDED hip targets (the sim's ``/neony/joint_targets``) and
return to exactly those, so reaches in a row never drift. The arm postures are the physics
layer's measured ones (``neony_ros.physics.gait``). Measured on the model (ball at chest
height, horizontal distance from the torso centre, forward x lateral): arms only touch
0.10-0.18 m straight ahead; with the default 10 deg lean 0.13-0.22 m ahead and up to 0.04 m
to the side (0.06 m at 0.13-0.19 m ahead); with 20 deg 0.17-0.23 m. The walking module's goal
region lies inside the 10 deg range (docs/physics.md).
"""

from dataclasses import dataclass
import math

import numpy as np

from neony_ros.joints import ARM_JOINT_NAMES, HIP_PITCH_JOINT_NAMES
from neony_ros.params import param
from neony_ros.physics.gait import REACH_ARM_DEG, REST_ARM_DEG


@dataclass(frozen=True)
class ReachingConfig:
    """Parameters of the reaching module; ``config/neony.yaml`` mirrors these defaults."""

    arm_reach_deg: tuple = param(
        list(REACH_ARM_DEG), 'Arm posture of the reach, the same for both arms (deg: shoulder '
        'pitch, shoulder roll (+ adduction), elbow); about 22 deg adduction brings the hands '
        'onto the midline.', low=-90.0, high=170.0, length=3)
    arm_rest_deg: tuple = param(
        list(REST_ARM_DEG), 'Arm posture the arms return to after the reach (deg: shoulder '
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


def _hips(config: ReachingConfig, hip_targets_rad, offset_rad: float) -> np.ndarray:
    if hip_targets_rad is None:
        raise ValueError('Leaning needs the commanded hip targets to offset the hip pitch from.')
    return np.asarray(hip_targets_rad, dtype=float) + offset_rad


def reach_motion(config: ReachingConfig, hip_targets_rad=None):
    """Return (joint names, times, positions) of the reach from the commanded hip targets.

    ``hip_targets_rad`` (HIP_PITCH_JOINT_NAMES order) is needed only when ``lean_deg`` > 0.
    """
    arm = np.radians(np.asarray(config.arm_reach_deg * 2, dtype=float))
    names, point = ARM_JOINT_NAMES, arm
    if config.lean_deg > 0.0:
        names = ARM_JOINT_NAMES + HIP_PITCH_JOINT_NAMES
        point = np.concatenate([arm, _hips(config, hip_targets_rad,
                                           math.radians(config.lean_deg))])
    times = [config.reach_s] if config.hold_s == 0 else [config.reach_s,
                                                          config.reach_s + config.hold_s]
    return names, np.asarray(times), np.vstack([point] * len(times))


def return_motion(config: ReachingConfig, hip_targets_rad=None):
    """Return (joint names, times, positions) back to the rest arms and the original hips."""
    rest = np.radians(np.asarray(config.arm_rest_deg * 2, dtype=float))
    names, point = ARM_JOINT_NAMES, rest
    if config.lean_deg > 0.0:
        names = ARM_JOINT_NAMES + HIP_PITCH_JOINT_NAMES
        point = np.concatenate([rest, _hips(config, hip_targets_rad, 0.0)])
    return names, np.asarray([config.return_s]), point.reshape(1, -1)
