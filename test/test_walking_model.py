"""The walking module's pure logic: reward terms (deadband, record), the TD step."""

from dataclasses import replace

import numpy as np
import pytest

from neony_ros import params
from neony_ros.model.walking import (
    Episode,
    Execution,
    nearest_posture,
    POSTURE_NAMES,
    reward_terms,
    WalkingConfig,
    WalkingLearner,
)
from neony_ros.physics import gait

CFG = WalkingConfig()


def total(terms):
    return sum(terms.values())


def test_the_default_postures_are_the_physics_layers_gait_postures():
    """config/neony.yaml carries the postures, and they must be the ones the physics measured."""
    for i, name in enumerate(POSTURE_NAMES):
        assert getattr(CFG, f'posture_{name.lower()}_deg') == gait.POSTURES_DEG[name]
        np.testing.assert_allclose(CFG.postures_rad()[i], gait.posture_rad(name))


@pytest.mark.parametrize('step, new_ground, expected', [
    (0.049, 0.049, {'progress': 10.0}),        # a weight shift of the correct cycle
    (-0.006, -0.006, {}),                      # a lift or place: back 0.6 cm, inside the band
    (0.009, 0.009, {}),                        # forward but inside the deadband
    (-0.02, -0.02, {'backwards': -3.0}),       # really backwards
    (0.03, 0.005, {}),                         # forward, but back onto ground already paid for
])
def test_progress_terms_use_a_deadband_and_pay_only_new_ground(step, new_ground, expected):
    terms = reward_terms(CFG, step, new_ground, fell=False, reached_goal=False)
    assert {k: v for k, v in terms.items() if v} == expected


def test_goal_is_paid_on_top_and_a_fall_replaces_everything():
    assert reward_terms(CFG, 0.05, 0.05, fell=False, reached_goal=True) == {
        'progress': 10.0, 'backwards': 0.0, 'goal': 60.0, 'fall': 0.0}
    assert total(reward_terms(CFG, 0.05, 0.05, fell=True, reached_goal=True)) == -30.0
    assert total(reward_terms(replace(CFG, reward_fall=-5.0), -0.1, -0.1, True, False)) == -5.0


def test_an_episode_pays_the_correct_cycles_shifts_and_not_a_shuffle():
    """Measured advances of the correct cycle earn +10 on the shifts, 0 on the -0.6 cm moves."""
    episode = Episode(CFG, (0.0, 0.0), (0.40, 0.0))
    x = 0.0
    rewards = []
    for dx in (0.049, -0.006, -0.006, 0.049, -0.006, -0.006):
        x += dx
        rewards.append(total(episode.transition((x, 0.02), fell=False)))
    assert rewards == [10.0, 0.0, 0.0, 10.0, 0.0, 0.0]
    # Rocking back and forth over the same ground earns -3 and nothing, not +10 -3 +10 ...
    shuffle = Episode(CFG, (0.0, 0.0), (0.40, 0.0))
    rewards = [total(shuffle.transition((x, 0.0), False))
               for x in (0.03, 0.0, 0.03, 0.0, 0.03)]
    assert rewards == [10.0, -3.0, 0.0, -3.0, 0.0]


def test_sideways_sway_is_not_progress():
    episode = Episode(CFG, (0.0, 0.0), (0.40, 0.0))
    assert total(episode.transition((0.0, 0.03), False)) == 0.0
    assert episode.advance_m == pytest.approx(0.0)


def test_an_episode_ends_on_goal_fall_or_budget():
    cfg = replace(CFG, step_budget=3)
    e = Episode(cfg, (0, 0), (0.4, 0))
    e.transition((0.24, 0.0), False)
    assert e.done and e.terminal and e.success and 'goal reached' in e.summary()
    e = Episode(cfg, (0, 0), (0.4, 0))
    e.transition((0.0, 0.0), True)
    assert e.done and e.terminal and not e.success and 'fell' in e.summary()
    e = Episode(cfg, (0, 0), (0.4, 0))
    for _ in range(3):
        e.transition((0.0, 0.0), False)
    assert e.done and not e.terminal and not e.success
    # Already within reach is no success of walking: only walking there is (see below).
    e = Episode(cfg, (0, 0), (0.17, 0))
    assert not e.success and not e.done
    e.transition((0.0, 0.0), False)
    assert not e.success and not e.done


def test_a_ball_within_reach_at_the_start_gives_walking_no_success_at_any_distance():
    """A torso that does not travel (the young robot) never reaches the goal, near or far."""
    for distance in (0.10, 0.14, 0.17, 0.20, 0.40):
        e = Episode(CFG, (0, 0), (distance, 0))
        while not e.done:
            e.transition((0.002, 0.001), False)
        assert not e.success and not e.fell, (distance, e.summary())


def test_the_goal_is_where_the_reach_touches_ahead_and_aside_in_the_torso_frame():
    def walk_to(end_xy, yaw=0.0, ball=(0.40, 0.0)):
        e = Episode(CFG, (0, 0), ball)
        e.transition(end_xy, False, yaw)
        return e
    assert walk_to((0.22, 0.0)).success  # 0.18 ahead, on the midline
    assert walk_to((0.22, -0.035)).success  # 3.5 cm to the side
    assert not walk_to((0.22, -0.06)).success  # 6 cm aside: the reach misses (measured)
    assert not walk_to((0.22, 0.0), yaw=0.5).success  # the trunk faces 29 deg away
    assert walk_to((0.22, 0.0), yaw=0.5, ball=(0.22 + 0.18 * 0.8776, 0.18 * 0.4794)).success
    passed = walk_to((0.29, 0.0))  # 0.11 ahead: too close for the reach
    assert passed.done and passed.terminal and not passed.success
    assert passed.end == 'passed the reach'


def test_an_episode_without_progress_ends_after_the_stall_limit():
    """The same rule young and mature: stall_transitions moves without new ground end it."""
    e = Episode(CFG, (0, 0), (0.40, 0))
    for i in range(CFG.stall_transitions - 1):
        e.transition((0.0, 0.0), False)
    assert not e.done
    e.transition((0.049, 0.0), False)  # new ground: the count starts again
    for i in range(CFG.stall_transitions - 1):
        e.transition((0.045, 0.0), False)
        assert not e.done
    e.transition((0.045, 0.0), False)
    assert e.done and e.stalled and not e.terminal and e.end == 'no progress'
    assert e.steps == 2 * CFG.stall_transitions < CFG.step_budget


def test_the_td_update_of_one_transition_is_q_learning():
    cfg = replace(CFG, learning_rate=0.5, discount=0.9, initial_q=20.0, stepping_prior=0.0)
    learner = WalkingLearner(cfg)
    learner.q.values[0] = [1.0, 2.0, 7.0, 3.0, 0.0, 0.0]
    before = learner.q.values.copy()
    delta = learner.learn(5, 0, 10.0, next_state=0)
    assert delta == pytest.approx(10.0 + 0.9 * 7.0 - 20.0)
    assert learner.q.values[5, 0] == pytest.approx(20.0 + 0.5 * delta)
    changed = np.argwhere(learner.q.values != before)
    assert changed.tolist() == [[5, 0]]
    # A terminal transition (fall) does not bootstrap.
    learner.learn(1, 2, -30.0, next_state=None)
    assert learner.q.values[1, 2] == pytest.approx(20.0 + 0.5 * (-30.0 - 20.0))


def test_choices_are_seeded_and_follow_the_softmax():
    a, b = WalkingLearner(replace(CFG, seed=3)), WalkingLearner(replace(CFG, seed=3))
    assert [a.choose(0) for _ in range(50)] == [b.choose(0) for _ in range(50)]
    greedy = WalkingLearner(replace(CFG, temperature=0.01, stepping_prior=0.0))
    greedy.q.values[2, 4] = 5.0
    assert {greedy.choose(2) for _ in range(20)} == {4}


def test_nearest_posture_classifies_measured_angles():
    for i, name in enumerate(POSTURE_NAMES):
        noisy = gait.posture_rad(name) + np.radians(3.0)
        assert nearest_posture(CFG, noisy) == i


def test_bad_postures_and_tables_are_refused():
    with pytest.raises(ValueError, match="'posture_p1_deg' has 7 elements"):
        params.build(WalkingConfig, {'posture_p1_deg': [0.0] * 7})
    with pytest.raises(ValueError, match='6x6'):
        WalkingLearner().set_values(np.zeros((5, 6)))


def test_the_execution_error_halves_after_practice_walks_and_shrinks_with_each_walk():
    config = replace(CFG, execution_noise_deg=1.6, practice_walks=100.0, practice_exponent=1.0)
    learner = WalkingLearner(config)
    assert learner.execution.noise_deg() == pytest.approx(1.6)
    assert learner.execution.noise_deg(100) == pytest.approx(0.8)
    sds = [learner.execution.noise_deg(n) for n in range(0, 400, 20)]
    assert all(a > b for a, b in zip(sds, sds[1:]))
    for _ in range(3):
        learner.execution.finish_episode()
    assert learner.execution.practice == 3
    assert learner.execution.noise_deg() == pytest.approx(1.6 * 100 / 103)


def test_with_exponent_2_the_error_falls_slowly_at_first_then_fast_around_practice_walks():
    hyperbolic = Execution(replace(CFG, execution_noise_deg=1.5, practice_walks=150.0,
                                   practice_exponent=1.0))
    earned = Execution(replace(CFG, execution_noise_deg=1.5, practice_walks=150.0,
                               practice_exponent=2.0))
    assert earned.noise_deg(150) == pytest.approx(0.75) == hyperbolic.noise_deg(150)
    # Still above 90 % of the first error after 40 walks (the hyperbola: 79 %) ...
    assert earned.noise_deg(40) > 0.9 * 1.5 > hyperbolic.noise_deg(40)
    # ... and a fifth of it after 300 (the hyperbola: a third).
    assert earned.noise_deg(300) == pytest.approx(0.3)
    assert hyperbolic.noise_deg(300) == pytest.approx(0.5)


def test_the_stepping_prior_makes_the_cycle_the_likely_next_posture_from_every_posture():
    learner = WalkingLearner(replace(CFG, stepping_prior=20.0, temperature=2.0))
    for state in range(len(POSTURE_NAMES)):
        row = learner.q.values[state]
        assert row[(state + 1) % 6] == pytest.approx(CFG.initial_q + 20.0)
        assert np.isneginf(row[state])
        others = [a for a in range(6) if a not in (state, (state + 1) % 6)]
        assert np.all(row[others] == CFG.initial_q)
    chosen = [learner.choose(5) for _ in range(200)]
    assert chosen.count(0) >= 195  # P6 -> P1 (probability e^10 / (e^10 + 4))
    blank = WalkingLearner(replace(CFG, stepping_prior=0.0))
    assert np.all(blank.q.values[~np.eye(6, dtype=bool)] == CFG.initial_q)


def test_young_legs_are_executed_exactly_and_gain_no_practice():
    learner = WalkingLearner(replace(CFG, mature=False, execution_noise_deg=2.0))
    for posture in range(len(POSTURE_NAMES)):
        np.testing.assert_array_equal(learner.execution.executed(posture),
                                      CFG.postures_rad()[posture])
    learner.execution.finish_episode()
    assert learner.execution.practice == 0
    learner.reconfigure(replace(learner.config, mature=True))  # the walking onset
    error = np.degrees(learner.execution.executed(0) - CFG.postures_rad()[0])
    assert np.all(error != 0.0) and np.all(np.abs(error) < 5 * 2.0)
    learner.execution.finish_episode()
    assert learner.execution.practice == 1


def test_mature_execution_errors_are_seeded_and_leave_the_choices_stream_alone():
    def draws(noise):
        learner = WalkingLearner(replace(CFG, seed=7, execution_noise_deg=noise))
        errors, choices = [], []
        for posture in range(40):
            target = CFG.postures_rad()[posture % 6]
            errors.append(learner.execution.executed(posture % 6) - target)
            choices.append(learner.choose(posture % 6))
        return np.array(errors), choices
    errors_a, choices_a = draws(1.3)
    errors_b, choices_b = draws(1.3)
    exact, choices_exact = draws(0.0)
    np.testing.assert_array_equal(errors_a, errors_b)
    assert choices_a == choices_b == choices_exact
    assert not np.any(exact)
    # The errors' spread is the configured one (40 x 8 draws).
    assert np.degrees(errors_a).std() == pytest.approx(1.3, rel=0.15)
