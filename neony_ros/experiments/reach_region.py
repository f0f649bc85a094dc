"""Where the reach touches: a grid of ball placements ahead of and beside the torso (physics only).

The reaching module's own motion (``model.reaching.reach_motion`` with its default lean) from
the stand pose, the ball at chest height placed ``ahead`` m in front of the torso centre and
``aside`` m to its left (the model is left-right symmetric). Prints the grid (``T`` = a hand
touched the ball) and the walking goal region (``WalkingConfig``: goal_near_m ..
goal_distance_m ahead, +-goal_lateral_m aside), checked against it::

    python -m neony_ros.experiments.reach_region
"""

import argparse
import sys

import numpy as np

from neony_ros.joints import HIP_PITCH_JOINT_NAMES
from neony_ros.model.reaching import reach_motion, ReachingConfig
from neony_ros.model.walking import WalkingConfig
from neony_ros.physics.robot import Robot

HEIGHT_M = 0.375


def touches(robot: Robot, config: ReachingConfig, ahead: float, aside: float) -> bool:
    """Reset, place the ball, reach once; return whether a hand touched it."""
    robot.reset()
    torso = robot.torso_position()
    robot.place_object(torso[0] + ahead, torso[1] + aside, HEIGHT_M)
    hips = [robot.targets()[h] for h in HIP_PITCH_JOINT_NAMES]
    return robot.execute(*reach_motion(config, hips)).touched


def main(argv=None) -> int:
    """Print the touch grid and whether the walking goal region lies inside it."""
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--step', type=float, default=0.01, help='grid spacing (m)')
    a = p.parse_args(argv)
    robot, config, goal = Robot(), ReachingConfig(), WalkingConfig()
    aside = np.arange(0.0, 0.08 + 1e-9, a.step)
    ahead = np.arange(0.10, 0.24 + 1e-9, a.step)
    print(f'reach with lean {config.lean_deg:g} deg; rows: ahead (m), columns: aside (m)')
    print('ahead ' + ' '.join(f'{y:5.2f}' for y in aside))
    inside = True
    for x in ahead:
        row = []
        for y in aside:
            hit = touches(robot, config, float(x), float(y))
            in_goal = (goal.goal_near_m - 1e-9 <= x and np.hypot(x, y) <= goal.goal_distance_m
                       + 1e-9 and y <= goal.goal_lateral_m + 1e-9)
            inside = inside and (hit or not in_goal)
            row.append(('  T  ' if hit else '  .  ') if not in_goal else
                       ('  G  ' if hit else '  X  '))
        print(f'{x:5.2f} ' + ' '.join(row), flush=True)
    print(f'G = inside the walking goal region (ahead {goal.goal_near_m:g}-'
          f'{goal.goal_distance_m:g} m, aside <= {goal.goal_lateral_m:g} m) and touched, '
          'X = inside it and missed')
    print('the goal region is inside the reach' if inside else
          'the goal region is NOT inside the reach')
    return 0 if inside else 1


if __name__ == '__main__':
    sys.exit(main())
