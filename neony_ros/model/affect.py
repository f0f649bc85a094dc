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

Elation is the paper's "experience of overcoming a prolonged state of frustration that was
caused by an inability to reach for a desired distant object", related to "a sudden decrease
of frustration" (its Sec. IV-B). The ``dynamic`` detector reads that sentence literally. A
*frustrated spell* is a run of consecutive updates that leave ``f >= spell_threshold``; the
detector remembers the decision states of the spell's failures (an action tried on the object
and failed: the "inability"; a "none" frustrates but tried nothing). The robot becomes elated
for the next ``duration_trials`` outcomes when

- a **success** arrives (the object is got),
- in a decision state where one of the spell's failures was (the object whose absence caused
  the spell: a close-object success during far failures never triggers it),
- after a spell of at least ``spell_trials`` updates (prolonged),
- and frustration falls by at least ``drop`` in that one step (sudden).

A new trigger renews the count; nothing else extends it, so elation is temporary.

Where the spell is counted (``spell_scope``): ``global`` counts consecutive frustrated updates
whatever they were about, so one success about another object (a close reach that lets
frustration fall below the threshold) ends it. ``per_object`` keeps one spell per decision
state: the consecutive frustrated outcomes *about that object*, which outcomes about other
objects neither extend nor break; a success about it (or an outcome about it that leaves
frustration below the threshold) ends it. Before the robot protocol's walking onset, where
the close and far objects come in a random order, a global spell is broken by every close
success, while the far object's own spell lasts as long as the far object is not got.
The trigger's other conditions (a failure about the object in the spell, the success about
it, the sudden drop) are the same in both scopes.

Mode ``any_spell`` is this project's earlier detector, kept under a name that says what it
does: error suppression after *any* frustrated spell ended by a one-step drop of at
least ``drop``, whatever the outcome and its state (a close success after far failures
triggers it). It is not the paper's elation (docs/mechanism.md). Modes ``off`` (never elated)
and ``on`` (always elated: the paper's "with elation" condition, set by the experimenter)
override both detectors.
"""

from dataclasses import dataclass
import math
from typing import Dict, Hashable, Optional, Set

from neony_ros.names import Outcome
from neony_ros.params import param

ELATION_MODES = ('off', 'on', 'dynamic', 'any_spell')
SPELL_SCOPES = ('global', 'per_object')
#: The modes whose elation a detector decides.
DETECTED_MODES = ('dynamic', 'any_spell')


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
        "'dynamic' elated once the object whose absence caused a prolonged frustrated spell is "
        "got (the paper's elation), 'any_spell' elated after any frustrated spell ended by a "
        "sudden drop (the detector before 2026-12-23; not the paper's).",
        choices=ELATION_MODES)
    spell_threshold: float = param(
        0.6, 'Detected elation: frustration at or above this counts as a frustrated spell '
        '(a failure or a "none" from rest gives 0.632 at L = dt = 1).',
        low=0.0, high=100.0)
    spell_trials: int = param(
        10, "Detected elation: a spell must last at least this many outcomes to be "
        "'prolonged' (10 = a whole epoch of frustration; 2 before 2026-12-23).",
        low=1, high=100000)
    spell_scope: str = param(
        'per_object', "Detected elation ('dynamic'): where a frustrated spell is counted: "
        "'global' (consecutive frustrated updates about any object) or 'per_object' "
        '(consecutive frustrated outcomes about one object; outcomes about other objects do not '
        "break it; global until 2026-12-25). 'any_spell' always counts globally.",
        choices=SPELL_SCOPES)
    drop: float = param(
        0.4, 'Detected elation: minimum one-step fall of frustration that counts as sudden.',
        low=0.0, high=100.0)
    duration_trials: int = param(
        150, "Detected elation: outcomes it lasts once triggered; 'temporary' (150 = 15 epochs "
        'of 10 trials, against 60 epochs after the onset; 50 until 2026-12-25, 200 before '
        '2026-12-23).',
        low=1, high=100000)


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
        #: How often a detector made the robot elated (a renewal counts again).
        self.triggers = 0
        self._spell = 0
        self._spell_states: Set[Optional[Hashable]] = set()
        #: Per-object spells: frustrated outcomes in a row about each state, and the states
        #: of those spells that hold a failure (spell_scope 'per_object').
        self._object_spells: Dict[Optional[Hashable], int] = {}
        self._object_tried: Set[Optional[Hashable]] = set()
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

    @property
    def per_object(self) -> bool:
        """Whether the detector counts its spells per object (``dynamic`` with ``per_object``)."""
        return self.config.elation_mode == 'dynamic' and self.config.spell_scope == 'per_object'

    def _triggers(self, outcome: Outcome, state, before: float, after: float) -> bool:
        """Whether this update starts (or renews) elation under the configured detector."""
        c = self.config
        if self.per_object:
            return (outcome == Outcome.SUCCESS and before - after >= c.drop
                    and self._object_spells.get(state, 0) >= c.spell_trials
                    and state in self._object_tried)
        if self._spell < c.spell_trials or before - after < c.drop:
            return False
        if c.elation_mode == 'any_spell':
            return after < c.spell_threshold
        return outcome == Outcome.SUCCESS and state in self._spell_states

    def update(self, outcome: Outcome, state: Optional[Hashable] = None) -> float:
        """Integrate one outcome in decision state ``state``; return the new frustration.

        ``state`` says which object the outcome was about (the decision's distance state);
        ``None`` for a caller with one state only. The spell is tracked in every mode, so a
        mode changed at run time finds it as it is; only a detected mode triggers elation,
        which then covers the next ``duration_trials`` outcomes' learning.
        """
        outcome = Outcome(outcome)
        c = self.config
        before = self.frustration
        after = leaky_step(before, self.input_for(outcome), c.leak_rate, c.dt)
        if self._elated_left > 0:
            self._elated_left -= 1
        triggered = (c.elation_mode in DETECTED_MODES
                     and self._triggers(outcome, state, before, after))
        self._count_object_spell(outcome, state, after, triggered)
        if triggered:
            self._elated_left = c.duration_trials
            self.triggers += 1
            self._spell, self._spell_states = 0, set()
        elif after >= c.spell_threshold:
            self._spell += 1
            if outcome == Outcome.FAILURE:
                self._spell_states.add(state)
        else:
            self._spell, self._spell_states = 0, set()
        self.frustration = after
        self.updates += 1
        return after

    def _count_object_spell(self, outcome: Outcome, state, after: float,
                            triggered: bool) -> None:
        """Advance ``state``'s own spell (kept in every mode, as the global one is)."""
        if triggered or outcome == Outcome.SUCCESS or after < self.config.spell_threshold:
            self._object_spells[state] = 0
            self._object_tried.discard(state)
            return
        self._object_spells[state] = self._object_spells.get(state, 0) + 1
        if outcome == Outcome.FAILURE:
            self._object_tried.add(state)

    def reconfigure(self, config: AffectConfig) -> None:
        """Apply new parameters; the frustration level and detector state are kept."""
        self.config = config
