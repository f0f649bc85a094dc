"""The walking module's learning curve, through the real sim and walking nodes.

For each seed: a sim node and a walking node (fresh Q-table) on one in-process executor;
``--episodes`` times: ``/sim/reset``, place the ball ``--distance`` m ahead of the torso (with
a seeded jitter of +-``--jitter`` m), call ``/walking/walk`` and read its summary (success,
fell, steps, advance). The sim's reset noise (``--reset-noise-deg``) makes every start a little
different. Each episode's figures are read from the walking node's ``/walking/episode`` data
(labelled Float64MultiArray), never parsed from the service's message. Then the same with
``mature`` false (the young robot). Prints the figures and saves the plot (success rate, falls
and advance per episode, mean over seeds)::

    python -m neony_ros.experiments.walking_curve --out runs/walking_curve.png
"""

import argparse
from pathlib import Path
import sys
import time

import numpy as np

from neony_ros import names
from neony_ros.experiments.graph import Graph, overrides
from neony_ros.model.walking_physics import (
    ball_offset,
    CURVE_JITTER_M,
    CURVE_RESET_NOISE_DEG,
    PLACEMENT_SEED_BASE,
)
from neony_ros.physics.config import SimConfig
from neony_ros.ros.env import apply_ros_defaults


def episode_record(msg) -> dict:
    """Turn one /walking/episode message into a dict of its labelled fields."""
    fields = msg.layout.dim[0].label.split(',')
    if tuple(fields) != names.WALKING_EPISODE_FIELDS:
        raise RuntimeError(f'unexpected /walking/episode layout {fields}')
    values = dict(zip(fields, msg.data))
    return {'success': bool(values['success']), 'fell': bool(values['fell']),
            'steps': int(values['steps']), 'advance_m': float(values['advance_m'])}


def run_seed(seed: int, episodes: int, distance: float, jitter: float, noise_deg: float,
             mature: bool, walking_params: dict, sideways: bool = False, reach: bool = False,
             rng_base: int = PLACEMENT_SEED_BASE) -> list:
    """Run one seed's walking episodes through the sim and walking nodes; one dict each.

    The ball is placed ``distance`` +- ``jitter`` ahead (and +- ``jitter`` aside when
    ``sideways``). With ``reach`` the reaching node runs too and reaches after every
    successful walk; ``touched`` says whether it touched (None when it did not reach).
    """
    from neony_ros.nodes.reaching import ReachingNode
    from neony_ros.nodes.sim import SimNode
    from neony_ros.nodes.walking import WalkingNode
    from neony_ros.ros import topics as ifc
    graph = Graph()
    summaries = []
    ifc.subscribe(graph.probe, ifc.WALKING_EPISODE, summaries.append)
    try:
        ctx = graph.context
        sim = graph.add(SimNode(context=ctx, parameter_overrides=overrides(
            {'seed': seed, 'reset_noise_deg': noise_deg, 'mature': mature})))
        graph.add(WalkingNode(context=ctx, parameter_overrides=overrides(
            {'seed': seed, 'mature': mature, **walking_params})))
        if reach:
            graph.add(ReachingNode(context=ctx))
        rng = np.random.default_rng(rng_base + seed)
        out = []
        for _ in range(episodes):
            graph.trigger(ifc.SIM_RESET.name)
            torso = sim.robot.torso_position()
            dx, dy = ball_offset(rng, distance, jitter, sideways)
            graph.place_object(torso[0] + dx, torso[1] + dy, SimConfig().object_height_m,
                               float(np.hypot(dx, dy)))
            response = graph.trigger(ifc.WALK.name)
            if 'aborted' in response.message:
                raise RuntimeError(response.message)
            if not graph.spin_until(lambda: len(summaries) > len(out), 10.0):
                raise RuntimeError(f'no {ifc.WALKING_EPISODE.name} after an episode')
            record = episode_record(summaries[len(out)])
            record['touched'] = None
            if reach and record['success']:
                answer = graph.trigger(ifc.REACH.name)
                if 'aborted' in answer.message:
                    raise RuntimeError(answer.message)
                record['touched'] = bool(answer.success)
            out.append(record)
        return out
    finally:
        graph.close()


def window_rate(values, lo, hi) -> float:
    """Mean of values[lo:hi] (episodes lo+1..hi)."""
    return float(np.mean(values[lo:hi]))


def plot(results: np.ndarray, falls: np.ndarray, advance: np.ndarray, path: str,
         young: np.ndarray) -> None:
    """Save the learning curve: success, falls and advance per episode (mean over seeds)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    n = results.shape[1]
    ep = np.arange(1, n + 1)
    w = 10
    kernel = np.ones(w) / w

    def smooth(a):
        return np.array([np.convolve(row, kernel, mode='valid') for row in a])
    fig, axes = plt.subplots(3, 1, figsize=(7, 7.5), sharex=True)
    for ax, data, label in ((axes[0], results, 'success (goal, no fall)'),
                            (axes[1], falls, 'fell')):
        s = smooth(data.astype(float))
        x = ep[w - 1:]
        ax.plot(x, s.mean(axis=0), color='tab:blue', label='mature, mean of seeds')
        ax.fill_between(x, s.min(axis=0), s.max(axis=0), color='tab:blue', alpha=0.2,
                        label='min-max over seeds')
        ax.set_ylabel(f'{label}\n({w}-episode rate)')
        ax.set_ylim(-0.05, 1.05)
    axes[0].axhline(0.8, color='gray', ls=':', lw=1)
    axes[0].plot(np.arange(1, young.shape[1] + 1), young.mean(axis=0), color='tab:red',
                 label='young (mature false)')
    axes[0].legend(loc='lower right', fontsize=8)
    axes[2].plot(ep, advance.mean(axis=0), color='tab:green', lw=1)
    axes[2].fill_between(ep, advance.min(axis=0), advance.max(axis=0), color='tab:green',
                         alpha=0.2)
    axes[2].set_ylabel('advance towards\nthe ball (m)')
    axes[2].set_xlabel('episode (/walking/walk call)')
    fig.suptitle(f'walking module learning through the physics ({results.shape[0]} seeds)')
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


def main(argv=None) -> int:
    """Run the experiment, print the figures, save the plot."""
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--seeds', type=int, default=5)
    p.add_argument('--episodes', type=int, default=200)
    p.add_argument('--young-episodes', type=int, default=20)
    p.add_argument('--distance', type=float, default=SimConfig().object_distance_m,
                   help='ball distance (m)')
    p.add_argument('--jitter', type=float, default=CURVE_JITTER_M,
                   help='+- ball placement jitter (m)')
    p.add_argument('--reset-noise-deg', type=float, default=CURVE_RESET_NOISE_DEG)
    p.add_argument('--out', default='runs/walking_curve.png',
                   help='the PNG (default runs/walking_curve.png; make docs-figures: docs/)')
    a = p.parse_args(argv)
    if a.episodes < 20:
        p.error(f'--episodes must be at least 20 (the report compares the first and the last '
                f'20 episodes), got {a.episodes}.')
    if a.seeds < 1 or a.young_episodes < 1:
        p.error('--seeds and --young-episodes must be at least 1.')
    apply_ros_defaults(own_domain=True)
    t0 = time.monotonic()
    runs, young = [], []
    for seed in range(a.seeds):
        runs.append(run_seed(seed, a.episodes, a.distance, a.jitter, a.reset_noise_deg, True,
                             {}))
        r = runs[-1]
        succ, n = [e['success'] for e in r], a.episodes
        print(f'seed {seed}: success 1-20 {window_rate(succ, 0, 20):.2f}, '
              f'{n - 19}-{n} {window_rate(succ, n - 20, n):.2f}; '
              f"falls {sum(e['fell'] for e in r)} (first 20: {sum(e['fell'] for e in r[:20])}, "
              f"last 20: {sum(e['fell'] for e in r[-20:])}); mean steps last 20 "
              f"{np.mean([e['steps'] for e in r[-20:]]):.1f}; mean advance first 20 "
              f"{np.mean([e['advance_m'] for e in r[:20]]):+.3f} m, last 20 "
              f"{np.mean([e['advance_m'] for e in r[-20:]]):+.3f} m", flush=True)
        young.append(run_seed(seed, a.young_episodes, a.distance, a.jitter,
                              a.reset_noise_deg, False, {}))
    succ = np.array([[e['success'] for e in r] for r in runs])
    falls = np.array([[e['fell'] for e in r] for r in runs])
    adv = np.array([[e['advance_m'] for e in r] for r in runs])
    ysucc = np.array([[e['success'] for e in r] for r in young])
    yadv = np.array([[e['advance_m'] for e in r] for r in young])
    yfell = np.array([[e['fell'] for e in r] for r in young])
    n = a.episodes
    print(f'mean over {a.seeds} seeds: success 1-20 {succ[:, :20].mean():.2f}, '
          f'{n - 19}-{n} {succ[:, n - 20:].mean():.2f}; falls per seed '
          f'{falls.sum(axis=1).tolist()}; first episode with 10 successes in a row per seed '
          f'{[first_streak(row, 10) for row in succ]}')
    blocks = succ[:, :n - n % 20].reshape(a.seeds, -1, 20).mean(axis=2)
    print('success per block of 20 episodes, mean over seeds: '
          + ' '.join(f'{v:.2f}' for v in blocks.mean(axis=0)))
    print('first block of 20 above 1/3, per seed (1 = episodes 1-20): '
          f'{[next((k + 1 for k, v in enumerate(row) if v > 1 / 3), None) for row in blocks]}')
    print(f'mature false ({a.young_episodes} episodes x {a.seeds} seeds): success '
          f'{ysucc.mean():.2f}, falls {int(yfell.sum())}, '
          f'advance max |{np.abs(yadv).max():.4f}| m')
    plot(succ, falls, adv, a.out, ysucc)
    print(f'saved {a.out}; wall time {time.monotonic() - t0:.0f} s')
    return 0


def first_streak(row, k: int):
    """1-based episode at which the first run of k successes ends (None if never)."""
    run = 0
    for i, v in enumerate(row):
        run = run + 1 if v else 0
        if run == k:
            return i + 1
    return None


if __name__ == '__main__':
    sys.exit(main())
