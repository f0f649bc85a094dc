"""Frustration, elation and sense of control (the paper's Sec. IV).

Frustration is the leaky integrator ``df/dt = -L*f + A_o`` (paper eq. 1). It is advanced once
per action outcome by a step ``dt`` with the *exact* solution for an input held constant over
the step::

    f(t + dt) = f(t) * exp(-L*dt) + A_o * (1 - exp(-L*dt)) / L      (L > 0)
    f(t + dt) = f(t) + A_o * dt                                        (L = 0)

The exact step is used rather than Euler because it is stable for any ``L*dt`` (Euler
overshoots and oscillates for ``L*dt > 1``, and the paper's L = 1 with one step per trial sits
right at that edge) and because it matches the analytic solution, which the tests check.

Sense of control falls as frustration rises: ``sense_of_control = 1 / (1 + f)``; it is 1 with
no frustration and tends to 0 as frustration grows (the paper: "frustration and sense of control
are inversely related").

Elation is "a sudden decrease of frustration" after "a prolonged state of frustration". The
dynamic detector counts consecutive updates that leave ``f >= spell_threshold``; when a spell of at
least ``spell_trials`` updates ends with a single drop of at least ``drop`` the robot is elated
for the next ``duration_trials`` outcomes. Modes ``off`` (never elated) and ``on`` (always
elated: the paper's "with elation" condition, set by the experimenter) override the detector.
"""

from dataclasses import dataclass
import math

from neony_ros.names import Outcome  # noqa: F401 (the model's name for it)
from neony_ros.params import param

ELATION_MODES = ('off', 'on', 'dynamic')


@dataclass(frozen=True)
class AffectConfig:
    """Parameters of the affect model; ``config/neony.yaml`` mirrors these defaults."""

    leak_rate: float = param(
        1.0, 'Leak rate L of the frustration integrator df/dt = -L*f + A_o (1/s); paper: 1.',
        low=0.0, high=100.0)
    dt: float = param(
        1.0, 'Integration step per outcome (s): frustration advances by dt once per trial.',
        low=1e-6, high=100.0)
    input_failure: float = param(
        1.0, 'Frustration input A_o for a failed action.', low=0.0, high=100.0)
    input_success: float = param(
        0.0, 'Frustration input A_o for a successful action.', low=0.0, high=100.0)
    input_none: float = param(
        1.0, "Frustration input A_o for the 'none' (no response) option: an object the robot "
        'wants and does not get frustrates like a failure (docs/mechanism.md; 0 before '
        '2026-12-18).', low=0.0, high=100.0)
    elation_mode: str = param(
        'off', "Elation: 'off' never, 'on' elated now (the paper's with-elation condition), "
        "'dynamic' the detector decides.", choices=ELATION_MODES)
    spell_threshold: float = param(
        0.6, 'Dynamic elation: frustration at or above this counts as a frustrated spell.',
        low=0.0, high=100.0)
    spell_trials: int = param(
        2, 'Dynamic elation: minimum length of the frustrated spell (outcomes; 5 before '
        '2026-12-18, docs/mechanism.md).', low=1, high=100000)
    drop: float = param(
        0.4, 'Dynamic elation: minimum one-step fall of frustration that ends a spell in elation.',
        low=0.0, high=100.0)
    duration_trials: int = param(
        200, 'Dynamic elation: how many outcomes elation lasts once triggered (20 before '
        '2026-12-18, docs/mechanism.md).', low=1, high=100000)


def leaky_step(f: float, a_o: float, leak_rate: float, dt: float) -> float:
    """Advance ``df/dt = -L*f + A_o`` by ``dt`` exactly, with ``A_o`` constant over the step."""
    if leak_rate == 0.0:
        return f + a_o * dt
    decay = math.exp(-leak_rate * dt)
    return f * decay + a_o * (1.0 - decay) / leak_rate


def sense_of_control(frustration: float) -> float:
    """Return ``1 / (1 + f)``: 1 without frustration, falling towards 0 as it grows."""
    return 1.0 / (1.0 + max(frustration, 0.0))


class Affect:
    """Frustration integrator plus elation detector, updated once per outcome."""

    def __init__(self, config: AffectConfig = AffectConfig()):
        self.config = config
        self.frustration = 0.0
        self.updates = 0
        self._spell = 0
        self._elated_left = 0

    @property
    def elated(self) -> bool:
        """Whether negative prediction errors are to be ignored now."""
        mode = self.config.elation_mode
        if mode == 'on':
            return True
        if mode == 'off':
            return False
        return self._elated_left > 0

    @property
    def sense_of_control(self) -> float:
        """Sense of control for the current frustration."""
        return sense_of_control(self.frustration)

    def input_for(self, outcome: Outcome) -> float:
        """Map an outcome to its frustration input A_o (configuration, not code)."""
        c = self.config
        return {Outcome.FAILURE: c.input_failure, Outcome.SUCCESS: c.input_success,
                Outcome.NONE: c.input_none}[Outcome(outcome)]

    def update(self, outcome: Outcome) -> float:
        """Integrate one outcome; return the new frustration."""
        c = self.config
        before = self.frustration
        after = leaky_step(before, self.input_for(outcome), c.leak_rate, c.dt)
        if self._elated_left > 0:
            self._elated_left -= 1
        if after >= c.spell_threshold:
            self._spell += 1
        else:
            if self._spell >= c.spell_trials and before - after >= c.drop:
                self._elated_left = c.duration_trials
            self._spell = 0
        self.frustration = after
        self.updates += 1
        return after

    def reconfigure(self, config: AffectConfig) -> None:
        """Apply new parameters; the frustration level and detector state are kept."""
        self.config = config
