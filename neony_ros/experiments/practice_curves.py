"""The walking skill's learning curves in-process: the walking module's learner on the gym env.

Each setting is a comma-separated list of walking parameters (``key=value``, the names of
:class:`~neony_ros.model.walking.WalkingConfig`); for each, seeds 0..N-1 run ``--episodes``
mature episodes of ``neony/Walk-v0`` (ball 0.40 m ahead) with the walking module's own
learner, choosing and updating exactly as the walking node does (the gym env is equal to the
nodes bit for bit, test/test_gym_env.py). It prints, per setting, the success per block of 20
episodes (mean over seeds), the successes in the first 20 per seed and the first block above
1/3 per seed. docs/physics.md tables its output::

    python -m neony_ros.experiments.practice_curves --setting stepping_prior=0,learning_rate=0.2

No rclpy.
"""

import argparse
from concurrent.futures import ProcessPoolExecutor
from dataclasses import fields
import sys
from typing import Dict, List

import numpy as np

BLOCK = 20


def parse_setting(text: str) -> Dict[str, float]:
    """Return ``{name: value}`` from ``'a=1,b=2'``; raise ValueError with one sentence."""
    from neony_ros.model.walking import WalkingConfig
    names = {f.name for f in fields(WalkingConfig)} - {'seed', 'mature'}
    out: Dict[str, float] = {}
    for item in filter(None, text.split(',')):
        key, sep, value = item.partition('=')
        if not sep or key.strip() not in names:
            raise ValueError(f'a setting is name=value pairs of walking parameters separated by '
                             f'commas, got {item!r}; the names are {", ".join(sorted(names))}.')
        try:
            out[key.strip()] = float(value)
        except ValueError:
            raise ValueError(f'{key.strip()} must be a number, got {value!r}.') from None
    return out


def run(setting: Dict[str, float], seed: int, episodes: int) -> List[int]:
    """Return 1/0 success per mature episode for one seed of one setting."""
    from neony_ros.experiments.gym_baselines import run_policy
    return [int(episode[0]) for episode in run_policy('q', seed, episodes, setting)]


def main(argv=None) -> int:
    """Run every setting's seeds (two processes), print the blocks."""
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--setting', action='append', default=None,
                   help="walking parameters, e.g. 'stepping_prior=30,learning_rate=0.1' "
                        '(repeat for several; default: the defaults alone)')
    p.add_argument('--seeds', type=int, default=3)
    p.add_argument('--episodes', type=int, default=300)
    p.add_argument('--jobs', type=int, default=2)
    a = p.parse_args(argv)
    if a.seeds < 1 or a.jobs < 1 or a.episodes < BLOCK or a.episodes % BLOCK:
        print(f'practice_curves: --seeds and --jobs must be at least 1 and --episodes a multiple '
              f'of {BLOCK}, got {a.seeds}, {a.jobs} and {a.episodes}.', file=sys.stderr)
        return 2
    try:
        settings = [parse_setting(s) for s in (a.setting or [''])]
    except ValueError as exc:
        print(f'practice_curves: {exc}', file=sys.stderr)
        return 2
    jobs = [(s, seed) for s in settings for seed in range(a.seeds)]
    with ProcessPoolExecutor(max_workers=a.jobs) as pool:
        futures = [pool.submit(run, s, seed, a.episodes) for s, seed in jobs]
        results = []
        for i, f in enumerate(futures):
            results.append(f.result())
            print(f'practice_curves: {i + 1}/{len(jobs)} runs done', flush=True)
    print(f'success per block of {BLOCK} mature episodes (mean over seeds 0-{a.seeds - 1}); '
          f'successes in the first {BLOCK}, per seed; first block above 1/3, per seed')
    for k, setting in enumerate(settings):
        s = np.array(results[k * a.seeds:(k + 1) * a.seeds])
        blocks = s.reshape(a.seeds, -1, BLOCK).mean(axis=2)
        first = [next((b + 1 for b, v in enumerate(row) if v > 1 / 3), None) for row in blocks]
        name = ','.join(f'{key}={value:g}' for key, value in setting.items()) or 'defaults'
        print(f'{name}: {" ".join(f"{v:.2f}" for v in blocks.mean(axis=0))}; first '
              f'{BLOCK}: {s[:, :BLOCK].sum(axis=1).tolist()}; above 1/3 from block {first}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
