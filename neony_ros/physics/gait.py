"""The six reference leg postures of the walking module and helpers to sequence them.

The paper's walking module chooses among 6 predefined postures of 8 leg angles
(4 per leg). These numbers come from the project's feasibility study and were re-checked on
``models/neony.xml`` (docs/physics.md gives the measurements).
They are data, not code: the walking module's defaults (``model/walking.py``) and the reaching
module's arm postures (``model/reaching.py``) are read from here.
"""

from __future__ import annotations

from collections.abc import Sequence
import math

import numpy as np

# The joint orders are neony_ros.joints' (one fact, one place): postures list the 8 angles in
# LEG_JOINT_NAMES order. The reach motion itself is built in neony_ros.model.reaching.
from neony_ros.joints import LEG_JOINT_NAMES

#: The six postures in degrees (+ flexion, + toe up, + leans left), in LEG_JOINT_NAMES order.
#: P1 shift onto left, P2 lift right, P3 place right ahead, P4 shift onto right,
#: P5 lift left, P6 place left ahead.  The correct cycle is P1..P6 starting settled in P6.
POSTURES_DEG: dict[str, tuple[float, ...]] = {
    'P1': (26.5, 61.8, 35.3, 3.7, 8.7, 48.9, 40.2, 3.7),
    'P2': (29.5, 63.6, 34.1, 9.0, 37.5, 80.2, 42.7, 8.9),
    'P3': (30.2, 63.3, 33.1, 8.5, 34.3, 48.4, 14.1, 8.5),
    'P4': (8.7, 48.9, 40.2, -3.7, 26.5, 61.8, 35.3, -3.7),
    'P5': (37.5, 80.2, 42.7, -8.9, 29.5, 63.6, 34.1, -9.0),
    'P6': (34.3, 48.4, 14.1, -8.5, 30.2, 63.3, 33.1, -8.5),
}

#: The walking order; the robot starts settled in the last posture (P6, the ``stand`` keyframe).
CORRECT_CYCLE: tuple[str, ...] = ('P1', 'P2', 'P3', 'P4', 'P5', 'P6')

#: Ordered posture pairs (from, to) whose single transition makes the robot fall, measured on
#: models/neony.xml from settled postures (reached along the correct cycle, held 0.5 s; the
#: transition is 0.4 s + 0.1 s hold, then 1 s hold). The other 18 of the 30 pairs are safe.
#: test_physics.py recomputes this list from the physics.
FALLING_TRANSITIONS: tuple[tuple[str, str], ...] = (
    ('P1', 'P3'),
    ('P1', 'P5'),
    ('P2', 'P6'),
    ('P3', 'P1'),
    ('P3', 'P5'),
    ('P3', 'P6'),
    ('P4', 'P2'),
    ('P4', 'P6'),
    ('P5', 'P3'),
    ('P6', 'P2'),
    ('P6', 'P3'),
    ('P6', 'P4'),
)

#: Timing used by the study: move for 0.4 s, then hold for 0.1 s.
TRANSITION_S: float = 0.4
HOLD_S: float = 0.1


def posture_rad(name: str) -> np.ndarray:
    """Return one posture in radians, so callers never mix degrees into joint targets."""
    if name not in POSTURES_DEG:
        raise ValueError(f'Unknown posture {name!r}; expected one of {sorted(POSTURES_DEG)}.')
    return np.radians(np.asarray(POSTURES_DEG[name], dtype=float))


def posture_targets(name: str) -> dict[str, float]:
    """Return one posture as a joint-name -> radians dict, the form Robot.set_targets takes."""
    return {joint: float(v) for joint, v in zip(LEG_JOINT_NAMES, posture_rad(name), strict=True)}


def posture_sequence(
    order: Sequence[str],
    transition_s: float = TRANSITION_S,
    hold_s: float = HOLD_S,
) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
    """Build one trajectory that visits ``order`` with a move and a hold per posture.

    Each posture contributes a point at the end of its transition and, when
    ``hold_s`` > 0, a second identical point after the hold, so linear
    interpolation moves for ``transition_s`` and then holds still.

    Returns ``(joint_names, times_s, positions_rad)`` ready for ``Robot.execute``.
    """
    if len(order) == 0:
        raise ValueError('A posture sequence needs at least one posture.')
    if not (transition_s > 0 and math.isfinite(transition_s)):
        raise ValueError('The transition time must be a positive finite number of seconds.')
    if not (hold_s >= 0 and math.isfinite(hold_s)):
        raise ValueError('The hold time must be a non-negative finite number of seconds.')
    times: list[float] = []
    points: list[np.ndarray] = []
    t = 0.0
    for name in order:
        target = posture_rad(name)
        t += transition_s
        times.append(t)
        points.append(target)
        if hold_s > 0:
            t += hold_s
            times.append(t)
            points.append(target)
    return LEG_JOINT_NAMES, np.asarray(times), np.vstack(points)


def cycle(
    n_cycles: int = 1,
    order: Sequence[str] = CORRECT_CYCLE,
    transition_s: float = TRANSITION_S,
    hold_s: float = HOLD_S,
) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
    """Build ``n_cycles`` repetitions of a posture order as one trajectory (a gait demo)."""
    if n_cycles < 1:
        raise ValueError('The number of cycles must be at least 1.')
    return posture_sequence(list(order) * n_cycles, transition_s, hold_s)


#: Arm posture of the predefined reach, degrees, per arm (shoulder pitch, shoulder roll, elbow).
#: Shoulder adduction of about 22 deg brings both hands onto the midline (docs/physics.md):
#: with pitch and elbow alone the hand path misses a ball on the midline.
REACH_ARM_DEG: tuple[float, float, float] = (90.0, 22.0, 0.0)

#: Arm rest posture (the ``stand`` keyframe), degrees, per arm.
REST_ARM_DEG: tuple[float, float, float] = (0.0, -8.0, 10.0)

#: Extra hip flexion (deg) that leans the trunk forward to reach further (mature robot only;
#: the maturity tie keeps a young robot's trunk upright).
REACH_LEAN_DEG: float = 20.0

#: Measured on models/neony.xml, ball (3.5 cm radius) at 0.375 m, placed straight ahead:
#: horizontal torso-centre-to-ball distances that the reach touches (docs/physics.md).
REACH_RANGE_M: tuple[float, float] = (0.10, 0.18)
REACH_RANGE_LEAN_M: tuple[float, float] = (0.17, 0.235)
