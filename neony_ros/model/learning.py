"""Tabular Q-learning and softmax action selection (the paper's eqs. 2 and 3).

Both the decision module and the walking module use :class:`QTable`. The update is the
paper's ``V <- V + alpha * delta`` with the temporal-difference error

    delta = r + gamma * max_b Q(s', b) - Q(s, a)      (gamma * max term dropped at a terminal)

and a separate learning rate for negative errors, so that "ignoring the negative outcomes"
(elation) is simply ``alpha_negative = 0``. With one-step trials (gamma = 0) an option chosen
repeatedly with success probability p converges where the expected update vanishes::

    Q* = (R+ * a+ * p + R- * a- * (1 - p)) / (a+ * p + a- * (1 - p))

which is ``90 p - 30`` for R+ = 60, R- = -30 and a+ = a-, and ``60`` when a- = 0.
"""

from typing import Optional

import numpy as np


def softmax(q: np.ndarray, tau: float) -> np.ndarray:
    """Return ``exp(q / tau) / sum(exp(q / tau))``, max-shifted so it never overflows."""
    if not tau > 0.0:
        raise ValueError(f'softmax temperature must be > 0, got {tau!r}.')
    z = (np.asarray(q, dtype=float) - np.max(q)) / tau
    e = np.exp(z)
    return e / e.sum()


def temperature(frustration: float, tau_min: float, gain: float) -> float:
    """Return the softmax temperature ``tau_min + gain * f``: frustration drives exploration."""
    return tau_min + gain * max(frustration, 0.0)


def choose(q: np.ndarray, tau: float, rng: np.random.Generator) -> int:
    """Draw an action index from the softmax over ``q`` at temperature ``tau``."""
    p = softmax(q, tau)
    return int(rng.choice(len(p), p=p))


def td_error(q_sa: float, reward: float, gamma: float = 0.0,
             next_max: Optional[float] = None) -> float:
    """Return ``r + gamma * next_max - Q(s, a)``; ``next_max=None`` marks a terminal step."""
    target = reward if next_max is None else reward + gamma * next_max
    return target - q_sa


def steady_state_q(p: float, reward_success: float, reward_failure: float,
                   alpha_positive: float, alpha_negative: float) -> float:
    """Closed-form fixed point of one option chosen repeatedly with success probability p."""
    w_pos = alpha_positive * p
    w_neg = alpha_negative * (1.0 - p)
    return (reward_success * w_pos + reward_failure * w_neg) / (w_pos + w_neg)


class QTable:
    """A states x actions table of action values with the asymmetric TD update."""

    def __init__(self, n_states: int, n_actions: int, initial: float = 0.0):
        if n_states < 1 or n_actions < 1:
            raise ValueError(
                f'a Q-table needs at least one state and one action, got {n_states}x{n_actions}.')
        self.values = np.full((n_states, n_actions), float(initial))

    @property
    def shape(self) -> tuple:
        """(states, actions)."""
        return self.values.shape

    def update(self, state: int, action: int, reward: float, *, alpha: float,
               alpha_negative: Optional[float] = None, gamma: float = 0.0,
               next_state: Optional[int] = None) -> float:
        """Apply one TD update and return the TD error ``delta`` (before any scaling).

        ``alpha_negative`` (default: ``alpha``) is the learning rate used when delta < 0;
        ``next_state=None`` means the step ended the episode.
        """
        next_max = None if next_state is None else float(np.max(self.values[next_state]))
        delta = td_error(float(self.values[state, action]), reward, gamma, next_max)
        rate = alpha if delta >= 0.0 or alpha_negative is None else alpha_negative
        self.values[state, action] += rate * delta
        return delta
