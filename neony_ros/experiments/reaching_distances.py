"""Reaching at the infant study's distances, scaled to the robot, through the real nodes.

The infant study (paper Sec. II) showed a ball at 30, 37, 47, 60 and 70 cm. Scaling: by arm
length, robot distance = infant distance x (robot arm / infant arm) (the robot's
shoulder-to-hand-tip length, 0.165 m, read from the MJCF by
:func:`neony_ros.physics.robot.arm_length_m`; the infant's arm ``--infant-arm-m``, by default
the infant protocol's ``infant_arm_m``, 0.35 m), measured for the robot as ``/object/distance``
does (horizontal, from the torso centre). With a typical 12-month-old's 0.32 m arm
(``--infant-arm-m 0.32``) 30, 37, 47, 60, 70 cm become 0.155, 0.191, 0.242, 0.309, 0.361 m.

A sim node and a reaching node on one in-process executor; ``--presentations`` times per
distance, in a seeded shuffled order: ``/sim/reset`` (reset noise ``--reset-noise-deg``), place
the ball at the scaled distance with a seeded jitter (+-``--jitter`` m ahead, +-``--jitter`` m
sideways), call ``/reaching/reach``. Prints the success table::

    python -m neony_ros.experiments.reaching_distances
"""

import argparse
import sys
import time

import numpy as np

from neony_ros import names
from neony_ros.experiments.graph import Graph, overrides
from neony_ros.model.protocol import ExperimenterConfig, infant_scale
from neony_ros.params import build
from neony_ros.ros.env import apply_ros_defaults

INFANT_CM = (30, 37, 47, 60, 70)


def main(argv=None) -> int:
    """Run the presentations and print the table."""
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--presentations', type=int, default=20)
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--jitter', type=float, default=0.005, help='+- placement jitter (m)')
    p.add_argument('--reset-noise-deg', type=float, default=0.3)
    p.add_argument('--lean-deg', type=float, default=None, help='override reaching lean_deg')
    p.add_argument('--infant-arm-m', type=float, default=ExperimenterConfig().infant_arm_m,
                   help="the infant's shoulder-to-fingertip length (m); default: the infant "
                        "protocol's infant_arm_m")
    a = p.parse_args(argv)
    try:  # the protocol's own range for its infant_arm_m
        build(ExperimenterConfig, {'infant_arm_m': a.infant_arm_m})
    except ValueError as e:
        p.error(f'--infant-arm-m: {e}')
    apply_ros_defaults(own_domain=True)
    from neony_ros.nodes.reaching import ReachingNode
    from neony_ros.nodes.sim import SimNode
    t0 = time.monotonic()
    from neony_ros.physics.robot import Robot
    robot_arm_m = Robot().arm_length_m()
    scale = infant_scale(robot_arm_m, a.infant_arm_m)
    graph = Graph()
    rng = np.random.default_rng(a.seed)
    touched = {cm: [] for cm in INFANT_CM}
    try:
        ctx = graph.context
        sim = graph.add(SimNode(context=ctx, parameter_overrides=overrides(
            {'seed': a.seed, 'reset_noise_deg': a.reset_noise_deg})))
        reach = {} if a.lean_deg is None else {'lean_deg': a.lean_deg}
        graph.add(ReachingNode(context=ctx, parameter_overrides=overrides(reach)))
        order = [cm for cm in INFANT_CM for _ in range(a.presentations)]
        rng.shuffle(order)
        for cm in order:
            graph.trigger(names.SIM_RESET)
            torso = sim.robot.torso_position()
            dx = cm / 100.0 * scale + rng.uniform(-a.jitter, a.jitter)
            dy = rng.uniform(-a.jitter, a.jitter)
            graph.place_object(torso[0] + dx, torso[1] + dy, 0.375, float(np.hypot(dx, dy)))
            response = graph.trigger(names.REACH)
            if 'aborted' in response.message:
                raise RuntimeError(response.message)
            touched[cm].append(bool(response.success))
            if sim.robot.fallen():
                print(f'fell reaching at {cm} cm', flush=True)
    finally:
        graph.close()
    print(f'scale {scale:.3f} (robot arm {robot_arm_m:.3f} m / infant arm {a.infant_arm_m:g} m), '
          f'jitter +-{a.jitter} m, reset noise {a.reset_noise_deg} deg')
    print('infant distance (cm) | robot distance (m) | touched | success rate')
    for cm in INFANT_CM:
        hits = touched[cm]
        print(f'{cm:>20} | {cm / 100 * scale:>18.3f} | {sum(hits):>3}/{len(hits):<3} | '
              f'{np.mean(hits):.2f}')
    print(f'wall time {time.monotonic() - t0:.0f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
