"""``NeonyWalkEnv``: the walking module's task as a Gymnasium environment (``neony/Walk-v0``).

The same MuJoCo robot (the package MJCF through :class:`~neony_ros.physics.robot.Robot`) and
the same rules as the walking node: an action is the next of the 6 postures, one step is one
transition (``transition_s`` move + ``hold_s`` hold), its reward and the episode's end come
from :class:`neony_ros.model.walking.Episode` (``reward_terms``: +10 new ground beyond the
deadband, -3 backwards, +60 goal, -30 fall). docs/gym_env.md describes the spaces and rules.

Its episodes start as ``walking_curve``'s through the sim and walking nodes do, random streams
included: ``reset(seed=s)`` seeds the reset noise as the sim node's generator (``seed`` s) and
the ball placement as ``walking_curve``'s (``PLACEMENT_SEED_BASE + s``); every ``reset()``
after continues both, and one after a fall first draws the walking node's own reset after a
fall. The legs execute each posture with the walking module's execution error, which shrinks
with the mature episodes done (:class:`~neony_ros.model.walking.Execution`, seeded as a
walking node seeded s at ``reset(seed=s)``). So the walking module's learner seeded s sees the
same episodes through either.
No rclpy.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
import math
from typing import Any

import gymnasium as gym
from gymnasium import spaces
import numpy as np

from neony_ros.model.walking import (
    Episode,
    Execution,
    N_POSTURES,
    nearest_posture,
    POSTURE_NAMES,
    REWARD_TERMS,
    WalkingConfig,
)
from neony_ros.model.walking_physics import (
    ball_offset,
    CURVE_JITTER_M,
    CURVE_RESET_NOISE_DEG,
    PLACEMENT_SEED_BASE,
    transition_trajectory,
    yaw_rad,
)
from neony_ros.params import build
from neony_ros.physics.config import SimConfig
from neony_ros.physics.robot import Robot

#: The walking module's parameters that define the task and may be overridden (``walking=``);
#: the others belong to its learner or to the walking node (seed, learning rate, ...).
TASK_PARAMETERS: tuple[str, ...] = tuple(
    [f'posture_{n.lower()}_deg' for n in POSTURE_NAMES]
    + ['reward_progress', 'reward_backwards', 'reward_goal', 'reward_fall',
       'progress_deadband_m', 'goal_distance_m', 'goal_near_m', 'goal_lateral_m',
       'stall_transitions', 'transition_s', 'hold_s', 'execution_noise_deg',
       'practice_walks', 'practice_exponent'])

#: What choosing the posture the legs are already in does (``same_posture=``).
SAME_POSTURE_MODES: tuple[str, ...] = ('hold', 'refuse')

#: Observation entries after the 6-entry posture one-hot, in order (docs/gym_env.md).
OBSERVATION_FIELDS: tuple[str, ...] = tuple(
    [f'posture_{n}' for n in POSTURE_NAMES]
    + ['advance_m', 'record_m', 'distance_m', 'ahead_m', 'lateral_m', 'torso_height_m',
       'torso_tilt_rad', 'stall_fraction'])

_ONE_HOT = N_POSTURES
#: The sim node's and the walking node's defaults (the ball, the physics, maturity).
_SIM = SimConfig()
_WALKING = WalkingConfig()


def _number(name: str, value: Any, low: float, high: float, low_open: bool = False) -> float:
    """Return ``value`` as a float, or raise one sentence saying what ``name`` allows."""
    ok = (isinstance(value, (int, float)) and not isinstance(value, bool)
          and math.isfinite(value) and (value > low if low_open else value >= low)
          and value <= high)
    if not ok:
        bracket = '(' if low_open else '['
        raise ValueError(f'{name} must be a number in {bracket}{low:g}, {high:g}], '
                         f'got {value!r}.')
    return float(value)


def _walking_config(overrides: Mapping[str, Any] | None) -> WalkingConfig:
    """Build the walking module's config from task-parameter overrides (one sentence if bad)."""
    if overrides is None:
        return WalkingConfig()
    if not isinstance(overrides, Mapping):
        raise ValueError(f'walking must be a mapping of walking parameters to values, '
                         f'got {type(overrides).__name__}.')
    other = sorted(set(overrides) - set(TASK_PARAMETERS))
    if other:
        raise ValueError(
            f'walking: {", ".join(map(str, other))} is not a parameter of the walking task '
            f'(the step budget is max_episode_steps, maturity the mature argument); allowed: '
            f'{", ".join(TASK_PARAMETERS)}.')
    try:
        return build(WalkingConfig, dict(overrides))
    except ValueError as exc:
        raise ValueError(f'walking: {exc}') from None


class NeonyWalkEnv(gym.Env):
    """The infant humanoid learns which leg posture to go to next to walk to the ball.

    Arguments (all keyword-only; a bad value raises ValueError with one sentence):

    - ``render_mode``: None or ``'rgb_array'`` (an HxWx3 uint8 frame, MuJoCo offscreen).
    - ``object_distance_m``: the ball's distance ahead of the torso at the start (the sim
      node's ``object_distance_m``, 0.40).
    - ``object_jitter_m``: seeded uniform jitter of that distance, +- metres (the walking
      curve's, 0.01).
    - ``reset_noise_deg``: seeded uniform noise on every joint angle at the start (the
      walking curve's, 0.2).
    - ``mature``: False ties the torso softly in place (the young robot: no progress; the
      walking node's ``mature``, True).
    - ``same_posture``: ``'hold'`` (choosing the current posture holds it for one
      transition) or ``'refuse'`` (it raises ValueError: the walking module's own rule).
    - ``walking``: overrides of the walking module's task parameters (``TASK_PARAMETERS``).
    - ``width``, ``height``, ``camera``: the rendered frame (a model camera name, or None
      for a free camera framing the robot and the ball).
    """

    metadata = {'render_modes': ['rgb_array'], 'render_fps': 1}

    def __init__(
        self,
        *,
        render_mode: str | None = None,
        object_distance_m: float = _SIM.object_distance_m,
        object_jitter_m: float = CURVE_JITTER_M,
        reset_noise_deg: float = CURVE_RESET_NOISE_DEG,
        mature: bool = _WALKING.mature,
        same_posture: str = 'hold',
        walking: Mapping[str, Any] | None = None,
        width: int = 480,
        height: int = 480,
        camera: str | None = None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata['render_modes']:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}.")
        self.object_distance_m = _number('object_distance_m', object_distance_m, 0.0, 5.0,
                                         low_open=True)
        self.object_jitter_m = _number('object_jitter_m', object_jitter_m, 0.0, 0.1)
        if self.object_jitter_m >= self.object_distance_m:
            raise ValueError(f'object_jitter_m ({object_jitter_m!r}) must be smaller than '
                             f'object_distance_m ({object_distance_m!r}).')
        # The sim node's range: 2 deg of noise already makes the designed gait fall.
        self.reset_noise_deg = _number('reset_noise_deg', reset_noise_deg, 0.0, 0.99)
        if not isinstance(mature, (bool, np.bool_)):
            raise ValueError(f'mature must be True or False, got {mature!r}.')
        if same_posture not in SAME_POSTURE_MODES:
            raise ValueError(f"same_posture must be 'hold' or 'refuse', got {same_posture!r}.")
        for name, value in (('width', width), ('height', height)):
            if not (isinstance(value, (int, np.integer)) and not isinstance(value, bool)
                    and 16 <= value <= 4096):
                raise ValueError(f'{name} must be a whole number of pixels in [16, 4096], '
                                 f'got {value!r}.')
        if camera is not None and not isinstance(camera, str):
            raise ValueError(f'camera must be a model camera name or None, got {camera!r}.')
        self.config = replace(_walking_config(walking), mature=bool(mature))
        #: The legs' execution error and the practice that shrinks it (reseeded by reset(seed)).
        self.execution = Execution(self.config)
        self.same_posture = same_posture
        self.render_mode = render_mode
        self.width, self.height, self.camera = int(width), int(height), camera

        self.robot = Robot(timestep_s=_SIM.timestep_s, mature=bool(mature),
                           fall_height_m=_SIM.fall_height_m, fall_tilt_rad=_SIM.fall_tilt_rad)
        if camera is not None:
            from neony_ros.physics.render import camera_of
            camera_of(self.robot, camera)  # an unknown camera name: its sentence, now
        self.metadata = {**self.metadata,
                         'render_fps': 1.0 / (self.config.transition_s + self.config.hold_s)}
        self.action_space = spaces.Discrete(N_POSTURES)
        inf = np.inf
        low = np.array([0.0] * _ONE_HOT + [-inf, -inf, 0.0, -inf, -inf, -inf, 0.0, 0.0])
        high = np.array([1.0] * _ONE_HOT + [inf, inf, inf, inf, inf, inf, np.pi, 1.0])
        self.observation_space = spaces.Box(low, high, dtype=np.float64)
        self._episode: Episode | None = None
        self._posture = N_POSTURES - 1
        self._placement: np.random.Generator | None = None
        self._renderer = None

    # ----------------------------------------------------------------- gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Stand the robot in ``stand`` (settled P6) and place the ball; return (obs, info).

        The random streams are the ROS graph's (docs/gym_env.md, Starting state): the joint
        noise comes from ``np_random`` (seeded ``seed``, as the sim node's generator), the
        ball's jitter from a generator seeded ``PLACEMENT_SEED_BASE + seed`` (as
        ``walking_curve``'s). A reset without a seed continues both; after an episode that
        fell it first draws the noise of the walking node's own ``/sim/reset`` after a fall.
        """
        fell_before = seed is None and self._episode is not None and self._episode.fell
        super().reset(seed=seed)
        if options:
            raise ValueError(f'NeonyWalkEnv.reset takes no options, got {sorted(options)}.')
        if self._episode is not None and self._episode.steps > 0:
            self.execution.finish_episode()  # an episode walked: practice, when mature
        if seed is not None:
            self._placement = np.random.default_rng(PLACEMENT_SEED_BASE + seed)
            self.execution = Execution(replace(self.config, seed=seed))
        elif self._placement is None:  # never seeded: fresh entropy, as np_random has
            self._placement = np.random.default_rng()
        noise = math.radians(self.reset_noise_deg)
        rng = self.np_random if noise > 0 else None
        if fell_before:  # the walking node's reset after the fall: its noise is drawn, then
            self.robot.reset(noise_rad=noise, rng=rng)  # the next start resets again
        self.robot.reset(noise_rad=noise, rng=rng)
        torso = self.robot.torso_position()
        dx, _ = ball_offset(self._placement, self.object_distance_m, self.object_jitter_m)
        self.robot.place_object(torso[0] + dx, torso[1], _SIM.object_height_m)
        targets = self.robot.targets()
        self._posture = nearest_posture(
            self.config, [targets[j] for j in self.robot.leg_joint_names])
        self._episode = Episode(self.config, torso[:2], self.robot.object_position()[:2])
        return self._observation(), self._info(dict.fromkeys(REWARD_TERMS, 0.0))

    def step(self, action):
        """Move to posture ``action``; return (obs, reward, terminated, truncated, info)."""
        episode = self._episode
        if episode is None:
            raise RuntimeError('Call reset() before step().')
        if episode.terminal or episode.stalled:
            raise RuntimeError(f'The episode is over ({episode.end}); call reset() first.')
        if not self.action_space.contains(action):
            raise ValueError(f'The action must be a posture index 0-{N_POSTURES - 1} '
                             f'({", ".join(POSTURE_NAMES)}), got {action!r}.')
        action = int(action)
        if action == self._posture and self.same_posture == 'refuse':
            raise ValueError(
                f'Action {action} ({POSTURE_NAMES[action]}) is the current posture: staying '
                "put is not an action of the walking module (see info['action_mask']).")
        result = self.robot.execute(*transition_trajectory(
            self.config, action, self.execution.executed(action)))
        robot = self.robot
        terms = episode.transition(robot.torso_position()[:2], result.fell,
                                   yaw_rad(robot.torso_quaternion()),
                                   robot.object_position()[:2])
        self._posture = action
        reward = float(sum(terms.values()))
        # The one place the end is decided: goal, fall or passing the reach end the task
        # (terminated); the stall rule is a time limit (truncated), as is the step budget
        # (max_episode_steps, applied by gymnasium's TimeLimit wrapper).
        terminated = bool(episode.terminal)
        truncated = bool(episode.stalled) and not terminated
        return self._observation(), reward, terminated, truncated, self._info(terms)

    def render(self):
        """Return the current scene as an (height, width, 3) uint8 array ('rgb_array')."""
        if self.render_mode is None:
            gym.logger.warn('render() was called without render_mode; use '
                            "gymnasium.make('neony/Walk-v0', render_mode='rgb_array').")
            return None
        import mujoco

        from neony_ros.physics.render import camera_of
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.robot.model, height=self.height,
                                             width=self.width)
        self._renderer.update_scene(self.robot.data, camera=camera_of(self.robot, self.camera))
        return self._renderer.render().copy()

    def close(self) -> None:
        """Free the offscreen renderer."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # ----------------------------------------------------------------- helpers
    @property
    def posture(self) -> int:
        """Index of the posture the legs are commanded to (0 = P1 ... 5 = P6)."""
        return self._posture

    def action_mask(self) -> np.ndarray:
        """1 for every posture the walking module may choose next (all but the current one)."""
        mask = np.ones(N_POSTURES, dtype=np.int8)
        mask[self._posture] = 0
        return mask

    def _observation(self) -> np.ndarray:
        """Build a fresh observation vector (never a view of MuJoCo's arrays)."""
        robot, episode = self.robot, self._episode
        torso = robot.torso_position()
        dx, dy = (robot.object_position()[:2] - torso[:2]).tolist()
        yaw = yaw_rad(robot.torso_quaternion())
        obs = np.zeros(len(OBSERVATION_FIELDS), dtype=np.float64)
        obs[self._posture] = 1.0
        obs[_ONE_HOT:] = (
            episode.advance_m, episode.record_m, math.hypot(dx, dy),
            dx * math.cos(yaw) + dy * math.sin(yaw), -dx * math.sin(yaw) + dy * math.cos(yaw),
            float(torso[2]), robot.torso_tilt_rad(),
            min(1.0, episode.since_progress / self.config.stall_transitions))
        return obs

    def _info(self, terms: Mapping[str, float]) -> dict[str, Any]:
        episode = self._episode
        info: dict[str, Any] = {f'reward_{k}': float(terms[k]) for k in REWARD_TERMS}
        info.update(
            posture=POSTURE_NAMES[self._posture], action_mask=self.action_mask(),
            is_success=bool(episode.success), fell=bool(episode.fell), end=episode.end,
            steps=int(episode.steps), advance_m=float(episode.advance_m),
            distance_m=float(episode.distance_m), lateral_m=float(episode.lateral_m),
            episode_return=float(episode.total_reward))
        return info

