"""reaching_node (node name ``reaching``): the predefined (not learned) two-arm reach.

Service ``/reaching/reach`` (std_srvs/Trigger): both arms forward and in, with a trunk lean of
``lean_deg`` (extra hip flexion from the hip angles measured on ``/joint_states``), held, then
arms and hips return (``neony_ros.model.reaching``). success = a hand touched the ball during
the reach: the ``/neony/touch`` the sim publishes at the reach motion's end (true when a hand
touched the ball at any physics step of it). message = what happened.

End of a motion: as the walking node does, the node waits for ``/joint_states`` stamped
t0 + T and for ``/neony/touch`` published once more (the sim publishes touch only at a motion's
end or a reset). A sim that is missing or does not finish within ``motion_timeout_s`` (wall
clock) fails the reach with a message saying so. A node that has not yet seen the sim's state
asks ``/sim/step`` for one control period first.
"""

from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node

from neony_ros import interfaces as ifc
from neony_ros.model.reaching import HIP_JOINTS, reach_motion, ReachingConfig, return_motion
from neony_ros.nodes.messages import MOTION_END_TOLERANCE_NS, stamp_ns, trajectory_message
from neony_ros.nodes.parameters import declare_config
from neony_ros.nodes.process import run_node
from neony_ros.nodes.waiting import call_service, Waiters


class ReachingNode(Node):
    """Runs the predefined reach on request."""

    def __init__(self, **node_kwargs):
        super().__init__('reaching', **node_kwargs)
        self.config = declare_config(self, ReachingConfig, self._reconfigure)
        self.stamp_ns = None
        self.hips = None
        self.touch = None
        self.touch_count = 0
        self._io = ReentrantCallbackGroup()
        self._waiters = Waiters(self, self._io)
        self.create_subscription(ifc.JOINT_STATES.type, ifc.JOINT_STATES.name,
                                 self._on_joint_states, ifc.JOINT_STATES.qos,
                                 callback_group=self._io)
        self.create_subscription(ifc.TOUCH.type, ifc.TOUCH.name, self._on_touch, ifc.TOUCH.qos,
                                 callback_group=self._io)
        self._traj = self.create_publisher(ifc.JOINT_TRAJECTORY.type, ifc.JOINT_TRAJECTORY.name,
                                           ifc.JOINT_TRAJECTORY.qos)
        self._step = self.create_client(ifc.SIM_STEP.type, ifc.SIM_STEP.name,
                                        callback_group=self._io)
        self.create_service(ifc.REACH.type, ifc.REACH.name, self._reach)
        self.get_logger().info(f'ready: lean={self.config.lean_deg:g} deg')

    def _reconfigure(self, config: ReachingConfig) -> None:
        self.config = config

    def _on_joint_states(self, msg) -> None:
        index = {n: i for i, n in enumerate(msg.name)}
        if all(j in index for j in HIP_JOINTS):
            self.hips = [msg.position[index[j]] for j in HIP_JOINTS]
        ns = stamp_ns(msg.header.stamp)
        self.stamp_ns = ns if self.stamp_ns is None else max(self.stamp_ns, ns)
        self._waiters.check()

    def _on_touch(self, msg) -> None:
        self.touch = bool(msg.data)
        self.touch_count += 1
        self._waiters.check()

    async def _until(self, predicate, what: str) -> None:
        timeout = self.config.motion_timeout_s
        if not await self._waiters.until(predicate, timeout):
            raise TimeoutError(f'{what} within {timeout:g} s (is sim_node running?)')

    async def _move(self, names, times, positions, what: str) -> bool:
        """Send one motion, await its end; return the motion's /neony/touch."""
        msg = trajectory_message(names, times, positions)
        end_ns = self.stamp_ns + round(float(times[-1]) * 1e9) - MOTION_END_TOLERANCE_NS
        n = self.touch_count
        self._traj.publish(msg)
        await self._until(lambda: self.touch_count > n and self.stamp_ns >= end_ns,
                          f'the sim did not finish the {what}')
        return self.touch

    async def _reach(self, request, response):
        response.success = False
        # One request at a time: the service's (mutually exclusive) callback group stays held
        # across this coroutine's awaits, so a second request waits for this one.
        try:
            if self.stamp_ns is None or self.hips is None:
                n = self.touch_count
                await call_service(self, self._step, ifc.SIM_STEP.type.Request(),
                                   self.config.motion_timeout_s, self._io)
                await self._until(lambda: self.touch_count > n and self.hips is not None,
                                  'no sim state after /sim/step')
            hips = list(self.hips)
            touched = await self._move(*reach_motion(self.config, hips), 'reach')
            await self._move(*return_motion(self.config, hips), 'return of the arms')
            response.success = bool(touched)
            response.message = 'touched the object' if touched else 'did not touch the object'
        except TimeoutError as exc:
            response.message = f'reach aborted: {exc}'
            self.get_logger().error(response.message)
        return response


def main(args=None):
    """Console script ``reaching_node``."""
    raise SystemExit(run_node(ReachingNode, args))


if __name__ == '__main__':
    main()
