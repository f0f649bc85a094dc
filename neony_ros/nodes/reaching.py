"""reaching_node (node name ``reaching``): the predefined (not learned) two-arm reach.

Service ``/reaching/reach`` (std_srvs/Trigger): both arms forward and in, with a trunk lean of
``lean_deg`` (extra hip flexion on top of the COMMANDED hip targets, the sim's latched
``/neony/joint_targets``; never the measured angles, which a settling trunk shifts a little
after every motion), held, then arms and hips return to exactly those targets
(``neony_ros.model.reaching``), so any number of reaches in a row leave the posture unchanged.
success = a hand touched the ball during the reach: the ``touched`` of that motion's own result
(``/neony/motion_result/reaching``, true when a hand touched the ball at any physics step of
it).
message = what happened.

Both motions go through the shared :class:`~neony_ros.ros.sim_client.SimClient`: each is
over when its own result arrives. A sim that is missing or does not finish within
``motion_timeout_s`` (wall clock) fails the reach with a message saying so.
"""


from neony_ros.joints import HIP_PITCH_JOINT_NAMES
from neony_ros.model.reaching import reach_motion, ReachingConfig, return_motion
from neony_ros.ros import topics as ifc
from neony_ros.ros.counting import CountedNode
from neony_ros.ros.parameters import declare_config
from neony_ros.ros.process import end_process, run_node
from neony_ros.ros.sim_client import SimClient, SimError


class ReachingNode(CountedNode):
    """Runs the predefined reach on request."""

    def __init__(self, **node_kwargs):
        super().__init__('reaching', **node_kwargs)
        self.config = declare_config(self, ReachingConfig, self._reconfigure)
        self.sim = SimClient(self)
        #: Outcomes of the last reach's two motions (reach, return), for callers and tests.
        self.last_outcomes = ()
        self.create_service(ifc.REACH.type, ifc.REACH.name, self._reach)
        self.get_logger().info(f'ready: lean={self.config.lean_deg:g} deg')

    def _reconfigure(self, config: ReachingConfig) -> None:
        self.config = config

    async def _reach(self, request, response):
        response.success = False
        # One request at a time: the service's (mutually exclusive) callback group stays held
        # across this coroutine's awaits, so a second request waits for this one.
        c = self.config
        try:
            targets = await self.sim.targets(c.motion_timeout_s)
            hips = [targets[j] for j in HIP_PITCH_JOINT_NAMES]
            reach = await self.sim.move(*reach_motion(c, hips), 'reach', c.motion_timeout_s)
            back = await self.sim.move(*return_motion(c, hips), 'return of the arms',
                                       c.motion_timeout_s)
            self.last_outcomes = (reach, back)
            response.success = bool(reach.touched)
            response.message = 'touched the object' if reach.touched else \
                'did not touch the object'
            if reach.fell or back.fell:
                response.message += '; the robot fell'
        except SimError as exc:
            response.message = f'reach aborted: {exc}'
            self.get_logger().error(response.message)
        return response


def main(args=None):
    """Console script ``reaching_node``."""
    end_process(run_node(ReachingNode, args))


if __name__ == '__main__':
    main()
