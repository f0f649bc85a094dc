"""A run's trials rebuilt from its messages: :class:`RunData` (pure: numpy, no rclpy).

The launcher feeds it live messages while a run goes on, the report the messages of a
finished run's bag; :mod:`neony_ros.report` turns it into figures and tables.
"""

import math
from typing import Dict, List, Optional

import numpy as np

from neony_ros import names
from neony_ros.names import OPTIONS, OUTCOME_FAILURE, OUTCOME_NONE, OUTCOME_SUCCESS

# Where each value sits in its array message.
_TRIAL_EPOCH = names.EXPERIMENT_TRIAL_FIELDS.index('epoch')
_OUTCOME_TRIAL = names.OUTCOME_FIELDS.index('trial')
_OUTCOME_CODE = names.OUTCOME_FIELDS.index('outcome')
_OUTCOME_STATE = names.OUTCOME_FIELDS.index('state')
_AFFECT_TRIAL = names.AFFECT_STATE_FIELDS.index('trial')
_AFFECT_FRUSTRATION = names.AFFECT_STATE_FIELDS.index('frustration')
_AFFECT_ELATION = names.AFFECT_STATE_FIELDS.index('elation')

class RunData:
    """One run's trials, rebuilt from its messages in the order each topic was published.

    Topics are matched by their own indices, never by arrival order across topics (a bag
    orders messages by log time, and many share one sim-time instant): the k-th
    ``/decision/choice`` is the choice of the trial ``[k, outcome]`` on ``/decision/outcome``
    (the decision node publishes both per trial, in that order), ``/affect/state`` carries the
    trial it follows, and the k-th ``/experiment/trial`` is the k-th trial the experimenter ran.
    """

    def __init__(self, name: str = '', seed: Optional[int] = None):
        self.name, self.seed = name, seed
        self.protocol: Optional[str] = None
        self.condition: Optional[str] = None
        self.epoch = 0
        self.epochs_started: List[int] = []
        self.trial_tags: List[list] = []   # /experiment/trial data: [epoch, trial]
        self.choices: List[str] = []
        self.outcomes: Dict[int, int] = {}
        self.affect: Dict[int, tuple] = {}  # trial -> (frustration, elated)
        self.states: Dict[int, int] = {}  # trial -> decision state (bags before 2026-12-23: none)
        self.q_history: List[np.ndarray] = []  # every /decision/q_values, in order
        self.q_labels: List[str] = []
        self.reach_rates: Optional[np.ndarray] = None  # infant: percent, distance x time
        self.reach_distances_cm: List[int] = []
        self.done_value: Optional[bool] = None  # /experiment/done: True done, False aborted
        self.end_ns = 0

    def add(self, topic: str, msg, t_ns: int = 0) -> None:
        """Take one message of a run (any topic; those not used are ignored)."""
        self.end_ns = max(self.end_ns, int(t_ns))
        if topic == names.EXPERIMENT_PROTOCOL:
            self.protocol = msg.data
        elif topic == names.EXPERIMENT_CONDITION:
            self.condition = msg.data
        elif topic == names.EXPERIMENT_EPOCH:
            self.epoch = int(msg.data)
            self.epochs_started.append(self.epoch)
        elif topic == names.EXPERIMENT_TRIAL:
            self.trial_tags.append([int(v) for v in msg.data])
            self.epoch = max(self.epoch, int(msg.data[_TRIAL_EPOCH]))
        elif topic == names.EXPERIMENT_DONE:
            self.done_value = bool(msg.data)
        elif topic == names.CHOICE:
            self.choices.append(msg.data)
        elif topic == names.OUTCOME:
            self.outcomes[int(msg.data[_OUTCOME_TRIAL])] = int(msg.data[_OUTCOME_CODE])
            if len(msg.data) > _OUTCOME_STATE:
                self.states[int(msg.data[_OUTCOME_TRIAL])] = int(msg.data[_OUTCOME_STATE])
        elif topic == names.AFFECT_STATE:
            self.affect[int(msg.data[_AFFECT_TRIAL])] = (float(msg.data[_AFFECT_FRUSTRATION]),
                                                   bool(msg.data[_AFFECT_ELATION]))
        elif topic == names.Q_VALUES:
            dims = [d.size for d in msg.layout.dim] or [len(msg.data)]
            self.q_history.append(np.asarray(msg.data, dtype=float).reshape(dims))
            if len(msg.layout.dim) > 1:
                self.q_labels = [d.label for d in msg.layout.dim]
        elif topic == names.EXPERIMENT_REACH_RATES:
            dims = [d.size for d in msg.layout.dim]
            self.reach_rates = np.asarray(msg.data, dtype=float).reshape(dims)
            label = msg.layout.dim[0].label if msg.layout.dim else ''
            if ':' in label:
                self.reach_distances_cm = [int(v) for v in label.split(':', 1)[1].split(',')]

    @property
    def done(self) -> bool:
        """Whether the experimenter said the run is complete."""
        return self.done_value is True

    def consistent(self) -> bool:
        """Whether every topic has caught up: protocol seen, each tagged trial decided."""
        n = len(self.trial_tags)
        return (self.protocol is not None and self.condition is not None
                and len(self.choices) == n and len(self.outcomes) == n
                and (n == 0 or n in self.affect))

    # -- the trials ---------------------------------------------------------------------------

    @property
    def n_trials(self) -> int:
        """Trials with a choice (the decision node answered)."""
        return len(self.choices)

    def trial_epochs(self) -> np.ndarray:
        """Return the epoch of each decided trial (from the experimenter's tags, in order)."""
        n = min(self.n_trials, len(self.trial_tags))
        return np.array([self.trial_tags[k][0] for k in range(n)], dtype=int)

    def trial_outcomes(self) -> np.ndarray:
        """Outcome of trial 1..n (-1 failure, 0 none, 1 success); a missing one is 0."""
        return np.array([self.outcomes.get(k + 1, 0) for k in range(self.n_trials)], dtype=int)

    def frustration(self) -> np.ndarray:
        """Frustration after each trial (NaN where the affect update was not seen)."""
        return np.array([self.affect.get(k + 1, (math.nan, False))[0]
                         for k in range(self.n_trials)])

    def elated(self) -> np.ndarray:
        """Whether the robot was elated after each trial."""
        return np.array([self.affect.get(k + 1, (0.0, False))[1] for k in range(self.n_trials)],
                        dtype=float)

    @property
    def q_values(self) -> Optional[np.ndarray]:
        """The last Q-values published (None: none recorded)."""
        return self.q_history[-1] if self.q_history else None

    def q_after(self, trial: int) -> Optional[np.ndarray]:
        """Q-values after trial ``trial`` (0: before the first), None if not recorded.

        The decision node publishes its Q once at start and once after every trial; the bag may
        lack the first, so the messages are counted from the last (after trial n).
        """
        k = len(self.q_history) - 1 - (self.n_trials - trial)
        return self.q_history[k] if 0 <= k < len(self.q_history) else None

    def choice_shares(self, epochs: int) -> np.ndarray:
        """[epochs, 3] share of reach, walk, none among each epoch's trials (NaN: no trial)."""
        shares = np.full((epochs, len(OPTIONS)), math.nan)
        tags = self.trial_epochs()
        for e in range(1, epochs + 1):
            picked = [self.choices[k] for k in np.flatnonzero(tags == e)]
            if picked:
                shares[e - 1] = [picked.count(o) / len(picked) for o in OPTIONS]
        return shares

    def walking_success(self, epochs: int) -> np.ndarray:
        """Per epoch: the share of walk trials that succeeded (NaN: no walk that epoch)."""
        rate = np.full(epochs, math.nan)
        tags, outcomes = self.trial_epochs(), self.trial_outcomes()
        for e in range(1, epochs + 1):
            walks = [k for k in np.flatnonzero(tags == e) if self.choices[k] == 'walk']
            if walks:
                rate[e - 1] = float(np.mean([outcomes[k] == OUTCOME_SUCCESS for k in walks]))
        return rate

    def summary(self) -> dict:
        """Choices per epoch, outcomes and walking success: the run's summary.json body."""
        epochs = max([0, *self.epochs_started, *self.trial_epochs().tolist()])
        tags, outcomes = self.trial_epochs(), self.trial_outcomes()
        per_epoch = []
        for e in range(1, epochs + 1):
            idx = np.flatnonzero(tags == e)
            picked = [self.choices[k] for k in idx]
            walks = [k for k in idx if self.choices[k] == 'walk']
            per_epoch.append({
                'epoch': e,
                'choices': {o: picked.count(o) for o in OPTIONS},
                'successes': int(sum(outcomes[k] == OUTCOME_SUCCESS for k in idx)),
                'failures': int(sum(outcomes[k] == OUTCOME_FAILURE for k in idx)),
                'walks': len(walks),
                'walk_successes': int(sum(outcomes[k] == OUTCOME_SUCCESS for k in walks)),
            })
        return {
            'protocol_seen': self.protocol, 'condition_seen': self.condition,
            'done': self.done, 'epochs_run': epochs, 'trials': self.n_trials,
            'choices': {o: self.choices.count(o) for o in OPTIONS},
            'outcomes': {'success': int(np.sum(outcomes == OUTCOME_SUCCESS)),
                         'failure': int(np.sum(outcomes == OUTCOME_FAILURE)),
                         'none': int(np.sum(outcomes == OUTCOME_NONE))},
            'per_epoch': per_epoch,
            'q_values_end': None if self.q_values is None else self.q_values.tolist(),
        }
