"""The decision module (top of the paper's Fig. 5): which sub-module to use for the object.

State: the distance to the object, discretised into 6 states by 5 bin edges (metres).
Options: ``reach``, ``walk`` (then reach), ``none`` (no response). Reward: ``reward_success``
when the chosen action succeeds, ``reward_failure`` when it fails, ``reward_none`` for ``none``.
Each trial is a one-step episode, so the update is the paper's eq. 3, ``Q <- Q + alpha*delta``
with ``delta = R - Q``. While elated, negative prediction errors are not learned.

Interest (``interest``): the paper explains why 12-month-olds reach for a far ball at all by a
heightened interest in distal objects (its Sec. II, after Zelazo). It is modelled as an
optimistic value: the first time the robot meets an object in a distance state, ``reach`` in
that state is raised by ``interest`` above what it holds (``initial_q`` in a state never met),
and learning takes it from there. Only ``reach``: the infant study scored reaching movements,
and a seated infant's urge to approach is the reach. With ``interest`` 0 nothing changes.
"""

from dataclasses import dataclass
from typing import Optional

import numpy as np

from neony_ros.model.learning import choose, QTable, temperature
from neony_ros.names import OPTIONS, Outcome, SEED_MAX
from neony_ros.params import param

N_DISTANCE_STATES = 6


@dataclass(frozen=True)
class DecisionConfig:
    """Parameters of the decision module; ``config/neony.yaml`` mirrors these defaults."""

    seed: int = param(0, 'Seed of the random generator that draws the softmax choices.',
                      low=0, high=SEED_MAX, read_only=True)
    learning_rate: float = param(
        0.5, 'Learning rate alpha of Q <- Q + alpha*delta (0.1 before 2026-12-23: with 0.5 one '
        'failed reach is enough to stop, as the non-walking infants did; docs/mechanism.md).',
        low=0.0, high=1.0)
    reward_success: float = param(60.0, 'Reward R when the chosen option succeeds (paper: 60).',
                                  low=-1000.0, high=1000.0)
    reward_failure: float = param(-30.0, 'Reward R when the chosen option fails (paper: -30).',
                                  low=-1000.0, high=1000.0)
    reward_none: float = param(0.0, "Reward R for the 'none' (no response) option.",
                               low=-1000.0, high=1000.0)
    initial_q: float = param(0.0, 'Initial value of every Q(state, option).',
                             low=-1000.0, high=1000.0, read_only=True)
    tau_min: float = param(
        1.0, 'Softmax temperature floor: tau = tau_min + tau_gain * frustration.',
        low=1e-3, high=1e4)
    tau_gain: float = param(
        8.0, 'Softmax temperature per unit of frustration: tau = tau_min + tau_gain * f (4 '
        'until 2026-12-25: the temperature at most 5, where an option valued -25 is chosen '
        '0.7 % of the time; 20 before 2026-12-18; docs/mechanism.md).', low=0.0, high=1e4)
    interest: float = param(
        0.0, "Interest in an object met in a distance state for the first time (the paper's "
        "heightened interest in distal objects): 'reach' in that state is raised by this much "
        'at the first meeting, then learned from; 0 = no interest term.',
        low=0.0, high=1000.0)
    distance_bin_edges_m: tuple = param(
        [0.16, 0.20, 0.24, 0.28, 0.32],
        'Edges (m) splitting the torso-object distance into 6 decision states; state i is '
        'edges[i-1] <= d < edges[i].', low=0.0, high=100.0, length=N_DISTANCE_STATES - 1,
        increasing=True)
    module_timeout_s: float = param(
        30.0, 'Wall-clock limit (s) for a module service (/reaching/reach, /walking/walk) to '
        'appear and answer; past it the trial fails.', low=0.001, high=3600.0)
    input_timeout_s: float = param(
        5.0, 'Wall-clock limit (s) to wait for a first /object/distance and for the affect '
        "node's update from the previous trial; past it the trial is refused.",
        low=0.001, high=3600.0)


def distance_state(distance_m: float, edges: tuple) -> int:
    """Return the index (0..len(edges)) of the distance bin that contains ``distance_m``."""
    if not np.isfinite(distance_m) or distance_m < 0.0:
        raise ValueError(f'object distance must be a finite non-negative number of metres, '
                         f'got {distance_m!r}.')
    return int(np.searchsorted(np.asarray(edges), distance_m, side='right'))


class DecisionModule:
    """Softmax choice over Q(distance state, option) and its learning rule."""

    def __init__(self, config: DecisionConfig = DecisionConfig()):
        self.config = config
        self.q = QTable(N_DISTANCE_STATES, len(OPTIONS), config.initial_q)
        self.rng = np.random.default_rng(config.seed)
        self.met = np.zeros(N_DISTANCE_STATES, dtype=bool)  # states an object was met in

    def reconfigure(self, config: DecisionConfig) -> None:
        """Apply new run-time parameters; Q-values and the random generator are kept."""
        self.config = config

    def state_of(self, distance_m: float) -> int:
        """Discretise a distance with the configured bin edges."""
        return distance_state(distance_m, self.config.distance_bin_edges_m)

    def temperature(self, frustration: float) -> float:
        """Softmax temperature for the given frustration."""
        return temperature(frustration, self.config.tau_min, self.config.tau_gain)

    def meet(self, state: int) -> None:
        """Note an object in ``state``; the first time, add ``interest`` to its reach."""
        if not self.met[state]:
            self.met[state] = True
            self.q.values[state, OPTIONS.index('reach')] += self.config.interest

    def choose(self, state: int, frustration: float) -> str:
        """Pick an option for ``state`` by softmax at the frustration's temperature.

        Meeting the object comes first (see :meth:`meet`), so interest shapes the first choice.
        """
        self.meet(state)
        return OPTIONS[choose(self.q.values[state], self.temperature(frustration), self.rng)]

    def reward(self, option: str, outcome: Outcome) -> float:
        """Reward for an option's outcome."""
        if option == 'none':
            return self.config.reward_none
        return self.config.reward_success if outcome == Outcome.SUCCESS \
            else self.config.reward_failure

    def learn(self, state: int, option: str, outcome: Outcome, elated: bool) -> float:
        """Update Q for one trial; while elated negative errors are ignored. Return the reward."""
        r = self.reward(option, outcome)
        alpha = self.config.learning_rate
        self.q.update(state, OPTIONS.index(option), r, alpha=alpha,
                      alpha_negative=0.0 if elated else alpha)
        return r

    @staticmethod
    def outcome_of(option: str, success: Optional[bool]) -> Outcome:
        """Outcome of a finished trial: ``none`` is no response, else success or failure."""
        if option == 'none':
            return Outcome.NONE
        return Outcome.SUCCESS if success else Outcome.FAILURE
