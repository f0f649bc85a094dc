"""The paper-form figures and the claims' statistics on synthetic runs built as bags hold them."""

import json
from types import SimpleNamespace as Msg

import numpy as np
import pytest
from test_report import _dims, synthetic_run

from neony_ros.analysis.paper import (
    chain_facts,
    infant_claims,
    overtake_epoch,
    parameter_set,
    robot_claims,
    SWITCH_RUN,
)
from neony_ros.analysis.report import write_figures
from neony_ros.analysis.runs import Run, RunData


def robot_run(after_onset, seed=0, condition='dynamic', grid=None):
    """Build a robot run whose after-onset epochs choose as ``after_onset`` says (a word each)."""
    onset, trials = 2, 4
    data = RunData(name=f'robot-{condition}-seed{seed}', seed=seed)
    data.add('/experiment/protocol', Msg(data='robot'), 0)
    data.add('/experiment/condition', Msg(data=condition), 0)
    k = 0
    for e, word in enumerate(['none', 'none', *after_onset], start=1):
        data.add('/experiment/epoch', Msg(data=e), 0)
        for t in range(1, trials + 1):
            k += 1
            data.add('/experiment/trial', Msg(data=[e, t]), 0)
            data.add('/decision/outcome', Msg(data=[k, 0 if word == 'none' else 1]), 0)
            data.add('/decision/choice', Msg(data=word), 0)
            data.add('/affect/state', Msg(data=[k, 0.0, 0.0, 1.0]), 0)
    params = {'experimenter': {'ros__parameters': {
        'epochs': onset + len(after_onset), 'onset_epoch': onset, 'condition': condition}}}
    return Run(data, 'robot', condition, seed, params, extra={'grid': grid or {}})


def test_the_switch_is_the_first_of_three_epochs_in_a_row_with_walk_ahead_of_none():
    assert overtake_epoch(robot_run(['none', 'walk', 'none', 'walk', 'walk', 'walk'])) == 4
    assert overtake_epoch(robot_run(['walk'] * 5)) == 1
    assert overtake_epoch(robot_run(['none', 'walk', 'walk'])) is None  # ends too soon
    assert SWITCH_RUN == 3


def test_robot_claims_count_the_seeds_that_meet_each_claim_and_give_the_switch_interval():
    runs = [robot_run(['none'] * k + ['walk'] * (10 - k), seed=k) for k in (1, 2, 3)]
    claims = robot_claims(runs)
    assert claims['walk_per_seed'] == [0.9, 0.8, 0.7]
    assert claims['elated_after_onset']['mean'] == 0.0  # robot_run's affect is never elated
    assert claims['seeds_walk_at_least_0.6'] == 3 and claims['seeds_none_at_least_0.8'] == 0
    switch = claims['walk_overtakes_none_after_epochs']
    assert switch['mean'] == 3.0 and switch['seeds_switched'] == 3
    assert switch['ci95'][0] == pytest.approx(3.0 - 4.303 * 1.0 / np.sqrt(3), abs=1e-3)


def infant_run(group, time_rates_60, seed=0, grid=None):
    """Build an infant run with reach rates at 60 cm per time (percent); 30 cm always 100."""
    data = RunData(name=f'infant-{group}-seed{seed}')
    data.add('/experiment/trial', Msg(data=[1, 1]), 0)  # one trial: the run is not empty
    data.add('/decision/outcome', Msg(data=[1, 1]), 0)
    data.add('/decision/choice', Msg(data='reach'), 0)
    times = len(time_rates_60)
    data.add('/experiment/reach_rates', Msg(data=[100.0] * times + list(time_rates_60),
                                            layout=Msg(dim=[Msg(size=2, label='distance_cm:30,60'),
                                                            Msg(size=times, label='time:1,2,3')])))
    params = {'experimenter': {'ros__parameters': {'protocol': 'infant', 'group': group}}}
    return Run(data, 'infant', group, seed, params, extra={'grid': grid or {}})


def test_infant_claims_compare_12_with_9_month_olds_and_walkers_with_non_walkers():
    pools = {'nine_month': [infant_run('nine_month', [0, 0, 0], s) for s in range(2)],
             'non_walker': [infant_run('non_walker', [100, 0, 0], s) for s in range(2)],
             'walker_with_help': [infant_run('walker_with_help', [100, 100, 0], s)
                                  for s in range(2)],
             'walker_without_help': [infant_run('walker_without_help', [100, 100, 100], s)
                                     for s in range(2)]}
    claims = infant_claims(pools)
    assert claims['time1_60cm']['non_walker']['mean'] == 1.0
    assert claims['ratio_12_to_9_time1'] == 'inf'  # the 9-month-olds never reached
    assert claims['times2_3_60cm']['walker_with_help']['mean'] == 0.5
    assert claims['ratio_walkers_to_non_walkers'] == 'inf'
    pools['non_walker'] = [infant_run('non_walker', [100, 50, 0], s) for s in range(2)]
    assert infant_claims(pools)['ratio_walkers_to_non_walkers'] == pytest.approx(0.75 / 0.25)


def test_the_report_adds_the_paper_forms_and_sensitivity_maps_of_a_sweep(tmp_path):
    plain = [synthetic_run('no_elation', s, walk_after=False) for s in range(2)] + \
        [synthetic_run('elation', s) for s in range(2)]
    infants = [infant_run(g, [100, 100 * (g != 'non_walker'), 0], s)
               for g in ('nine_month', 'non_walker', 'walker_with_help', 'walker_without_help')
               for s in range(2)]
    names = {p.name for p in write_figures(plain + infants, tmp_path)}
    assert {'choices_after_onset.png', 'fig2_paper.png'} <= names
    assert 'sensitivity_robot.png' not in names  # no sweep, no map
    claims = json.loads((tmp_path / 'summary.json').read_text())['claims']
    assert claims['robot']['elation']['seeds_walk_at_least_0.6'] == 2
    assert claims['infant']['all']['time1_60cm']['nine_month']['mean'] == 1.0

    swept = [robot_run(['walk' if g > 1 else 'none'] * 6, s, c, {'decision.tau_gain': g,
                                                                 'affect.input_none': i})
             for g in (1, 4) for i in (0.5, 1.0) for c in ('dynamic', 'no_elation')
             for s in range(2)]
    swept_infants = [infant_run(g, [100, 100 * (lr < 0.2 or g != 'non_walker'), 0], s,
                                {'decision.learning_rate': lr})
                     for g in ('nine_month', 'non_walker', 'walker_with_help',
                               'walker_without_help') for lr in (0.1, 0.3) for s in range(2)]
    names = {p.name for p in write_figures(swept + swept_infants, tmp_path / 'sweep')}
    assert {'sensitivity_robot.png', 'sensitivity_infant.png'} <= names
    claims = json.loads((tmp_path / 'sweep' / 'summary.json').read_text())['claims']
    assert claims['robot']['dynamic tau_gain=4,input_none=1']['seeds_walk_at_least_0.6'] == 2
    assert claims['infant']['learning_rate=0.3']['ratio_walkers_to_non_walkers'] == 'inf'


def test_chain_facts_give_per_seed_walks_first_success_q_at_onset_and_elation():
    # Two young epochs at the close state 0, then three mature epochs at the far state 5:
    # walk fails twice, then succeeds; elated from the first success on.
    onset, trials = 2, 4
    data = RunData(name='robot-dynamic-seed3', seed=3)
    data.add('/experiment/protocol', Msg(data='robot'), 0)
    data.add('/experiment/condition', Msg(data='dynamic'), 0)
    mature = [('none', 0), ('walk', -1), ('none', 0), ('walk', -1),
              ('walk', 1), ('walk', 1), ('none', 0), ('walk', 1), ('walk', 1), ('walk', 1),
              ('walk', 1), ('walk', 1)]
    k, elated = 0, 0.0
    data.add('/decision/q_values', Msg(data=[0.0] * 18, layout=_dims(6, 3)), 0)  # at start
    for e in range(1, onset + 4):
        data.add('/experiment/epoch', Msg(data=e), 0)
        for t in range(1, trials + 1):
            k += 1
            choice, outcome = ('reach', 1) if e <= onset else mature[k - onset * trials - 1]
            state = 0 if e <= onset else 5
            elated = 1.0 if (e > onset and outcome == 1) or elated else 0.0
            data.add('/experiment/trial', Msg(data=[e, t]), 0)
            data.add('/decision/outcome', Msg(data=[k, outcome, 7, state]), 0)
            data.add('/decision/choice', Msg(data=choice), 0)
            data.add('/affect/state', Msg(data=[k, 0.5, elated, 0.7, 7]), 0)
            q = np.zeros((6, 3))
            q[5, 1] = -4.0 - k  # Q(far, walk) after trial k
            data.add('/decision/q_values', Msg(data=list(q.ravel()), layout=_dims(6, 3)), 0)
    params = {'experimenter': {'ros__parameters': {'epochs': onset + 3, 'onset_epoch': onset}}}
    facts = chain_facts(Run(data, 'robot', 'dynamic', 3, params))
    assert facts == {'elated_before_onset': 0.0, 'elated_after_onset': round(7 / 12, 4),
                     'walks_after_onset': 9, 'first_walk_success': 5,
                     'q_far_walk_at_onset': -12.0, 'elation_rises': 1,
                     'switch_epoch': None}  # walk leads in 2 epochs in a row, not 3


def test_a_pools_parameter_set_shows_every_set_given_even_one_at_its_default():
    from neony_ros.config.registry import parameter_default
    run = synthetic_run('elation', 0)
    default = parameter_default('decision', 'tau_min')
    run.extra = {'spec': {'overrides': {'decision': {'tau_min': default},
                                        'affect': {'leak_rate': 0.5}}}}
    shown = parameter_set([run])
    assert shown['decision.tau_min'] == default  # given with --set: shown although default
    assert shown['affect.leak_rate'] == 0.5
