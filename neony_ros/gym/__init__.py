"""The walking task as a Gymnasium environment (needs the ``gym`` extra: ``gymnasium``).

Importing this package registers ``neony/Walk-v0`` (:class:`~neony_ros.gym.walk.NeonyWalkEnv`,
``max_episode_steps`` = the walking module's ``step_budget``)::

    import gymnasium
    import neony_ros.gym

    env = gymnasium.make('neony/Walk-v0')            # render_mode='rgb_array' for frames

docs/gym_env.md describes the task. The rest of neony_ros imports without gymnasium.
"""

import os

# Offscreen rendering without a display; mujoco reads MUJOCO_GL once, when it is first imported.
os.environ.setdefault('MUJOCO_GL', 'egl')

import gymnasium  # noqa: E402

from neony_ros.gym.walk import NeonyWalkEnv  # noqa: E402
from neony_ros.model.walking import WalkingConfig  # noqa: E402

#: The registered id of the walking task.
WALK_ID = 'neony/Walk-v0'
#: The step budget of one episode: the walking node's (``step_budget``, 60 transitions).
MAX_EPISODE_STEPS = WalkingConfig().step_budget

if WALK_ID not in gymnasium.registry:
    gymnasium.register(id=WALK_ID, entry_point='neony_ros.gym.walk:NeonyWalkEnv',
                       max_episode_steps=MAX_EPISODE_STEPS)

__all__ = ['MAX_EPISODE_STEPS', 'NeonyWalkEnv', 'WALK_ID']
