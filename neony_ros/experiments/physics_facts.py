"""Print the physical facts the docs state, measured on the model: ``make facts``.

``python -m neony_ros.experiments.physics_facts [--orders N]`` measures, through the public
methods of :class:`neony_ros.physics.Robot` only:

- the robot's mass;
- the designed gait (the correct posture cycle, 10 cycles from ``stand``): distance walked,
  whether it fell, the largest torso tilt and the largest leg torque at any physics step;
- the reversed cycle, and the young robot (maturity tie on) walking the correct cycle;
- every order of the 6 postures (720, 3 cycles each): how many fall, which walk forward;
- every single transition between two settled postures: which fall;
- the reach (the reaching module's own motion) at the ball's chest height, straight ahead:
  the distances it touches with the arms only, the default lean, a 20 deg lean, and for the
  young robot.

Every figure comes from the physics each run (same model, same commands: same numbers); the
720 orders take about a minute on one core (``--orders`` measures fewer, the first N in
lexicographic order, and says so).
"""

import argparse
import itertools
import math
import time

import numpy as np

from neony_ros.joints import HIP_PITCH_JOINT_NAMES, LEG_JOINT_NAMES
from neony_ros.model.reaching import reach_motion, ReachingConfig
from neony_ros.physics import gait, Robot
from neony_ros.physics.config import SimConfig

GAIT_CYCLES = 10
ORDER_CYCLES = 3
# A posture order "walks forward" when 3 cycles advance the torso more than this (m).
FORWARD_M = 0.1
REACH_DISTANCES_M = np.round(np.arange(0.05, 0.3001, 0.005), 3)


def walk(robot: Robot, order, n_cycles: int):
    """Walk ``n_cycles`` of ``order`` from ``stand``, watching every physics step.

    Return (advance in m, fell, largest torso tilt in deg, largest leg torque in N m).
    """
    robot.reset()
    legs = [robot.joint_names.index(j) for j in LEG_JOINT_NAMES]
    x0 = robot.forward_position_m()
    robot.start_motion(*gait.cycle(n_cycles, order))
    tilt = robot.torso_tilt_rad()
    torque = 0.0
    while robot.advance_steps(1):
        tilt = max(tilt, robot.torso_tilt_rad())
        torque = max(torque, float(np.max(np.abs(robot.joint_efforts()[legs]))))
    return (robot.forward_position_m() - x0, robot.motion_result.fell, math.degrees(tilt),
            torque)


def orders(robot: Robot, limit: int):
    """Walk ORDER_CYCLES of each posture order; return {order: (advance m, fell)}."""
    out = {}
    every = list(itertools.permutations(gait.CORRECT_CYCLE))[:limit]
    started = time.monotonic()
    for i, order in enumerate(every, 1):
        robot.reset()
        result = robot.execute(*gait.cycle(ORDER_CYCLES, order))
        out[order] = (result.moved_m, result.fell)
        if i % 60 == 0 or i == len(every):
            print(f'  orders: {i}/{len(every)} ({time.monotonic() - started:.0f} s)',
                  flush=True)
    return out


def falling_transitions(robot: Robot):
    """Return the (from, to) posture pairs whose single transition falls.

    From settled postures: reach ``a`` along the correct cycle, hold 0.5 s, go to ``b`` in
    0.4 s + 0.1 s, then hold 1 s (the walking study's protocol).
    """
    cycle = gait.CORRECT_CYCLE
    falls = []
    for a, b in itertools.permutations(cycle, 2):
        robot.reset()
        robot.execute(*gait.posture_sequence(cycle[:cycle.index(a) + 1]))
        robot.execute(*gait.posture_sequence([a], 0.4, 0.5))
        fell = robot.execute(*gait.posture_sequence([b])).fell
        fell = robot.execute(*gait.posture_sequence([b], 0.1, 1.0)).fell or fell
        if fell:
            falls.append((a, b))
    return falls


def reach_range(robot: Robot, config: ReachingConfig, mature: bool = True):
    """Return the distances (m, straight ahead, chest height) the reach touches, and falls."""
    height = SimConfig().object_height_m
    touched, fell = [], []
    for d in REACH_DISTANCES_M:
        robot.mature = mature
        robot.reset()
        p = robot.torso_position()
        robot.place_object(p[0] + d, p[1], height)
        targets = robot.targets()
        hips = [targets[h] for h in HIP_PITCH_JOINT_NAMES]
        result = robot.execute(*reach_motion(config, hips))
        if result.touched:
            touched.append(float(d))
        if result.fell:
            fell.append(float(d))
    robot.mature = True
    return touched, fell


def _range(distances) -> str:
    if not distances:
        return 'none'
    lo, hi = min(distances), max(distances)
    inside = [d for d in REACH_DISTANCES_M if lo <= d <= hi]
    gaps = '' if len(inside) == len(distances) else f' (with gaps: {len(distances)} of ' \
        f'{len(inside)} distances in it)'
    return f'{lo:.3f}-{hi:.3f} m{gaps}'


def main(argv=None) -> int:
    """Measure and print the facts."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--orders', type=int, default=720,
                        help='how many of the 720 posture orders to walk (default all)')
    args = parser.parse_args(argv)
    if not 1 <= args.orders <= 720:
        parser.error(f'--orders must be in [1, 720], got {args.orders}.')
    started = time.monotonic()
    robot = Robot()
    print(f'robot mass: {robot.robot_mass_kg():.2f} kg')

    moved, fell, tilt, torque = walk(robot, gait.CORRECT_CYCLE, GAIT_CYCLES)
    print(f'designed gait, {GAIT_CYCLES} cycles: {moved:.3f} m, '
          f'{"FELL" if fell else "no fall"}, torso tilt at most {tilt:.1f} deg, '
          f'leg torque at most {torque:.2f} N m')
    moved, fell, _, _ = walk(robot, tuple(reversed(gait.CORRECT_CYCLE)), GAIT_CYCLES)
    print(f'reversed cycle, {GAIT_CYCLES} cycles: {moved:+.3f} m, '
          f'{"fell" if fell else "no fall"}')
    robot.mature = False
    moved, fell, _, _ = walk(robot, gait.CORRECT_CYCLE, GAIT_CYCLES)
    robot.mature = True
    print(f'young robot (tie on), {GAIT_CYCLES} cycles: {moved * 1e3:.1f} mm, '
          f'{"fell" if fell else "no fall"}')

    results = orders(robot, args.orders)
    falls = sum(f for _, f in results.values())
    forward = sorted((o for o, (m, f) in results.items() if not f and m > FORWARD_M),
                     key=lambda o: -results[o][0])
    which = 'all 720 orders' if args.orders == 720 else \
        f'the first {args.orders} of 720 orders (--orders)'
    print(f'{which}, {ORDER_CYCLES} cycles each: {falls} fall; {len(forward)} walk forward '
          f'more than {FORWARD_M:g} m without falling:')
    for o in forward:
        print(f'  {" ".join(o)}: {results[o][0]:.3f} m')

    falling = falling_transitions(robot)
    print(f'single transitions from settled postures: {len(falling)} of 30 fall: '
          + ', '.join(f'{a}->{b}' for a, b in falling))

    for label, config, mature in (
            ('arms only', ReachingConfig(lean_deg=0.0), True),
            (f'default lean {ReachingConfig().lean_deg:g} deg', ReachingConfig(), True),
            ('20 deg lean', ReachingConfig(lean_deg=20.0), True),
            ('young robot, arms only', ReachingConfig(lean_deg=0.0), False)):
        touched, fell = reach_range(robot, config, mature)
        print(f'reach, {label}: touches at {_range(touched)}'
              + (f'; falls at {len(fell)} distances' if fell else ', no fall'))
    print(f'({time.monotonic() - started:.0f} s)')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
