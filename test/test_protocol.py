"""The protocol schedules on their own: switches, onset, elation, infant sequences, results."""

import math

import numpy as np
import pytest

from neony_ros import params
from neony_ros.model.protocol import (
    CONDITIONS,
    elation_mode_for,
    ExperimenterConfig,
    GROUPS,
    INFANT_CLOSE_CM,
    INFANT_DISTANCES_CM,
    infant_schedule,
    infant_sequence,
    reach_rates,
    robot_schedule,
)

ARM_M = 0.165


def robot(**kwargs):
    return robot_schedule(ExperimenterConfig(**kwargs))


def test_the_object_switches_between_close_and_far_with_the_configured_probability():
    trials = robot(epochs=200, trials_per_epoch=50, onset_epoch=200, seed=3)
    labels = [t.label for t in trials]
    switches = np.mean([a != b for a, b in zip(labels, labels[1:])])
    n = len(labels) - 1
    assert switches == pytest.approx(0.4, abs=4 * math.sqrt(0.4 * 0.6 / n))


def test_switch_probability_one_alternates_every_trial():
    labels = [t.label for t in robot(epochs=3, trials_per_epoch=7, onset_epoch=3,
                                     switch_probability=1.0)]
    assert all(a != b for a, b in zip(labels, labels[1:]))


def test_after_the_onset_epoch_only_the_far_object_is_shown_and_walking_is_mature():
    trials = robot(epochs=60, trials_per_epoch=10, onset_epoch=40, seed=1)
    young = [t for t in trials if t.epoch <= 40]
    mature = [t for t in trials if t.epoch > 40]
    assert len(mature) == 200 and all(t.mature and t.label == 'far' for t in mature)
    assert not any(t.mature for t in young)
    assert {t.label for t in young} == {'close', 'far'}


def test_placements_are_the_nominal_distance_within_the_jitter():
    c = ExperimenterConfig(epochs=5, onset_epoch=5, jitter_m=0.01)
    for t in robot_schedule(c):
        assert abs(t.dx_m - t.distance_m) <= 0.01 and abs(t.dy_m) <= 0.01
        assert t.distance_m == (c.close_distance_m if t.label == 'close' else c.far_distance_m)


def test_the_same_seed_gives_the_same_schedule_and_another_seed_another():
    assert robot(seed=5) == robot(seed=5)
    assert [t.label for t in robot(seed=5)] != [t.label for t in robot(seed=6)]


def test_elation_condition_switches_on_once_the_configured_epochs_are_done():
    modes = {t.epoch: t.elation_mode for t in robot(condition='elation', elation_from_epoch=40,
                                                   epochs=50, onset_epoch=40)}
    assert modes[40] == 'off' and modes[41] == 'on'
    assert {t.elation_mode for t in robot(condition='elation')} == {'on'}
    assert {t.elation_mode for t in robot(condition='no_elation')} == {'off'}
    assert {t.elation_mode for t in robot(condition='dynamic')} == {'dynamic'}
    assert {t.elation_mode for t in robot(condition='any_spell')} == {'any_spell'}


def test_an_unknown_condition_is_refused_with_one_sentence():
    with pytest.raises(ValueError, match="one of 'no_elation', 'elation', 'dynamic', 'any_spell'"):
        params.build(ExperimenterConfig, {'condition': 'happy'})
    with pytest.raises(ValueError, match='not one of'):
        elation_mode_for('happy', 0, 0)
    assert set(CONDITIONS) == {'no_elation', 'elation', 'dynamic', 'any_spell'}


def test_an_infant_sequence_starts_and_ends_with_two_close_distances_and_shows_all_five():
    rng = np.random.default_rng(0)
    for _ in range(200):
        seq = infant_sequence(rng)
        assert len(seq) == 9
        assert set(seq[:2]) == set(INFANT_CLOSE_CM) and set(seq[-2:]) == set(INFANT_CLOSE_CM)
        assert sorted(seq[2:7]) == sorted(INFANT_DISTANCES_CM)
        assert all(a != b for a, b in zip(seq, seq[1:]))


def test_the_infant_test_is_three_repetitions_after_the_prior_experience():
    c = ExperimenterConfig(protocol='infant', group='nine_month', infant_prior_trials=12)
    trials = infant_schedule(c, ARM_M)
    assert [t.epoch for t in trials] == [0] * 12 + [1] * 9 + [2] * 9 + [3] * 9
    assert not any(t.mature for t in trials)  # seated and belted throughout
    for time in (1, 2, 3):
        shown = [int(t.label) for t in trials if t.epoch == time]
        assert shown.count(60) == 1 and shown.count(30) == 3
    # distances scale by the arm lengths: 60 cm -> 0.6 * 0.165 / infant_arm_m
    far = next(t for t in trials if t.label == '60')
    assert far.distance_m == pytest.approx(0.6 * ARM_M / c.infant_arm_m)


def test_each_group_has_its_prior_distances_and_elation():
    for name, group in GROUPS.items():
        c = ExperimenterConfig(protocol='infant', group=name, infant_prior_trials=50)
        trials = infant_schedule(c, ARM_M)
        prior = {int(t.label) for t in trials if t.epoch == 0}
        assert prior <= set(group.prior_distances_cm), name
        assert {t.elation_mode for t in trials} == {group.elation_mode}
    assert GROUPS['non_walker'].elation_mode == 'off'
    assert GROUPS['walker_without_help'].elation_mode == 'on'


def test_only_the_12_month_old_groups_bring_the_interest_to_every_presentation():
    for name, group in GROUPS.items():
        c = ExperimenterConfig(protocol='infant', group=name, infant_interest=15.0)
        expected = 15.0 if name != 'nine_month' else 0.0
        assert {t.interest for t in infant_schedule(c, ARM_M)} == {expected}, name
    assert {t.interest for t in robot_schedule(ExperimenterConfig(epochs=3))} == {None}


def test_an_unknown_group_or_protocol_is_refused_with_one_sentence():
    with pytest.raises(ValueError, match="parameter 'group' is 'toddler'"):
        params.build(ExperimenterConfig, {'group': 'toddler'})
    with pytest.raises(ValueError, match="one of 'robot', 'infant'"):
        params.build(ExperimenterConfig, {'protocol': 'baby'})


def test_reach_rates_count_reach_choices_per_distance_and_time():
    c = ExperimenterConfig(protocol='infant', infant_prior_trials=4, seed=2)
    trials = infant_schedule(c, ARM_M)
    # reach at the close distances always, at 60 cm only the first time
    choices = ['reach' if t.epoch == 0 or t.label in ('30', '37') or
               (t.label == '60' and t.epoch == 1) else 'none' for t in trials]
    rates = reach_rates(trials, choices, 3)
    assert rates.shape == (5, 3)
    assert rates[0].tolist() == [100.0] * 3 and rates[3].tolist() == [100.0, 0.0, 0.0]
    assert rates[2].tolist() == [0.0] * 3


def _life(group, **kw):
    from neony_ros.model.protocol import life_schedule
    config = ExperimenterConfig(protocol='infant', group=group, infant_history='life',
                                epochs=6, onset_epoch=4, trials_per_epoch=5,
                                life_nine_month_epochs=2, life_walker_trials=7, **kw)
    return life_schedule(config, 0.165)


def test_each_infant_group_is_a_stage_of_the_dynamic_robots_life_then_the_seated_test():
    test_trials = 3 * 9
    nine, non_walker = _life('nine_month'), _life('non_walker')
    with_help, without_help = _life('walker_with_help'), _life('walker_without_help')
    for trials, young_epochs, mature_epochs in ((nine, 2, 0), (non_walker, 4, 0),
                                                (with_help, 4, 2), (without_help, 4, 2)):
        life = [t for t in trials if t.epoch == 0]
        assert len(life) == 5 * (young_epochs + mature_epochs)
        assert len(trials) == len(life) + test_trials
        assert [t.index for t in life] == list(range(1, len(life) + 1))
        assert sum(t.mature for t in life) == 5 * mature_epochs
        assert {t.label for t in life if t.mature} <= {'far'}
        assert {t.elation_mode for t in trials} == {'dynamic'}  # detected, never set
        seated = trials[len(life):]
        assert not any(t.mature for t in seated) and {t.epoch for t in seated} == {1, 2, 3}
    # Only the walkers' mature life waits for the first elated walk (and then 0 or 7 more).
    assert {t.after_elation for t in with_help if t.mature} == {0}
    assert {t.after_elation for t in without_help if t.mature} == {7}
    assert all(t.after_elation is None for t in nine + non_walker)
    # The test keeps each group's interest (the 12-month-olds' heightened interest).
    assert {t.interest for t in nine if t.epoch > 0} == {0.0}
    assert {t.interest for t in with_help if t.epoch > 0} == {20.0}
    assert {t.interest for t in with_help if t.epoch == 0} == {None}


def test_a_life_that_cannot_hold_its_stage_is_refused_with_one_sentence():
    from neony_ros.model.protocol import life_schedule
    older = ExperimenterConfig(protocol='infant', group='nine_month', infant_history='life',
                               onset_epoch=4, life_nine_month_epochs=5)
    with pytest.raises(ValueError, match=r'life_nine_month_epochs \(5\) must be at most '
                                         r'onset_epoch \(4\)'):
        life_schedule(older, 0.165)
    no_walking = ExperimenterConfig(protocol='infant', group='walker_with_help',
                                    infant_history='life', epochs=4, onset_epoch=4)
    with pytest.raises(ValueError, match='needs epochs after the onset'):
        life_schedule(no_walking, 0.165)
