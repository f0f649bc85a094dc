"""Softmax invariants, the TD update against hand-computed errors, Q's closed-form limit."""

from hypothesis import given, strategies as st
import numpy as np
import pytest

from neony_ros.model.decision import DecisionConfig, DecisionModule, distance_state, OPTIONS
from neony_ros.model.learning import choose, QTable, softmax, steady_state_q, temperature
from neony_ros.names import Outcome

q_vectors = st.lists(st.floats(min_value=-1e3, max_value=1e3), min_size=1, max_size=8)
taus = st.floats(min_value=1e-3, max_value=1e3)


@given(q=q_vectors, tau=taus)
def test_softmax_is_a_distribution(q, tau):
    p = softmax(np.array(q), tau)
    assert np.all(p >= 0.0)
    assert p.sum() == pytest.approx(1.0)


@given(q=q_vectors, tau=taus, shift=st.floats(min_value=-1e4, max_value=1e4))
def test_softmax_is_shift_invariant(q, tau, shift):
    np.testing.assert_allclose(softmax(np.array(q), tau), softmax(np.array(q) + shift, tau),
                               atol=1e-9)


def test_softmax_matches_the_textbook_formula_where_that_does_not_overflow():
    q, tau = np.array([1.0, 2.0, 0.5]), 0.7
    naive = np.exp(q / tau) / np.exp(q / tau).sum()
    np.testing.assert_allclose(softmax(q, tau), naive)


def test_softmax_becomes_greedy_as_temperature_falls():
    q = np.array([1.0, 3.0, 2.9])
    assert softmax(q, 1e-3)[1] == pytest.approx(1.0)
    np.testing.assert_allclose(softmax(q, 1e6), np.full(3, 1 / 3), atol=1e-5)


def test_softmax_refuses_a_non_positive_temperature():
    with pytest.raises(ValueError, match='temperature'):
        softmax(np.zeros(3), 0.0)


def test_temperature_grows_with_frustration():
    assert temperature(0.0, 1.0, 20.0) == 1.0
    assert temperature(0.5, 1.0, 20.0) == 11.0


def test_choice_frequencies_follow_softmax():
    rng = np.random.default_rng(3)
    q = np.array([0.0, 1.0, 2.0])
    draws = np.bincount([choose(q, 1.0, rng) for _ in range(20000)], minlength=3) / 20000
    np.testing.assert_allclose(draws, softmax(q, 1.0), atol=0.015)


def test_q_update_applies_the_hand_computed_td_error():
    table = QTable(2, 3)
    table.values[0, 1] = 10.0
    table.values[1] = [4.0, 7.0, -2.0]
    delta = table.update(0, 1, reward=-3.0, alpha=0.5, gamma=0.9, next_state=1)
    assert delta == pytest.approx(-3.0 + 0.9 * 7.0 - 10.0)  # = -6.7
    assert table.values[0, 1] == pytest.approx(10.0 + 0.5 * -6.7)


def test_q_update_at_a_terminal_step_uses_the_reward_alone():
    table = QTable(1, 1, initial=5.0)
    assert table.update(0, 0, 60.0, alpha=0.1) == pytest.approx(55.0)
    assert table.values[0, 0] == pytest.approx(10.5)


def test_negative_errors_use_their_own_learning_rate():
    table = QTable(1, 1, initial=5.0)
    table.update(0, 0, -30.0, alpha=0.1, alpha_negative=0.0)
    assert table.values[0, 0] == 5.0


def test_closed_form_steady_state():
    assert steady_state_q(0.5, 60, -30, 0.1, 0.1) == pytest.approx(90 * 0.5 - 30)
    assert steady_state_q(0.2, 60, -30, 0.1, 0.0) == pytest.approx(60.0)


@pytest.mark.parametrize('p', [0.2, 0.5, 0.8])
@pytest.mark.parametrize('elated', [False, True])
def test_repeated_option_converges_to_the_closed_form(p, elated):
    rng = np.random.default_rng(11)
    module = DecisionModule(DecisionConfig(learning_rate=0.05))
    trace = []
    for _ in range(6000):
        success = rng.random() < p
        module.learn(0, 'reach', module.outcome_of('reach', success), elated)
        trace.append(module.q.values[0, 0])
    expected = steady_state_q(p, 60, -30, 0.05, 0.0 if elated else 0.05)
    assert np.mean(trace[2000:]) == pytest.approx(expected, abs=1.5)


def test_distance_states_follow_the_bin_edges():
    edges = DecisionConfig().distance_bin_edges_m
    assert [distance_state(d, edges) for d in (0.0, 0.17, 0.2, 0.25, 0.3, 0.5)] == \
        [0, 1, 2, 3, 4, 5]
    with pytest.raises(ValueError, match='distance'):
        distance_state(float('nan'), edges)


def test_none_gets_its_own_reward_and_outcome():
    module = DecisionModule()
    assert module.outcome_of('none', None) == Outcome.NONE
    assert module.reward('none', Outcome.NONE) == 0.0
    assert module.reward('walk', Outcome.FAILURE) == -30.0


def test_interest_raises_reach_once_in_a_state_never_met():
    module = DecisionModule(DecisionConfig(interest=20.0))
    far = module.state_of(0.30)
    module.choose(far, 0.0)
    assert module.q.values[far].tolist() == [20.0, 0.0, 0.0]
    module.learn(far, 'reach', Outcome.FAILURE, elated=False)
    module.choose(far, 0.0)  # met before: no second raise
    alpha = module.config.learning_rate
    assert module.q.values[far, 0] == pytest.approx(20.0 + alpha * (-30.0 - 20.0))
    assert module.q.values[module.state_of(0.10)].tolist() == [0.0, 0.0, 0.0]


def test_at_the_default_learning_rate_one_failed_reach_makes_none_better_unless_elated():
    # Fig. 2's non-walkers stop after one failure; elated walkers keep reaching.
    for elated, reach_wins in ((False, False), (True, True)):
        module = DecisionModule(DecisionConfig(interest=20.0))
        far = module.state_of(0.30)
        module.meet(far)
        module.learn(far, 'reach', Outcome.FAILURE, elated=elated)
        reach, _, none = module.q.values[far]
        assert bool(reach > none) == reach_wins, (elated, module.q.values[far])
    slow = DecisionModule(DecisionConfig(interest=20.0, learning_rate=0.1))  # the old default
    slow.meet(far)
    slow.learn(far, 'reach', Outcome.FAILURE, elated=False)
    assert slow.q.values[far, 0] > slow.q.values[far, 2]


def test_interest_zero_gives_the_choices_of_plain_softmax():
    module = DecisionModule(DecisionConfig(seed=3))
    rng = np.random.default_rng(3)
    for k in range(200):
        state = k % 6
        expected = OPTIONS[choose(module.q.values[state], module.temperature(0.2), rng)]
        option = module.choose(state, 0.2)
        assert option == expected
        module.learn(state, option, Outcome.SUCCESS if k % 3 else Outcome.FAILURE, False)


def test_an_interested_first_choice_is_mostly_a_reach():
    picks = [DecisionModule(DecisionConfig(seed=s, interest=20.0)).choose(4, 0.0)
             for s in range(200)]
    assert picks.count('reach') > 190
    plain = [DecisionModule(DecisionConfig(seed=s)).choose(4, 0.0) for s in range(200)]
    assert 40 < plain.count('reach') < 95
