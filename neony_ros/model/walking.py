"""The walking module (the paper's Sec. V): Q-learning over which leg posture to go to next.

States and actions are the same 6 predefined postures (8 leg angles each, ``posture_p1_deg``
... ``posture_p6_deg``): the state is the posture the legs are in, the action the posture to
move to next. Staying put is not an action: the diagonal of the 6x6 table is -inf, so it is
never chosen nor taken as the best next value in the TD target. Holding a posture is safe and
earns 0, so with falls costing -30 a learner that may hold learns to stand still for good.
One transition moves for ``transition_s`` and holds for ``hold_s``.
The update is :class:`~neony_ros.model.learning.QTable`'s one-step Q-learning,
``Q(s,a) <- Q(s,a) + alpha*(r + gamma*max_b Q(s',b) - Q(s,a))``, with the ``gamma`` term
dropped when the transition ends the episode (goal, fall, passed). Running out of the step
budget or of progress is a time limit, not a terminal state: that last transition still
bootstraps.

Rewards (paper: +10 closer, -3 backwards, +60 goal, -30 losing balance) per transition.
Progress is the torso's *advance*: its horizontal displacement since the episode began,
projected on the direction to the object at the start (metres), so the trunk's sideways sway
(up to 2 cm a step) does not count.

- ``closer`` (``reward_progress``): the advance exceeds the *record* by more than
  ``progress_deadband_m``; the record then becomes this advance. The record starts at 0 and
  only rises, so only new ground is paid: a forward-back shuffle cannot farm +10 -3 +10 ...
  (with the paper's asymmetric rewards any oscillation would otherwise be profitable: a
  learner learns to rock on the spot), and small gains inside the deadband add up until they
  pass it.
- ``backwards`` (``reward_backwards``): the transition itself moved the torso back by more
  than ``progress_deadband_m``. Measured on the model, the correct cycle moves the torso
  +4.9 cm on the weight shifts (into P1 and P4) and -0.6 cm on each of the other four
  transitions (lift and place), so without the deadband (1 cm) a sign test would punish two
  thirds of the right moves.
- ``goal`` (``reward_goal``, in addition): after walking (some transition gained new ground)
  the transition left the ball where the reach touches it (within ``goal_distance_m``, at
  least ``goal_near_m`` ahead, at most ``goal_lateral_m`` aside; see :class:`Episode`); the
  episode ends, success.
- ``fall`` (``reward_fall``, alone: no progress terms): the robot fell during the transition;
  the episode ends, failure.

Practice (the skill improves with use, not in one jump): every posture the mature legs are
commanded to is executed with an error, Gaussian noise of standard deviation
``sd(n) = execution_noise_deg / (1 + (n / practice_walks) ** practice_exponent)`` degrees on
each of its 8 angles, where ``n`` is the number of mature walking episodes done before this one
(:meth:`Execution.noise_deg`). The error is drawn per transition from a generator of its
own (seeded from ``seed``, apart from the choices'), so the learner meets the same errors for
the same seed. Measured through the physics (docs/physics.md): the designed gait cycle
reaches the ball 0.40 m ahead in every episode at 0.5 deg, about 60 % at 1 deg, about 20 %
at 1.5 deg and about 5 % at 2 deg; most failures are falls. Young legs (``mature`` false)
are executed exactly and gain no practice: the maturity tie keeps them from travelling and
from falling anyway. ``execution_noise_deg`` 0 is the exact module of before (its choices,
bit for bit).
"""

from dataclasses import dataclass
from typing import Dict, Optional

import numpy as np

from neony_ros.model.learning import choose, QTable
from neony_ros.names import SEED_MAX
from neony_ros.params import param
from neony_ros.physics.gait import POSTURES_DEG

#: The postures, in the order of the Q-table's rows and columns; their 8 angles follow
#: neony_ros.joints.LEG_JOINT_NAMES (left leg first).
POSTURE_NAMES = tuple(POSTURES_DEG)
N_POSTURES = len(POSTURE_NAMES)
REWARD_TERMS = ('progress', 'backwards', 'goal', 'fall')

#: The second entry of the execution errors' seed sequence ``[seed, EXECUTION_STREAM]``.
EXECUTION_STREAM = 1

_POSTURE_HELP = (' (deg, 8 leg angles: left hip pitch, knee, ankle pitch, ankle roll, then the '
                 'right leg; + flexion, + toe up, + leans left).')


def _posture(name, what):
    """Declare one posture parameter; its default is the physics layer's measured posture."""
    return param(list(POSTURES_DEG[name]), f'Posture {name}, {what}' + _POSTURE_HELP,
                 low=-90.0, high=140.0, length=8)


@dataclass(frozen=True)
class WalkingConfig:
    """Parameters of the walking module; ``config/neony.yaml`` mirrors these defaults."""

    seed: int = param(0, 'Seed of the random generator that draws the softmax choices.',
                      low=0, high=SEED_MAX, read_only=True)
    posture_p1_deg: tuple = _posture('P1', 'weight shifted onto the left leg')
    posture_p2_deg: tuple = _posture('P2', 'right leg lifted')
    posture_p3_deg: tuple = _posture('P3', 'right foot placed ahead')
    posture_p4_deg: tuple = _posture('P4', 'weight shifted onto the right leg')
    posture_p5_deg: tuple = _posture('P5', 'left leg lifted')
    posture_p6_deg: tuple = _posture('P6', 'left foot placed ahead (the start posture)')
    reward_progress: float = param(10.0, 'Reward for a transition that gets closer to the '
                                   'object by more than the deadband (paper: 10).',
                                   low=-1000.0, high=1000.0)
    reward_backwards: float = param(-3.0, 'Reward for a transition that moves away from the '
                                    'object by more than the deadband (paper: -3).',
                                    low=-1000.0, high=1000.0)
    reward_goal: float = param(60.0, 'Additional reward on the transition that reaches the '
                               'goal distance (paper: 60).', low=-1000.0, high=1000.0)
    reward_fall: float = param(-30.0, 'Reward for a transition during which the robot fell '
                               '(paper: -30); it replaces the progress terms.',
                               low=-1000.0, high=1000.0)
    progress_deadband_m: float = param(
        0.01, 'Torso displacement towards the object (m) that counts as neither closer nor '
        'backwards: the correct lift and place moves shift the torso back about 0.6 cm.',
        low=0.0, high=1.0)
    learning_rate: float = param(
        0.1, 'Learning rate alpha of the Q-learning update (0.5 until 2026-12-25: with the '
        'execution error a few unlucky falls then drive the correct moves below the untried '
        'ones, and some seeds lose the stepping cycle for dozens of walks; docs/physics.md).',
        low=0.0, high=1.0)
    discount: float = param(0.9, 'Discount gamma of the Q-learning target r + gamma*max Q.',
                            low=0.0, high=1.0)
    temperature: float = param(2.0, 'Softmax temperature tau of the posture choice '
                               'P(a) = exp(Q(s,a)/tau) / sum_b exp(Q(s,b)/tau).',
                               low=1e-3, high=1e4)
    initial_q: float = param(0.0, 'Initial value of every Q(posture, next posture).',
                             low=-1000.0, high=1000.0, read_only=True)
    step_budget: int = param(60, 'Most posture transitions in one walking episode.',
                             low=1, high=100000)
    goal_distance_m: float = param(
        0.20, 'Goal (with goal_near_m and goal_lateral_m, after some progress): horizontal '
        'torso-to-object distance (m) at or below this; the reach with its 10 deg lean touches '
        '0.13-0.22 m ahead.', low=0.0, high=100.0)
    goal_near_m: float = param(
        0.13, 'Goal: the object at least this far (m) ahead of the torso, in its heading frame '
        '(closer, the reach misses: measured 0.10-0.12 m miss); closer than this ends the '
        'episode as passed.', low=0.0, high=100.0)
    goal_lateral_m: float = param(
        0.04, 'Goal: the object at most this far (m) to the side of the torso, in its heading '
        'frame: the measured reach touches up to 0.04 m to the side over 0.13-0.22 m ahead '
        '(0.06 m at 0.13-0.19 m).', low=0.0, high=100.0)
    stall_transitions: int = param(
        12, 'An episode ends (no progress) after this many transitions in a row that gain no '
        'new ground (two gait cycles; the correct cycle gains ground every 3rd transition), '
        'before and after the onset alike.', low=1, high=100000)
    transition_s: float = param(0.4, 'Sim time (s) of the move to the next posture.',
                                low=0.005, high=60.0)
    hold_s: float = param(
        0.8, 'Sim time (s) the posture is held after the move. A falling transition topples '
        "the robot only after 0.5-1 s: with the gait study's 0.1 s hold none of the 12 "
        'falling transitions is seen falling during its own transition (the -30 would land on '
        'the next, innocent move), with 0.8 s all 12 are; the gait is unchanged.',
        low=0.0, high=60.0)
    execution_noise_deg: float = param(
        1.5, 'Practice: standard deviation (deg) of the execution error on each commanded leg '
        'angle at the first mature walk; it shrinks with mature walks (practice_walks). '
        'Measured, the designed gait reaches the ball 0.40 m ahead about 20 % of the time at '
        '1.5 deg and always at 0.5 deg. 0 = exact execution (the module learned in one jump).',
        low=0.0, high=10.0)
    practice_walks: float = param(
        150.0, 'Practice: mature walking episodes after which the execution error has halved '
        '(sd = execution_noise_deg / (1 + (walks done / practice_walks)^practice_exponent)).',
        low=1.0, high=1e6)
    practice_exponent: float = param(
        2.0, "Practice: shape of the error's decline with mature walks. 1 = hyperbolic (the "
        'first walks improve most); 2 or more = slow at first, then fast around '
        'practice_walks (balance earned over many walks).', low=0.1, high=10.0)
    stepping_prior: float = param(
        30.0, 'Q-value the 6 transitions of the stepping cycle P6>P1>...>P6 start with (the '
        'others start at initial_q): a stepping pattern present before the legs can carry the '
        'body, as in newborn and supported stepping. 0 = the order is learned from nothing.',
        low=0.0, high=1000.0, read_only=True)
    mature: bool = param(True, 'Whether the legs can walk (walking onset). Before every episode '
                         "the walking node sets the sim's 'mature' parameter to this value.")
    motion_timeout_s: float = param(
        5.0, 'Wall-clock limit (s) for the sim to finish one commanded motion or answer a '
        'service; past it the episode fails.', low=0.001, high=3600.0)

    def postures_rad(self) -> np.ndarray:
        """Return the 6 postures as a 6x8 array of radians (rows P1..P6)."""
        rows = [getattr(self, f'posture_{n.lower()}_deg') for n in POSTURE_NAMES]
        return np.radians(np.asarray(rows, dtype=float))


def reward_terms(config: WalkingConfig, step_m: float, new_ground_m: float, fell: bool,
                 reached_goal: bool) -> Dict[str, float]:
    """Return the reward of one transition split into its terms (sum them for the reward).

    ``step_m`` is the advance made by this transition, ``new_ground_m`` the advance after it
    minus the record before it (both metres, towards the object).
    """
    terms = dict.fromkeys(REWARD_TERMS, 0.0)
    if fell:
        terms['fall'] = config.reward_fall
        return terms
    if new_ground_m > config.progress_deadband_m:
        terms['progress'] = config.reward_progress
    elif step_m < -config.progress_deadband_m:
        terms['backwards'] = config.reward_backwards
    if reached_goal:
        terms['goal'] = config.reward_goal
    return terms


class Episode:
    """Book-keeping of one walking episode: advance, record, steps, end (no physics here).

    The same rules hold before and after the walking onset (an immature robot is simply one
    whose torso does not travel):

    - success (the goal) = the robot WALKED (at least one transition gained new ground, i.e.
      was paid ``progress``) and ends with the ball where the reach touches it: horizontal
      distance at most ``goal_distance_m``, ahead of the torso by at least ``goal_near_m`` and
      at most ``goal_lateral_m`` to the side, both in the torso's own heading frame (the
      reach goes where the trunk faces). A ball already within reach at the start is no
      success of walking; a young robot that cannot travel never succeeds, at any distance.
    - it ends (failure) when the torso has come closer than ``goal_near_m`` ahead of the ball
      (it passed the reach), after a fall, after ``stall_transitions`` transitions in a row
      without new ground (no progress: a young robot's episode costs that many transitions,
      not the whole budget), or when ``step_budget`` transitions are spent.
    """

    def __init__(self, config: WalkingConfig, start_xy, object_xy):
        self.config = config
        self.start = np.asarray(start_xy, dtype=float)[:2]
        self.object = np.asarray(object_xy, dtype=float)[:2]
        heading = self.object - self.start
        norm = float(np.hypot(*heading))
        self.heading = heading / norm if norm > 0.0 else np.array([1.0, 0.0])
        self.start_distance_m = norm
        self.distance_m = norm
        self.lateral_m = 0.0
        self.advance_m = 0.0
        self.record_m = 0.0
        self.steps = 0
        self.since_progress = 0
        self.fell = False
        self.reached_goal = False
        self.passed = False
        self.total_reward = 0.0

    @property
    def stalled(self) -> bool:
        """Whether ``stall_transitions`` transitions in a row gained no new ground."""
        return self.since_progress >= self.config.stall_transitions

    @property
    def done(self) -> bool:
        """Whether the episode is over: goal, fall, passed, no progress or budget spent."""
        return (self.terminal or self.stalled or self.steps >= self.config.step_budget)

    @property
    def success(self) -> bool:
        """Walked to where the reach works, without falling."""
        return self.reached_goal and not self.fell

    @property
    def walked(self) -> bool:
        """Whether some transition of this episode gained new ground (was paid progress)."""
        return self.record_m > 0.0

    def advance_of(self, xy) -> float:
        """Displacement of the torso since the start along the start direction to the object."""
        return float(np.dot(np.asarray(xy, dtype=float)[:2] - self.start, self.heading))

    def transition(self, end_xy, fell: bool, yaw_rad: float = 0.0,
                   object_xy=None) -> Dict[str, float]:
        """Account one finished transition; return its reward terms.

        ``end_xy`` and ``yaw_rad`` are the torso's position and heading after it; the object
        is where it was at the start unless ``object_xy`` says otherwise.
        """
        if object_xy is not None:
            self.object = np.asarray(object_xy, dtype=float)[:2]
        c = self.config
        end = np.asarray(end_xy, dtype=float)[:2]
        advance = self.advance_of(end)
        step, new_ground = advance - self.advance_m, advance - self.record_m
        self.steps += 1
        self.fell = bool(fell)
        dx, dy = (self.object - end).tolist()
        self.distance_m = float(np.hypot(dx, dy))
        ahead = dx * np.cos(yaw_rad) + dy * np.sin(yaw_rad)
        self.lateral_m = float(-dx * np.sin(yaw_rad) + dy * np.cos(yaw_rad))
        gains = not self.fell and new_ground > c.progress_deadband_m
        walked = self.walked or gains
        in_reach = (self.distance_m <= c.goal_distance_m and ahead >= c.goal_near_m
                    and abs(self.lateral_m) <= c.goal_lateral_m)
        self.reached_goal = not self.fell and walked and in_reach
        self.passed = not self.fell and not self.reached_goal and ahead < c.goal_near_m
        terms = reward_terms(c, step, new_ground, self.fell, self.reached_goal)
        if terms['progress']:
            self.record_m = advance
            self.since_progress = 0
        else:
            self.since_progress += 1
        self.advance_m = advance
        self.total_reward += sum(terms.values())
        return terms

    @property
    def terminal(self) -> bool:
        """Whether the last transition ended the episode by its state (goal, fall, passed).

        Running out of progress or of the step budget is a time limit: it still bootstraps.
        """
        return self.reached_goal or self.fell or self.passed

    @property
    def end(self) -> str:
        """Why the episode ended (or 'running')."""
        if self.success:
            return 'goal reached'
        if self.fell:
            return 'fell'
        if self.passed:
            return 'passed the reach'
        if self.stalled:
            return 'no progress'
        if self.steps >= self.config.step_budget:
            return 'goal not reached'
        return 'running'

    def summary(self) -> str:
        """One line for the service's message."""
        return (f'{self.end}: {self.steps} steps, advanced {self.advance_m:+.3f} m, distance '
                f'{self.start_distance_m:.3f} -> {self.distance_m:.3f} m (lateral '
                f'{self.lateral_m:+.3f} m), {"fell" if self.fell else "no fall"}, '
                f'return {self.total_reward:g}')


def nearest_posture(config: WalkingConfig, leg_angles_rad) -> int:
    """Return the index of the posture closest (max abs angle) to 8 measured leg angles."""
    angles = np.asarray(leg_angles_rad, dtype=float).reshape(1, -1)
    return int(np.argmin(np.max(np.abs(config.postures_rad() - angles), axis=1)))


class Execution:
    """How exactly the legs reach a commanded posture: an error that shrinks with practice.

    ``practice`` counts the mature walking episodes done; the error's generator is seeded
    ``[seed, EXECUTION_STREAM]``, a stream apart from the choices'.
    """

    def __init__(self, config: WalkingConfig = WalkingConfig()):
        self.config = config
        self.rng = np.random.default_rng([config.seed, EXECUTION_STREAM])
        self.practice = 0

    def noise_deg(self, practice: Optional[int] = None) -> float:
        """Return the error's standard deviation (deg) after ``practice`` mature walks.

        Without an argument, for the walks done so far (:attr:`practice`).
        """
        c = self.config
        n = self.practice if practice is None else practice
        return c.execution_noise_deg / (1.0 + (n / c.practice_walks) ** c.practice_exponent)

    def executed(self, posture: int) -> np.ndarray:
        """Return the 8 leg angles (rad) the legs are commanded to for ``posture`` now.

        Mature legs get the current error (one draw per angle); young legs the posture
        itself, with no draw.
        """
        target = self.config.postures_rad()[posture]
        sd = self.noise_deg()
        if not self.config.mature or sd <= 0.0:
            return target
        return target + np.radians(self.rng.normal(0.0, sd, size=target.shape))

    def finish_episode(self) -> None:
        """Count one walking episode: a mature one is practice."""
        if self.config.mature:
            self.practice += 1


class WalkingLearner:
    """The Q-table over (posture, next posture), its softmax choice and its update."""

    def __init__(self, config: WalkingConfig = WalkingConfig()):
        self.config = config
        self.q = QTable(N_POSTURES, N_POSTURES, config.initial_q)
        np.fill_diagonal(self.q.values, -np.inf)  # staying put is not an action
        for state in range(N_POSTURES):  # the stepping cycle: P1 > P2 > ... > P6 > P1
            self.q.values[state, (state + 1) % N_POSTURES] += config.stepping_prior
        self.rng = np.random.default_rng(config.seed)
        #: The execution of the commanded postures, which improves with practice.
        self.execution = Execution(config)

    def reconfigure(self, config: WalkingConfig) -> None:
        """Apply new run-time parameters; Q-values, practice and the generators are kept."""
        self.config = config
        self.execution.config = config

    def choose(self, state: int) -> int:
        """Draw the next posture (not ``state`` itself) by softmax over Q(state, .)."""
        return choose(self.q.values[state], self.config.temperature, self.rng)

    def learn(self, state: int, action: int, reward: float,
              next_state: Optional[int]) -> float:
        """Apply the TD update for one transition; ``next_state=None`` ends the episode."""
        return self.q.update(state, action, reward, alpha=self.config.learning_rate,
                             gamma=self.config.discount, next_state=next_state)

    def set_values(self, values) -> None:
        """Replace the Q-table (a loaded file); the diagonal (staying put) is ignored."""
        a = np.array(values, dtype=float)
        off = ~np.eye(N_POSTURES, dtype=bool)
        if a.shape != self.q.shape or not np.all(np.isfinite(a[off])):
            raise ValueError(f'a walking Q-table must be {N_POSTURES}x{N_POSTURES} with finite '
                             f'off-diagonal numbers, got shape {a.shape}.')
        np.fill_diagonal(a, -np.inf)
        self.q.values[:] = a
