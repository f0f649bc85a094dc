"""The affect model: the integrator against its analytic solution, elation, sense of control."""

import math

from hypothesis import given, strategies as st
import pytest

from neony_ros.model.affect import Affect, AffectConfig, leaky_step, Outcome, sense_of_control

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


def _elated_after(outcomes, **config):
    affect = Affect(AffectConfig(elation_mode='dynamic', **config))
    trace = []
    for outcome in outcomes:
        affect.update(outcome)
        trace.append(affect.elated)
    return trace


def test_dynamic_elation_follows_a_sudden_drop_after_a_frustrated_spell():
    spell = [Outcome.FAILURE] * 8
    trace = _elated_after(spell + [Outcome.SUCCESS] + [Outcome.NONE] * 30,
                          duration_trials=20)
    assert not any(trace[:8])
    assert all(trace[8:28])  # elated for duration_trials outcomes after the drop
    assert not any(trace[28:])


def test_dynamic_elation_needs_a_long_enough_spell():
    short = [Outcome.FAILURE] * 2 + [Outcome.SUCCESS] * 5
    assert not any(_elated_after(short, spell_trials=5))
    assert any(_elated_after(short, spell_trials=2))


def test_dynamic_elation_needs_a_sudden_drop():
    # A slow leak (small dt) lets frustration ebb below the threshold without a big step.
    trace = _elated_after([Outcome.FAILURE] * 60 + [Outcome.NONE] * 60, dt=0.1, drop=0.4,
                          input_none=0.0)
    assert not any(trace)
