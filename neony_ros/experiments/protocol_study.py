"""The paper's protocols through the real nodes, in one process: the figures they give.

The six nodes (sim, reaching, walking, affect, decision, experimenter) run on one
SingleThreadedExecutor (:class:`neony_ros.ros.inprocess.InProcessGraph`), one fresh graph per
(condition or group, seed). Robot protocol: choice shares before and after the onset, the
walking module's success after the onset, and the decision Q-values at the end, per condition
(mean over seeds, and per seed). Infant protocol: percentage of presentations with a reach per
distance and time, per group. Wall time per epoch is printed so that ``make run`` can be sized::

    python -m neony_ros.experiments.protocol_study --conditions no_elation elation --seeds 3 \
        --epochs 60 --onset 30 --trials 10
    python -m neony_ros.experiments.protocol_study --protocol infant --seeds 10

Parameters of the other nodes can be changed with ``--set node.name=value`` (e.g.
``--set decision.tau_min=0.5``); the output names every value that differs from the default.
"""

import argparse
import ast
import sys
import time

import numpy as np

from neony_ros.names import CONDITIONS, GROUP_NAMES, OPTIONS, PROTOCOLS
from neony_ros.ros.env import apply_ros_defaults


def _value(text: str):
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text


def run_one(experimenter: dict, nodes: dict, timeout_s: float, executor_class=None):
    """Run one experimenter run in a fresh in-process graph; return what it measured.

    ``executor_class`` replaces the graph's executor
    (:class:`neony_ros.ros.executor.LeanExecutor`), e.g. by rclpy's SingleThreadedExecutor for a
    comparison.
    """
    from neony_ros.experiments.graph import overrides
    from neony_ros.nodes.affect import AffectNode
    from neony_ros.nodes.decision import DecisionNode
    from neony_ros.nodes.experimenter import ExperimenterNode
    from neony_ros.nodes.reaching import ReachingNode
    from neony_ros.nodes.sim import SimNode
    from neony_ros.nodes.walking import WalkingNode
    from neony_ros.ros.inprocess import InProcessGraph

    seed = experimenter.get('seed', 0)
    graph = (InProcessGraph(probe_name='study_probe') if executor_class is None else
             InProcessGraph(probe_name='study_probe', executor_class=executor_class))
    try:
        ctx = graph.context
        seeded = {'sim', 'walking', 'decision'}

        def params(name):
            values = dict(nodes.get(name, {}))
            if name in seeded:
                values.setdefault('seed', seed)
            return overrides(values)
        sim = graph.add(SimNode(context=ctx, parameter_overrides=params('sim')))
        graph.add(ReachingNode(context=ctx, parameter_overrides=params('reaching')))
        walking = graph.add(WalkingNode(context=ctx, parameter_overrides=params('walking')))
        graph.add(AffectNode(context=ctx, parameter_overrides=params('affect')))
        decision = graph.add(DecisionNode(context=ctx, parameter_overrides=params('decision')))
        walks = []
        original = walking._episode

        async def counted():
            episode = await original()
            walks.append((walking.config.mature, episode.success, episode.fell))
            return episode
        walking._episode = counted
        exp = graph.add(ExperimenterNode(context=ctx, parameter_overrides=overrides(
            experimenter)))
        t0 = time.monotonic()
        if not graph.spin_until(lambda: exp.done is not None, timeout_s):
            raise RuntimeError(f'the run did not finish within {timeout_s:g} s')
        if not exp.done:
            raise RuntimeError(exp.failure)
        return {'records': exp.records, 'q': decision.module.q.values.copy(),
                'walks': walks, 'wall_s': time.monotonic() - t0, 'epoch_wall_s': exp.wall_s,
                'reach_rates': exp.reach_rates, 'scale': exp.scale, 'sim_steps': sim.steps,
                'timestep_s': sim.config.timestep_s}
    finally:
        graph.close()


def _shares(choices):
    from neony_ros.model.protocol import choice_shares
    s = choice_shares(choices)
    return ' '.join(f'{o} {s[o]:.2f}' for o in OPTIONS)


def _walk_leads_from(records, onset: int, epochs: int):
    """First epoch after onset from which walk beats none in 3 epochs in a row (or None)."""
    def share(epoch, option):
        chosen = [ch for t, ch, _ in records if t.epoch == epoch]
        return chosen.count(option) / max(len(chosen), 1)
    for e in range(onset + 1, epochs - 1):
        if all(share(k, 'walk') > share(k, 'none') for k in (e, e + 1, e + 2)):
            return e
    return None


def robot_study(a, nodes) -> None:
    """Both conditions over seeds: shares, walking success, Q at the end."""
    from neony_ros.model.decision import DecisionConfig, distance_state

    edges = DecisionConfig().distance_bin_edges_m
    if 'decision' in nodes and 'distance_bin_edges_m' in nodes['decision']:
        edges = tuple(nodes['decision']['distance_bin_edges_m'])
    far_state = distance_state(a.far, edges)
    close_state = distance_state(a.close, edges)
    summary = {}
    for condition in a.conditions:
        rows = []
        for seed in range(a.first_seed, a.first_seed + a.seeds):
            exp = {'protocol': 'robot', 'condition': condition, 'seed': seed,
                   'epochs': a.epochs, 'trials_per_epoch': a.trials, 'onset_epoch': a.onset,
                   'elation_from_epoch': a.elation_from, 'close_distance_m': a.close,
                   'far_distance_m': a.far}
            r = run_one(exp, nodes, a.timeout)
            rec = r['records']
            young = [ch for t, ch, _ in rec if not t.mature]
            young_far = [ch for t, ch, _ in rec if not t.mature and t.label == 'far']
            young_close = [ch for t, ch, _ in rec if not t.mature and t.label == 'close']
            after = [ch for t, ch, _ in rec if t.mature]
            late = [ch for t, ch, _ in rec if t.epoch > a.epochs - a.last]
            walk_after = [(s, f) for m, s, f in r['walks'] if m]
            walk_success = np.mean([s for s, _ in walk_after]) if walk_after else float('nan')
            walk_reach = [ok for t, ch, ok in rec if t.mature and ch == 'walk']
            q = r['q']
            per_epoch = r['wall_s'] / a.epochs
            lead = _walk_leads_from(rec, a.onset, a.epochs)
            print(f'{condition} seed {seed}: young close [{_shares(young_close)}] young far '
                  f'[{_shares(young_far)}] | after onset [{_shares(after)}] last {a.last} '
                  f'epochs [{_shares(late)}] | walks after onset {len(walk_after)} success '
                  f'{walk_success:.2f}, walk+reach trials {len(walk_reach)} succeeded '
                  f'{sum(walk_reach)} | walk leads none from epoch {lead} | '
                  f'Q(far)= {np.round(q[far_state], 1).tolist()} '
                  f'Q(close)= {np.round(q[close_state], 1).tolist()} | '
                  f'{r["wall_s"]:.0f} s, {per_epoch:.2f} s/epoch', flush=True)
            rows.append({'young': young, 'after': after, 'late': late, 'q': q,
                         'walk_success': walk_success, 'wall': r['wall_s'],
                         'epoch_wall': r['epoch_wall_s']})
        summary[condition] = rows
    print('\nsummary (mean over seeds; share = fraction of trials)')
    for condition, rows in summary.items():
        after = {o: [np.mean([c == o for c in r['after']]) for r in rows]
                 for o in OPTIONS}
        late = {o: [np.mean([c == o for c in r['late']]) for r in rows]
                for o in OPTIONS}
        qf = np.mean([r['q'][far_state] for r in rows], axis=0)
        qc = np.mean([r['q'][close_state] for r in rows], axis=0)
        young_epochs = [w for r in rows for e, w in r['epoch_wall'].items() if e <= a.onset]
        mature_epochs = [w for r in rows for e, w in r['epoch_wall'].items() if e > a.onset]
        print(f'{condition}: after onset ' + ' '.join(
            f'{o} {np.mean(v):.2f} [{min(v):.2f}-{max(v):.2f}]' for o, v in after.items())
            + f'; last {a.last} epochs ' + ' '.join(
            f'{o} {np.mean(v):.2f}' for o, v in late.items())
            + f'; walking success after onset {np.nanmean([r["walk_success"] for r in rows]):.2f}'
            f'; Q(far) reach/walk/none {np.round(qf, 1).tolist()}, Q(close) '
            f'{np.round(qc, 1).tolist()}; wall per epoch young {np.mean(young_epochs):.2f} s, '
            f'mature {np.mean(mature_epochs) if mature_epochs else float("nan"):.2f} s')


def infant_study(a, nodes) -> None:
    """Each group over seeds: reach % per distance and time."""
    from neony_ros.model.protocol import INFANT_DISTANCES_CM
    for group in a.groups:
        rates, walls = [], []
        for seed in range(a.first_seed, a.first_seed + a.seeds):
            exp = {'protocol': 'infant', 'group': group, 'seed': seed,
                   'infant_prior_trials': a.prior}
            r = run_one(exp, nodes, a.timeout)
            rates.append(r['reach_rates'])
            walls.append(r['wall_s'])
        m = np.nanmean(np.array(rates), axis=0)
        print(f'{group} ({a.seeds} seeds, {np.mean(walls):.1f} s per run): reach % per time')
        for cm, row in zip(INFANT_DISTANCES_CM, m):
            print(f'  {cm} cm ({cm / 100 * r["scale"]:.3f} m): '
                  + '  '.join(f'{v:5.1f}' for v in row))


def main(argv=None) -> int:
    """Parse the options, run the study, print the figures."""
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--protocol', choices=PROTOCOLS, default='robot')
    p.add_argument('--conditions', nargs='+', choices=CONDITIONS,
                   default=['no_elation', 'elation'])
    p.add_argument('--groups', nargs='+', choices=GROUP_NAMES, default=list(GROUP_NAMES))
    p.add_argument('--seeds', type=int, default=3)
    p.add_argument('--first-seed', type=int, default=0)
    p.add_argument('--epochs', type=int, default=60)
    p.add_argument('--onset', type=int, default=30)
    p.add_argument('--trials', type=int, default=10)
    p.add_argument('--elation-from', type=int, default=0)
    p.add_argument('--close', type=float, default=0.17)
    p.add_argument('--far', type=float, default=0.40)
    p.add_argument('--prior', type=int, default=30, help='infant prior presentations')
    p.add_argument('--last', type=int, default=10, help='epochs at the end summarised apart')
    p.add_argument('--timeout', type=float, default=3600.0, help='wall-clock limit per run (s)')
    p.add_argument('--set', action='append', default=[], metavar='NODE.NAME=VALUE',
                   help="another node's parameter, e.g. decision.tau_min=0.5")
    a = p.parse_args(argv)
    nodes = {}
    for item in a.set:
        key, _, value = item.partition('=')
        node, _, name = key.partition('.')
        if not (node and name and value):
            p.error(f'--set {item!r} is not NODE.NAME=VALUE.')
        nodes.setdefault(node, {})[name] = _value(value)
    apply_ros_defaults(own_domain=True)
    print(f'changed from the defaults: {nodes or "nothing"}', flush=True)
    t0 = time.monotonic()
    if a.protocol == 'robot':
        robot_study(a, nodes)
    else:
        infant_study(a, nodes)
    print(f'wall time {time.monotonic() - t0:.0f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
