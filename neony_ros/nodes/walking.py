"""walking_node (node name ``walking``): the walking Q-module, learning through the physics.

Service ``/walking/walk`` (std_srvs/Trigger) runs one episode towards the object: from the
posture the legs are commanded to (the nearest of the 6 to the sim's latched
``/neony/joint_targets``; never the measured angles), choose the next posture by softmax over Q,
send it (the 8 leg joints, a move of ``transition_s`` then a hold of ``hold_s``) through the
shared :class:`~neony_ros.ros.sim_client.SimClient`, await THAT motion's result
(``/neony/motion_result/walking``: fell, the torso and object positions at its end), reward it
(``neony_ros.model.walking``) and learn; until the episode ends (``Episode.done``). After a fall
the robot is reset with ``/sim/reset``. success = ``Episode.success``; message = a one-line
summary.

Published as data (std_msgs/Float64MultiArray, one labelled dimension whose label lists the
fields): every transition on ``/walking/transition`` (``interfaces.WALKING_TRANSITION_FIELDS``:
its reward terms progress, backwards, goal, fall, the reward, advance and distance) and every
episode on ``/walking/episode`` (``interfaces.WALKING_EPISODE_FIELDS``). Every transition
also publishes ``/walking/reward`` and the 6x6 ``/walking/q_table`` (rows: posture, columns:
next posture; latched).

Practice: a mature episode's postures are commanded with the learner's execution error
(``WalkingLearner.execution``), which shrinks with the mature episodes done
(``execution_noise_deg``, ``practice_walks``); ``/walking/episode`` says the practice before
the episode and the error's standard deviation it was walked with.

Maturity: parameter ``mature`` (run-time settable). The node sets the sim node's ``mature``
parameter (``/sim/set_parameters``, acknowledgement awaited) at start-up, whenever its own
``mature`` changes (so the walking onset the experimenter sets reaches the physics at once,
``sim_mature`` holds the value the sim acknowledged) and again before every episode (a
restarted sim is brought in line). The sim's maturity tie does the physics: an immature robot
makes no progress and never falls. Learning goes on regardless.

Parameter ``q_table_file`` (string, empty = none): a JSON Q-table loaded at start-up when the
file exists and saved after every episode (with the practice count), so a trained walker can
be reused.

A sim that is missing or does not finish a motion within ``motion_timeout_s`` (wall clock)
aborts the episode: it fails with a message naming what did not answer, and nothing is learned
from the unfinished transition.
"""

import json
import os

from std_msgs.msg import Float64

from neony_ros import names
from neony_ros.joints import LEG_JOINT_NAMES
from neony_ros.model.walking import (
    Episode,
    nearest_posture,
    POSTURE_NAMES,
    WalkingConfig,
    WalkingLearner,
)
from neony_ros.params import UsageError
from neony_ros.ros import topics as ifc
from neony_ros.ros.counting import CountedNode
from neony_ros.ros.messages import labelled_array
from neony_ros.ros.parameters import declare_config, declare_own
from neony_ros.ros.process import end_process, run_node
from neony_ros.ros.sim_client import SimClient, SimError

Q_LABELS = ('posture:' + ','.join(POSTURE_NAMES), 'next_posture:' + ','.join(POSTURE_NAMES))


class WalkingNode(CountedNode):
    """Holds the :class:`WalkingLearner`; runs walking episodes on request."""

    def __init__(self, **node_kwargs):
        super().__init__('walking', **node_kwargs)
        own = declare_own(self, 'walking')
        config = declare_config(self, WalkingConfig, self._reconfigure, extra=tuple(own))
        self.learner = WalkingLearner(config)
        self.q_file = own['q_table_file']
        if self.q_file and os.path.exists(self.q_file):
            self._load(self.q_file)
        self.episodes = 0
        #: The ``mature`` value the sim last acknowledged (None: not yet).
        self.sim_mature = None
        self.sim = SimClient(self)
        self._reward = ifc.advertise(self, ifc.WALKING_REWARD)
        self._q = ifc.advertise(self, ifc.WALKING_Q_TABLE)
        self._transition = ifc.advertise(self, ifc.WALKING_TRANSITION)
        self._episode_pub = ifc.advertise(self, ifc.WALKING_EPISODE)
        self._mature_gc = self.create_guard_condition(self._on_mature_changed,
                                                      callback_group=self.sim.group)
        self.create_service(ifc.WALK.type, ifc.WALK.name, self._walk)
        self._publish_q()
        self._mature_gc.trigger()  # start-up: bring the sim in line as soon as it answers
        self.get_logger().info(f'ready: seed={config.seed} mature={config.mature} '
                               f'practice={self.learner.execution.practice}'
                               + (f' q_table_file={self.q_file}' if self.q_file else ''))

    @property
    def config(self) -> WalkingConfig:
        """The parameters in force."""
        return self.learner.config

    def _reconfigure(self, config: WalkingConfig) -> None:
        changed = config.mature != self.learner.config.mature
        self.learner.reconfigure(config)
        if changed:
            self._mature_gc.trigger()

    # -------------------------------------------------------------- maturity
    async def _forward_mature(self) -> None:
        """Set the sim's ``mature`` to this node's and await the acknowledgement."""
        value = self.config.mature
        await self.sim.set_mature(value, self.config.motion_timeout_s)
        self.sim_mature = value

    async def _on_mature_changed(self) -> None:
        try:
            await self._forward_mature()
            self.get_logger().info(f'the sim acknowledged mature={self.sim_mature}')
        except SimError as exc:
            self.get_logger().warning(f'{exc} (tried again before the next episode)')

    # ---------------------------------------------------------------- motions
    async def _move(self, posture: int):
        """Send one posture transition; return its motion outcome."""
        c = self.config
        duration = c.transition_s + c.hold_s
        target = [float(v) for v in self.learner.execution.executed(posture)]
        times = [c.transition_s] + ([duration] if c.hold_s > 0 else [])
        return await self.sim.move(LEG_JOINT_NAMES, times, [target] * len(times),
                                   f'{duration:g} s motion to {POSTURE_NAMES[posture]}',
                                   c.motion_timeout_s)

    # ---------------------------------------------------------------- episode
    async def _walk(self, request, response):
        response.success = False
        # One request at a time: the service's (mutually exclusive) callback group stays held
        # across this coroutine's awaits, so a second request waits for this one.
        try:
            episode = await self._episode()
            response.success = episode.success
            response.message = episode.summary()
        except SimError as exc:
            response.message = f'walking episode aborted: {exc}'
            self.get_logger().error(response.message)
        return response

    async def _episode(self) -> Episode:
        await self._forward_mature()
        c = self.config
        targets = await self.sim.targets(c.motion_timeout_s)
        state = nearest_posture(c, [targets[j] for j in LEG_JOINT_NAMES])
        episode = None
        while episode is None or not episode.done:
            action = self.learner.choose(state)
            outcome = await self._move(action)
            if episode is None:  # the episode starts where its first motion started
                episode = Episode(c, outcome.start_xy, outcome.object_xy)
            terms = episode.transition(outcome.end_xy, outcome.fell, outcome.end_yaw_rad,
                                       outcome.object_xy)
            reward = float(sum(terms.values()))
            self.learner.learn(state, action, reward,
                               None if episode.terminal else action)
            self._reward.publish(Float64(data=reward))
            self._transition.publish(labelled_array(
                [self.episodes + 1, episode.steps, state, action,
                 *(terms[k] for k in names.WALKING_REWARD_TERMS), reward, episode.advance_m,
                 episode.distance_m, episode.lateral_m],
                [','.join(names.WALKING_TRANSITION_FIELDS)]))
            self._publish_q()
            state = action
        if episode.fell:
            await self.sim.reset(c.motion_timeout_s)
        noise = self.learner.execution.noise_deg()
        practice = self.learner.execution.practice
        self.learner.execution.finish_episode()
        self.episodes += 1
        if self.q_file:
            self._save(self.q_file)
        self._episode_pub.publish(labelled_array(
            [self.episodes, float(episode.success), float(episode.fell), episode.steps,
             episode.advance_m, episode.start_distance_m, episode.distance_m,
             episode.lateral_m, float(episode.stalled), episode.total_reward, practice, noise],
            [','.join(names.WALKING_EPISODE_FIELDS)]))
        self.get_logger().debug(f'episode {self.episodes}: {episode.summary()}')
        return episode

    # ------------------------------------------------------------ Q-table i/o
    def _publish_q(self) -> None:
        self._q.publish(labelled_array(self.learner.q.values, Q_LABELS))

    def _load(self, path: str) -> None:
        try:
            with open(path) as f:
                data = json.load(f)
            if data.get('postures') != list(POSTURE_NAMES):
                raise ValueError(f'its postures are {data.get("postures")!r}, '
                                 f'not {list(POSTURE_NAMES)}')
            self.learner.set_values(data['q'])
            practice = data.get('practice', 0)
            if not isinstance(practice, int) or isinstance(practice, bool) or practice < 0:
                raise ValueError(f"its 'practice' must be a whole number >= 0, got {practice!r}")
            self.learner.execution.practice = practice
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise UsageError(f"parameter 'q_table_file': cannot load {path!r}: {exc}.") from exc
        self.get_logger().info(f'loaded the walking Q-table from {path}')

    def _save(self, path: str) -> None:
        tmp = f'{path}.tmp'
        with open(tmp, 'w') as f:
            json.dump({'postures': list(POSTURE_NAMES), 'episodes': self.episodes,
                       'practice': self.learner.execution.practice,
                       'q': self.learner.q.values.tolist()}, f, indent=1)
        os.replace(tmp, path)


def main(args=None):
    """Console script ``walking_node``."""
    end_process(run_node(WalkingNode, args))


if __name__ == '__main__':
    main()
