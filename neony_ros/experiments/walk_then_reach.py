"""Does a successful walk end where the reach works? Walk, then reach, through the real nodes.

For each seed: a sim, a walking (fresh Q-table) and a reaching node on one in-process executor;
``--episodes`` times: ``/sim/reset``, place the ball ``--distance`` m ahead with a seeded
jitter of +-``--jitter`` m ahead and sideways, call ``/walking/walk``, and after a successful
walk call ``/reaching/reach`` (what the decision node does for ``walk``). Prints, per seed and
over all seeds, the share of successful walks after which the reach touched, and the episode
lengths (transitions) of the mature robot and of the young one (``mature`` false, the same
rules) at a close and at the far distance. Episode figures are read from the walking node's
``/walking/episode`` data::

    python -m neony_ros.experiments.walk_then_reach
"""

import argparse
import sys
import time

import numpy as np

from neony_ros.ros.env import apply_ros_defaults

CLOSE_M = 0.17


def run_seed(seed: int, episodes: int, distance: float, jitter: float, noise_deg: float,
             mature: bool, reach: bool) -> list:
    """Run one seed's episodes (ball jittered ahead and aside); reach after each success."""
    from neony_ros.experiments.walking_curve import run_seed as walking_episodes
    return walking_episodes(seed, episodes, distance, jitter, noise_deg, mature, {},
                            sideways=True, reach=reach, rng_base=2000)


def main(argv=None) -> int:
    """Run the experiment and print the figures."""
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--seeds', type=int, default=5)
    p.add_argument('--episodes', type=int, default=80)
    p.add_argument('--young-episodes', type=int, default=5)
    p.add_argument('--distance', type=float, default=0.40, help='ball distance (m)')
    p.add_argument('--jitter', type=float, default=0.01,
                   help='+- ball placement jitter ahead and sideways (m)')
    p.add_argument('--reset-noise-deg', type=float, default=0.2)
    a = p.parse_args(argv)
    if a.seeds < 1 or a.episodes < 1 or a.young_episodes < 0:
        p.error('--seeds and --episodes must be at least 1, --young-episodes at least 0.')
    apply_ros_defaults(own_domain=True)
    t0 = time.monotonic()
    touched, walks, steps = [], [], []
    for seed in range(a.seeds):
        r = run_seed(seed, a.episodes, a.distance, a.jitter, a.reset_noise_deg, True, True)
        hits = [e['touched'] for e in r if e['success']]
        touched += hits
        walks += [e['success'] for e in r]
        steps += [e['steps'] for e in r]
        print(f'seed {seed}: {sum(e["success"] for e in r)}/{len(r)} walks succeeded, the reach '
              f'after them touched {sum(hits)}/{len(hits)}; mean episode length '
              f'{np.mean([e["steps"] for e in r]):.1f} transitions (last 20: '
              f'{np.mean([e["steps"] for e in r[-20:]]):.1f})', flush=True)
    rate = np.mean(touched) if touched else float('nan')
    print(f'mature, {a.seeds} seeds x {a.episodes} episodes at {a.distance:g} m: '
          f'{int(np.sum(walks))} successful walks, the reach after them touched '
          f'{int(np.sum(touched))}/{len(touched)} = {100 * rate:.1f} %; mean episode length '
          f'{np.mean(steps):.1f} transitions', flush=True)
    if a.young_episodes:
        for distance in (CLOSE_M, a.distance):
            young = [e for seed in range(a.seeds) for e in run_seed(
                seed, a.young_episodes, distance, a.jitter, a.reset_noise_deg, False, False)]
            lengths = sorted({e['steps'] for e in young})
            print(f'young (mature false), {len(young)} episodes at {distance:g} m: '
                  f'{sum(e["success"] for e in young)} successes, {sum(e["fell"] for e in young)} '
                  f'falls, episode lengths {lengths} transitions', flush=True)
    print(f'wall time {time.monotonic() - t0:.0f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
