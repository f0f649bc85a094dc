"""The walking task through the Gymnasium env: the walking module's own Q-learner vs random.

For each seed, ``neony/Walk-v0`` (``gymnasium.make``, TimeLimit = the walking node's step
budget) runs ``--episodes`` episodes with each policy:

- ``q``: :class:`neony_ros.model.walking.WalkingLearner` (seed = the seed), exactly as the
  walking node drives it: choose the next posture by softmax over Q(posture, .), step, learn
  with ``next_state=None`` when the step terminated (goal, fall, passed the reach); a
  truncation (stall rule or step budget) still bootstraps.
- ``random``: uniform over the 5 postures the module may choose
  (``action_space.sample(mask=info['action_mask'])``, seeded with the seed), i.e. the
  Q-learner before it learns.

Seed ``s`` resets with ``reset(seed=s)`` before its first episode and ``reset()`` before the
others: the env then draws every start as ``walking_curve`` does through the sim and walking
nodes with the same seed (the sim node's reset noise, the walking node's extra reset after a
fall, ``walking_curve``'s ball jitter; docs/gym_env.md, Starting state), so the ``q`` row is
the walking node's own learning curve, episode for episode and bit for bit: ``--nodes`` also
runs ``walking_curve.run_seed`` for every seed and prints how many episodes agree (success,
fall, transitions and the advance, exactly). Prints the success rate (goal reached, no fall)
per block of 20 episodes, mean over seeds, and the falls::

    python -m neony_ros.experiments.gym_baselines [--seeds 5] [--episodes 100] [--nodes]
"""

import argparse
import inspect
import sys
import time

import numpy as np

BLOCK = 20


def run_policy(policy: str, seed: int, episodes: int, walking=None) -> list:
    """Run one policy's episodes for one seed; (success, fell, steps, return, advance) each.

    ``walking`` overrides walking parameters (names of WalkingConfig): the task's go to the
    env, all of them to the learner.
    """
    from dataclasses import replace

    import gymnasium as gym

    import neony_ros.gym  # noqa: F401 (registers neony/Walk-v0)
    from neony_ros.gym.walk import TASK_PARAMETERS
    from neony_ros.model.walking import WalkingConfig, WalkingLearner
    walking = dict(walking or {})
    env = gym.make('neony/Walk-v0',
                   walking={k: v for k, v in walking.items() if k in TASK_PARAMETERS})
    env.action_space.seed(seed)
    learner = WalkingLearner(replace(WalkingConfig(seed=seed), **walking))
    out = []
    try:
        for e in range(episodes):
            _, info = env.reset(seed=seed if e == 0 else None)
            state = env.unwrapped.posture
            done, total = False, 0.0
            while not done:
                if policy == 'q':
                    action = learner.choose(state)
                else:
                    action = int(env.action_space.sample(mask=info['action_mask']))
                _, reward, terminated, truncated, info = env.step(action)
                if policy == 'q':
                    learner.learn(state, action, reward, None if terminated else action)
                state, total, done = action, total + reward, terminated or truncated
            out.append((info['is_success'], info['fell'], info['steps'], total,
                        info['advance_m']))
    finally:
        env.close()
    return out


def node_episodes(seed: int, episodes: int) -> list:
    """Run the walking node's episodes for ``seed`` through the sim and walking nodes.

    ``walking_curve.run_seed`` with the env's defaults; (success, fell, steps, advance) each.
    """
    from neony_ros.experiments.walking_curve import run_seed
    from neony_ros.gym.walk import NeonyWalkEnv
    from neony_ros.ros.env import apply_ros_defaults
    apply_ros_defaults(own_domain=True)
    d = {k: v.default for k, v in inspect.signature(NeonyWalkEnv).parameters.items()}
    records = run_seed(seed, episodes, d['object_distance_m'], d['object_jitter_m'],
                       d['reset_noise_deg'], d['mature'], {})
    return [(r['success'], r['fell'], r['steps'], r['advance_m']) for r in records]


def same_episodes(env_runs: list, node_runs: list) -> int:
    """How many episodes agree in success, fall, transitions and advance (exactly)."""
    return sum(tuple(e[:3]) + (e[4],) == tuple(n) for e, n in zip(env_runs, node_runs))


def main(argv=None) -> int:
    """Run both policies over the seeds and print success per block of 20 episodes."""
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--seeds', type=int, default=5)
    p.add_argument('--episodes', type=int, default=100)
    p.add_argument('--nodes', action='store_true',
                   help="also run the walking node's curve (walking_curve) and compare")
    a = p.parse_args(argv)
    if a.seeds < 1 or a.episodes < BLOCK or a.episodes % BLOCK:
        p.error(f'--seeds must be at least 1 and --episodes a multiple of {BLOCK}, '
                f'got {a.seeds} and {a.episodes}.')
    t0 = time.process_time()
    blocks = a.episodes // BLOCK
    header = ' '.join(f'{BLOCK * b + 1:>3}-{BLOCK * (b + 1):<3}' for b in range(blocks))
    print(f'success rate per {BLOCK} episodes, mean of {a.seeds} seeds '
          f'(neony/Walk-v0, gymnasium)')
    print(f'{"policy":<8} {header}  falls/seed  steps/ep (last {BLOCK})')
    q_runs = None
    for policy in ('q', 'random'):
        runs = [run_policy(policy, s, a.episodes) for s in range(a.seeds)]
        q_runs = runs if policy == 'q' else q_runs
        success = np.array([[r[0] for r in run] for run in runs], dtype=float)
        falls = np.array([[r[1] for r in run] for run in runs], dtype=float)
        steps = np.array([[r[2] for r in run] for run in runs], dtype=float)
        rates = success.reshape(a.seeds, blocks, BLOCK).mean(axis=(0, 2))
        print(f'{policy:<8} ' + ' '.join(f'{r:^7.2f}' for r in rates)
              + f'  {falls.sum(axis=1).mean():^10.1f}  {steps[:, -BLOCK:].mean():.1f}',
              flush=True)
    if a.nodes:
        for s in range(a.seeds):
            same = same_episodes(q_runs[s], node_episodes(s, a.episodes))
            print(f'seed {s}: {same}/{a.episodes} episodes of q the same through the sim and '
                  'walking nodes (success, fall, transitions, advance bit for bit)', flush=True)
    print(f'CPU time {time.process_time() - t0:.0f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
