"""walking_node (node name ``walking``): the walking Q-module, learning through the physics.

Service ``/walking/walk`` (std_srvs/Trigger) runs one episode towards the object: from the
posture the legs are in (the nearest of the 6 to the measured ``/joint_states``), choose the
next posture by softmax over Q, send it on ``/neony/joint_trajectory`` (the 8 leg joints, a
move of ``transition_s`` then a hold of ``hold_s``), wait for the sim's end of that motion,
reward it (``neony_ros.model.walking``) and learn; until the goal distance, a fall or the step
budget. After a fall the robot is reset with ``/sim/reset``. success = goal reached without
falling; message = a one-line summary. Every transition publishes ``/walking/reward`` and the
6x6 ``/walking/q_table`` (rows: posture, columns: next posture; latched).

End of a motion (lockstep): the node keeps the latest sim stamp seen on ``/joint_states``; a
motion sent at stamp t0 lasting T is over when ``/joint_states`` and ``/neony/odom`` stamped
t0 + T (within half a physics step) have arrived and ``/neony/fallen`` has been published once
more (the sim publishes it only at a motion's end or a reset, so its count tells a final state
from a periodic sample and the value is this motion's). Progress comes from ``/neony/odom``
(torso position) and ``/object/pose``; the goal distance is their horizontal distance, as the
sim's ``/object/distance`` computes it. A node that has not yet seen the sim's state (it started
after the sim) asks ``/sim/step`` for one control period first.

Maturity: parameter ``mature`` (run-time settable). Before every episode the node sets the sim
node's ``mature`` parameter to its own value (``/sim/set_parameters``, awaited), so the one
switch the experimenter flips at walking onset is the walking node's, and the sim's maturity
tie does the physics: an immature robot makes no progress and never falls, and the episode runs
out of its step budget. Learning goes on regardless (all rewards are then 0).

Parameter ``q_table_file`` (string, empty = none): a JSON Q-table loaded at start-up when the
file exists and saved after every episode, so a trained walker can be reused.

A sim that is missing or does not finish a motion within ``motion_timeout_s`` (wall clock)
aborts the episode: it fails with a message naming what did not answer, and nothing is learned
from the unfinished transition.
"""

import json
import math
import os

from rcl_interfaces.msg import Parameter, ParameterDescriptor, ParameterType, ParameterValue
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from std_msgs.msg import Float64

from neony_ros import interfaces as ifc
from neony_ros.model.walking import (
    Episode,
    LEG_JOINTS,
    nearest_posture,
    POSTURE_NAMES,
    WalkingConfig,
    WalkingLearner,
)
from neony_ros.nodes.messages import (
    labelled_array,
    MOTION_END_TOLERANCE_NS,
    stamp_ns,
    trajectory_message,
)
from neony_ros.nodes.parameters import ConfigError, declare_config
from neony_ros.nodes.process import run_node
from neony_ros.nodes.waiting import call_service, Waiters

Q_LABELS = ('posture:' + ','.join(POSTURE_NAMES), 'next_posture:' + ','.join(POSTURE_NAMES))


class WalkingNode(Node):
    """Holds the :class:`WalkingLearner`; runs walking episodes on request."""

    def __init__(self, **node_kwargs):
        super().__init__('walking', **node_kwargs)
        self.declare_parameter('q_table_file', '', ParameterDescriptor(
            name='q_table_file', description='JSON file of the Q-table: loaded at start-up '
            'when it exists, saved after every episode; empty = no file.', read_only=True))
        config = declare_config(self, WalkingConfig, self._reconfigure, extra=('q_table_file',))
        self.learner = WalkingLearner(config)
        self.q_file = self.get_parameter('q_table_file').value
        if self.q_file and os.path.exists(self.q_file):
            self._load(self.q_file)
        self.episodes = 0
        # Latest sim state (None until seen).
        self.stamp_ns = None
        self.legs = None
        self.odom_ns = None
        self.torso_xy = None
        self.object_xy = None
        self.fallen = None
        self.fallen_count = 0
        self.joint_states_count = 0
        self._io = ReentrantCallbackGroup()
        self._waiters = Waiters(self, self._io)
        for topic, callback in ((ifc.JOINT_STATES, self._on_joint_states),
                                (ifc.ODOM, self._on_odom), (ifc.FALLEN, self._on_fallen),
                                (ifc.OBJECT_POSE, self._on_object)):
            self.create_subscription(topic.type, topic.name, callback, topic.qos,
                                     callback_group=self._io)
        self._traj = self.create_publisher(ifc.JOINT_TRAJECTORY.type, ifc.JOINT_TRAJECTORY.name,
                                           ifc.JOINT_TRAJECTORY.qos)
        self._reward = self.create_publisher(ifc.WALKING_REWARD.type, ifc.WALKING_REWARD.name,
                                             ifc.WALKING_REWARD.qos)
        self._q = self.create_publisher(ifc.WALKING_Q_TABLE.type, ifc.WALKING_Q_TABLE.name,
                                        ifc.WALKING_Q_TABLE.qos)
        self._reset = self.create_client(ifc.SIM_RESET.type, ifc.SIM_RESET.name,
                                         callback_group=self._io)
        self._step = self.create_client(ifc.SIM_STEP.type, ifc.SIM_STEP.name,
                                        callback_group=self._io)
        self._sim_params = self.create_client(ifc.SIM_SET_PARAMETERS.type,
                                              ifc.SIM_SET_PARAMETERS.name,
                                              callback_group=self._io)
        self.create_service(ifc.WALK.type, ifc.WALK.name, self._walk)
        self._publish_q()
        self.get_logger().info(f'ready: seed={config.seed} mature={config.mature}'
                               + (f' q_table_file={self.q_file}' if self.q_file else ''))

    @property
    def config(self) -> WalkingConfig:
        """The parameters in force."""
        return self.learner.config

    def _reconfigure(self, config: WalkingConfig) -> None:
        self.learner.reconfigure(config)

    # ------------------------------------------------------------- sim state
    def _on_joint_states(self, msg) -> None:
        index = {n: i for i, n in enumerate(msg.name)}
        if all(j in index for j in LEG_JOINTS):
            self.legs = [msg.position[index[j]] for j in LEG_JOINTS]
        ns = stamp_ns(msg.header.stamp)
        self.stamp_ns = ns if self.stamp_ns is None else max(self.stamp_ns, ns)
        self.joint_states_count += 1
        self._waiters.check()

    def _on_odom(self, msg) -> None:
        p = msg.pose.pose.position
        self.odom_ns, self.torso_xy = stamp_ns(msg.header.stamp), (p.x, p.y)
        self._waiters.check()

    def _on_fallen(self, msg) -> None:
        self.fallen = bool(msg.data)
        self.fallen_count += 1
        self._waiters.check()

    def _on_object(self, msg) -> None:
        self.object_xy = (msg.point.x, msg.point.y)
        self._waiters.check()

    async def _until(self, predicate, what: str) -> None:
        """Await ``predicate()`` (re-checked on every sim message); raise TimeoutError."""
        timeout = self.config.motion_timeout_s
        if not await self._waiters.until(predicate, timeout):
            raise TimeoutError(f'{what} within {timeout:g} s (is sim_node running?)')

    def _distance(self) -> float:
        return math.hypot(self.object_xy[0] - self.torso_xy[0],
                          self.object_xy[1] - self.torso_xy[1])

    # -------------------------------------------------------------- commands
    async def _call(self, client, request):
        return await call_service(self, client, request, self.config.motion_timeout_s, self._io)

    async def _forward_mature(self) -> None:
        """Set the sim's ``mature`` to this node's (the sim's maturity tie does the physics)."""
        value = ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=self.config.mature)
        request = ifc.SIM_SET_PARAMETERS.type.Request(
            parameters=[Parameter(name='mature', value=value)])
        response = await self._call(self._sim_params, request)
        result = response.results[0] if response.results else None
        if result is None or not result.successful:
            reason = result.reason if result is not None else 'no result'
            raise TimeoutError(f'the sim refused mature={self.config.mature}: {reason}')

    async def _sync(self) -> None:
        """Make sure the sim's state (stamp, legs, torso, object) is known."""
        if self.stamp_ns is None or self.torso_xy is None:
            n = self.fallen_count
            response = await self._call(self._step, ifc.SIM_STEP.type.Request())
            if not response.success:
                raise TimeoutError(f'/sim/step refused: {response.message}')
            await self._until(lambda: self.fallen_count > n and self.legs is not None
                              and self.odom_ns is not None and self.odom_ns >= self.stamp_ns,
                              'no sim state after /sim/step')
        await self._until(lambda: self.object_xy is not None, f'no {ifc.OBJECT_POSE.name}')

    async def _move(self, posture: int) -> bool:
        """Send one posture transition, await its end; return whether the robot fell."""
        c = self.config
        duration = c.transition_s + c.hold_s
        target = [float(v) for v in c.postures_rad()[posture]]
        times = [c.transition_s] + ([duration] if c.hold_s > 0 else [])
        msg = trajectory_message(LEG_JOINTS, times, [target] * len(times))
        end_ns = self.stamp_ns + round(duration * 1e9) - MOTION_END_TOLERANCE_NS
        n = self.fallen_count
        self._traj.publish(msg)
        await self._until(lambda: self.fallen_count > n and self.stamp_ns >= end_ns
                          and self.odom_ns >= end_ns,
                          f'the sim did not finish a {duration:g} s motion to '
                          f'{POSTURE_NAMES[posture]}')
        return self.fallen

    async def _reset_robot(self) -> None:
        n, m = self.fallen_count, self.joint_states_count
        response = await self._call(self._reset, ifc.SIM_RESET.type.Request())
        if not response.success:
            raise TimeoutError(f'/sim/reset failed: {response.message}')
        await self._until(lambda: self.fallen_count > n and self.joint_states_count > m,
                          'no state after /sim/reset')

    # ---------------------------------------------------------------- episode
    async def _walk(self, request, response):
        response.success = False
        # One request at a time: the service's (mutually exclusive) callback group stays held
        # across this coroutine's awaits, so a second request waits for this one.
        try:
            episode = await self._episode()
            response.success = episode.success
            response.message = episode.summary()
        except TimeoutError as exc:
            response.message = f'walking episode aborted: {exc}'
            self.get_logger().error(response.message)
        return response

    async def _episode(self) -> Episode:
        await self._forward_mature()
        await self._sync()
        c = self.config
        state = nearest_posture(c, self.legs)
        episode = Episode(c, self.torso_xy, self.object_xy, self._distance())
        while not episode.done:
            action = self.learner.choose(state)
            fell = await self._move(action)
            terms = episode.transition(self.torso_xy, self._distance(), fell)
            reward = float(sum(terms.values()))
            self.learner.learn(state, action, reward,
                               None if episode.terminal else action)
            self._reward.publish(Float64(data=reward))
            self._publish_q()
            state = action
        if episode.fell:
            await self._reset_robot()
        self.episodes += 1
        if self.q_file:
            self._save(self.q_file)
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
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise ConfigError(f"parameter 'q_table_file': cannot load {path!r}: {exc}.") from exc
        self.get_logger().info(f'loaded the walking Q-table from {path}')

    def _save(self, path: str) -> None:
        tmp = f'{path}.tmp'
        with open(tmp, 'w') as f:
            json.dump({'postures': list(POSTURE_NAMES), 'episodes': self.episodes,
                       'q': self.learner.q.values.tolist()}, f, indent=1)
        os.replace(tmp, path)


def main(args=None):
    """Console script ``walking_node``."""
    raise SystemExit(run_node(WalkingNode, args))


if __name__ == '__main__':
    main()
