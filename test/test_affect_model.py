"""The affect model: the integrator against its analytic solution, elation, sense of control."""

import math

from hypothesis import given, strategies as st
import pytest

from neony_ros.model.affect import Affect, AffectConfig, leaky_step, sense_of_control
from neony_ros.names import Outcome

rates = st.floats(min_value=0.01, max_value=10.0)
steps = st.floats(min_value=0.01, max_value=5.0)
levels = st.floats(min_value=0.0, max_value=50.0)


@given(f0=levels, a_o=levels, leak=rates, dt=steps, n=st.integers(1, 30))
def test_integrator_matches_analytic_solution_of_constant_input(f0, a_o, leak, dt, n):
    f = f0
    for _ in range(n):
        f = leaky_step(f, a_o, leak, dt)
    t = n * dt
    exact = a_o / leak + (f0 - a_o / leak) * math.exp(-leak * t)
    assert f == pytest.approx(exact, rel=1e-9, abs=1e-9)


@given(f0=levels, a_o=levels, leak=rates, dt=steps)
def test_integrator_stays_between_start_and_steady_state(f0, a_o, leak, dt):
    f = leaky_step(f0, a_o, leak, dt)
    lo, hi = sorted((f0, a_o / leak))
    assert lo - 1e-12 <= f <= hi + 1e-12


def test_integrator_without_leak_accumulates():
    assert leaky_step(0.5, 2.0, 0.0, 0.25) == pytest.approx(1.0)


def test_frustration_rises_under_failure_and_decays_under_success():
    affect = Affect(AffectConfig())
    rising = [affect.update(Outcome.FAILURE) for _ in range(10)]
    assert all(b > a for a, b in zip(rising, rising[1:]))
    assert rising[-1] == pytest.approx(1.0, abs=1e-3)  # steady state A_o / L
    falling = [affect.update(Outcome.SUCCESS) for _ in range(10)]
    assert all(b < a for a, b in zip(falling, falling[1:]))
    assert falling[-1] < 1e-3


def test_no_response_input_is_configuration():
    assert Affect(AffectConfig(input_none=0.0)).update(Outcome.NONE) == 0.0
    # The default: an object the robot wants and does not get frustrates like a failure.
    assert Affect(AffectConfig()).update(Outcome.NONE) == \
        Affect(AffectConfig()).update(Outcome.FAILURE) > 0.0


@given(f=st.floats(min_value=0.0, max_value=1e6), g=st.floats(min_value=0.0, max_value=1e6))
def test_sense_of_control_falls_as_frustration_rises(f, g):
    assert 0.0 < sense_of_control(f) <= 1.0
    if f < g:
        assert sense_of_control(f) >= sense_of_control(g)


def test_elation_modes_off_and_on_override_the_detector():
    assert not Affect(AffectConfig(elation_mode='off')).elated
    assert Affect(AffectConfig(elation_mode='on')).elated


FAR, CLOSE = 5, 0  # decision states of the far and the close object


def _elated_after(outcomes, mode='dynamic', **config):
    """Elated after each (outcome, state) update; a bare outcome is in the far state."""
    affect = Affect(AffectConfig(elation_mode=mode, **config))
    trace = []
    for item in outcomes:
        outcome, state = item if isinstance(item, tuple) else (item, FAR)
        affect.update(outcome, state)
        trace.append(affect.elated)
    return trace


def test_a_far_success_after_a_prolonged_spell_elates_for_exactly_duration_trials():
    spell = [Outcome.FAILURE] * 12
    trace = _elated_after(spell + [Outcome.SUCCESS] + [Outcome.NONE] * 30, spell_trials=10,
                          duration_trials=20)
    assert not any(trace[:12])  # frustration alone is not elation
    assert all(trace[12:32])  # the success and the next 19 outcomes: 20 in all
    assert not any(trace[32:])  # temporary: the later "none" spell is never overcome


def test_a_close_success_during_far_failures_never_triggers_dynamic_elation():
    # Before the walking onset: far failures and "none", then the close object is reached.
    spell = [(Outcome.FAILURE, FAR)] * 6 + [(Outcome.NONE, FAR)] * 5 + [(Outcome.NONE, CLOSE)]
    for close_success in ([(Outcome.SUCCESS, CLOSE)], [(Outcome.SUCCESS, CLOSE)] * 5):
        assert not any(_elated_after(spell + close_success + spell + close_success,
                                     spell_trials=10))


def test_the_old_detector_any_spell_is_triggered_by_a_close_success():
    spell = [(Outcome.FAILURE, FAR)] * 3
    trace = _elated_after(spell + [(Outcome.SUCCESS, CLOSE)] + [(Outcome.NONE, FAR)] * 5,
                          mode='any_spell', spell_trials=2, duration_trials=4)
    assert trace == [False] * 3 + [True] * 4 + [False] * 2


def test_dynamic_elation_needs_a_prolonged_spell():
    short = [Outcome.FAILURE] * 9 + [Outcome.SUCCESS]
    assert not any(_elated_after(short, spell_trials=10))
    assert _elated_after([Outcome.FAILURE] + short, spell_trials=10)[-1]


def test_a_new_prolonged_spell_overcome_renews_elation():
    cycle = [Outcome.FAILURE] * 10 + [Outcome.SUCCESS]
    trace = _elated_after(cycle + cycle + [Outcome.NONE] * 20, spell_trials=10,
                          duration_trials=15)
    # elated at 10..24 from the first success, renewed at 21 (the second): to 35
    assert trace.index(True) == 10 and trace[21:36] == [True] * 15 and not trace[36]


def test_only_a_state_the_spell_failed_in_counts_not_one_it_said_none_in():
    spell = [(Outcome.FAILURE, FAR)] * 12 + [(Outcome.NONE, FAR)] * 3
    assert _elated_after(spell + [(Outcome.SUCCESS, FAR)], spell_trials=10)[-1]
    only_none = [(Outcome.NONE, FAR)] * 15 + [(Outcome.SUCCESS, FAR)]
    assert not any(_elated_after(only_none, spell_trials=10))


def test_dynamic_elation_needs_a_sudden_drop():
    # A slow leak (small dt) lets frustration ebb below the threshold without a big step.
    trace = _elated_after([Outcome.FAILURE] * 60 + [Outcome.SUCCESS] * 60, dt=0.1, drop=0.4)
    assert not any(trace)


def test_modes_off_and_on_are_not_changed_by_the_detector():
    outcomes = [Outcome.FAILURE] * 12 + [Outcome.SUCCESS] * 3
    assert not any(_elated_after(outcomes, mode='off', spell_trials=10))
    assert all(_elated_after(outcomes, mode='on', spell_trials=10))


def _interleaved(far_outcomes):
    """Return each far outcome followed by a close success (young trials, close and far)."""
    out = []
    for far in far_outcomes:
        out += [(far, FAR), (Outcome.SUCCESS, CLOSE)]
    return out


def test_a_per_object_spell_outlasts_the_close_successes_between_far_failures():
    # Far failures and "none" interleaved with close successes, then the far object is got.
    far = [Outcome.FAILURE] * 3 + [Outcome.NONE] * 8
    outcomes = _interleaved(far)[:-1] + [(Outcome.SUCCESS, FAR)]
    per_object = _elated_after(outcomes, spell_trials=10, spell_scope='per_object')
    assert not any(per_object[:-1]) and per_object[-1]
    # Counted globally, every close success breaks the spell: never prolonged.
    assert not any(_elated_after(outcomes, spell_trials=10, spell_scope='global'))


def test_a_per_object_spell_needs_a_failure_about_that_object_and_its_own_length():
    only_none = _interleaved([Outcome.NONE] * 12)[:-1] + [(Outcome.SUCCESS, FAR)]
    assert not any(_elated_after(only_none, spell_trials=10, spell_scope='per_object'))
    short = _interleaved([Outcome.FAILURE] * 9)[:-1] + [(Outcome.SUCCESS, FAR)]
    assert not any(_elated_after(short, spell_trials=10, spell_scope='per_object'))
    # A close success never triggers it, however long the far spell.
    close = _interleaved([Outcome.FAILURE] * 15)
    assert not any(_elated_after(close, spell_trials=10, spell_scope='per_object'))


def test_a_far_success_ends_its_per_object_spell():
    cycle = _interleaved([Outcome.FAILURE] * 10)[:-1] + [(Outcome.SUCCESS, FAR)]
    trace = _elated_after(cycle + _interleaved([Outcome.FAILURE] * 5)[:-1]
                          + [(Outcome.SUCCESS, FAR)], spell_trials=10, duration_trials=2,
                          spell_scope='per_object')
    assert trace.count(True) == 2  # the first success elates; the second spell is too short
