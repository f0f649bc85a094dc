"""decision_node (node name ``decision``): the top of the paper's hierarchy.

Service ``/decision/act`` (std_srvs/Trigger) runs one trial: discretise ``/object/distance``,
pick ``reach``/``walk``/``none`` by softmax over Q at the temperature the current frustration
gives, call the module services (``walk`` then, on success, ``reach``), learn from the outcome
(ignoring negative errors while elated), and answer success = outcome, message = the option.

Synchronisation: the trial that follows trial k waits (up to ``input_timeout_s``) until
``/affect/state`` echoes (run, k), the outcome of trial k of this node's run, so a choice
never uses a stale frustration or elation. Until the echo arrives the outcome of trial k is
sent again every ``RESEND_S`` (at once when the affect state shows another run or an older
trial than k-1): an affect node that was restarted, or started after the outcome was sent,
integrates it and trials go on; one that has it already ignores the copy and echoes again.
The run id, drawn at start-up, tells a restarted decision node's trials from the previous
run's.

``/decision/inputs`` ``[distance_m, affect_trial, frustration, elation]`` acknowledges the inputs
held: republished whenever one changes outside a trial (a placement, a reset, an affect echo),
and within a trial only once, at its end, if the distance changed (every walking motion
changes it, and nobody awaits an acknowledgement while ``/decision/act`` runs).

A module service that is missing or does not answer within ``module_timeout_s`` aborts
the trial: it fails, is logged, and is not learned from.
"""

import secrets

from rclpy.callback_groups import ReentrantCallbackGroup
from std_msgs.msg import Float64, Int32MultiArray, MultiArrayDimension, String

from neony_ros import names
from neony_ros.model.decision import DecisionConfig, DecisionModule, OPTIONS
from neony_ros.names import Outcome, SEED_MAX
from neony_ros.ros import topics as ifc
from neony_ros.ros.counting import CountedNode
from neony_ros.ros.messages import labelled_array
from neony_ros.ros.parameters import declare_config
from neony_ros.ros.process import end_process, run_node
from neony_ros.ros.waiting import call_service, STEADY, Waiters

Q_LABELS = ('distance_state', 'option:' + ','.join(OPTIONS))
# Wall-clock period (s) of sending the last outcome again while its affect echo is missing.
RESEND_S = 0.25


class DecisionNode(CountedNode):
    """Holds the :class:`DecisionModule`; runs trials on request."""

    def __init__(self, **node_kwargs):
        super().__init__('decision', **node_kwargs)
        self.module = DecisionModule(declare_config(self, DecisionConfig, self._reconfigure))
        self.trial = 0
        # Identifies this run's outcomes (not seeded: two starts must differ; no result uses it).
        self.run = secrets.randbelow(SEED_MAX) + 1  # 1 to 2**31 - 1: a positive int32
        self.distance_m = None
        self._in_trial = False  # inside /decision/act (the distance changes with every motion)
        self.affect = None  # (run, trial, frustration, elated) from the latest /affect/state
        self._last_outcome = None  # the /decision/outcome of the last finished trial
        # Everything awaited inside the service callback lives in its own reentrant group: the
        # service's default (mutually exclusive) group stays held across its awaits.
        self._io = ReentrantCallbackGroup()
        self._waiters = Waiters(self)
        ifc.subscribe(self, ifc.OBJECT_DISTANCE, self._on_distance, self._io)
        # Newest only: the affect node's start-up state, replayed late to the transient-local
        # reader, must not replace the elation the experimenter set just after (make bench).
        ifc.subscribe(self, ifc.AFFECT_STATE, self._on_affect, self._io, newest_only=True)
        self._choice = ifc.advertise(self, ifc.CHOICE)
        self._reward = ifc.advertise(self, ifc.REWARD)
        self._q = ifc.advertise(self, ifc.Q_VALUES)
        self._outcome = ifc.advertise(self, ifc.OUTCOME)
        self._inputs = ifc.advertise(self, ifc.DECISION_INPUTS)
        self._module_clients = {
            s.name: self.create_client(s.type, s.name, callback_group=self._io)
            for s in (ifc.REACH, ifc.WALK)}
        self.create_service(ifc.DECISION_ACT.type, ifc.DECISION_ACT.name, self._act)
        self._publish_q()
        self.get_logger().info(f'ready: seed={self.module.config.seed}')

    def _reconfigure(self, config: DecisionConfig) -> None:
        self.module.reconfigure(config)

    def _on_distance(self, msg: Float64) -> None:
        self.distance_m = msg.data
        if not self._in_trial:  # within a trial nobody awaits an acknowledgement: at its end
            self._publish_inputs()
        self._waiters.check()

    async def _distance(self):
        """Return the latest object distance, awaiting the first one; None on a timeout."""
        await self._waiters.until(lambda: self.distance_m is not None,
                                  self.module.config.input_timeout_s)
        return self.distance_m

    def _on_affect(self, msg) -> None:
        if len(msg.data) != len(names.AFFECT_STATE_FIELDS):
            self.get_logger().error(
                f'ignored a {ifc.AFFECT_STATE.name} message with {len(msg.data)} values; '
                f'expected [{", ".join(names.AFFECT_STATE_FIELDS)}].')
            return
        state = dict(zip(names.AFFECT_STATE_FIELDS, msg.data))
        self.affect = (int(state['run']), int(state['trial']), float(state['frustration']),
                       bool(state['elation'] > 0.5))
        self._publish_inputs()
        self._waiters.check()

    async def _fresh_affect(self):
        """Return (frustration, elated) in force after the last finished trial, or None.

        Before the first trial any affect state will do; after trial k only the echo of
        (run, k). The outcome of trial k is sent again until that echo arrives (see above).
        """
        run, trial = self.run, self.trial
        timeout_s = self.module.config.input_timeout_s
        if trial == 0:
            fresh = await self._waiters.until(lambda: self.affect is not None, timeout_s)
            return self.affect[2:] if fresh else None

        def echoed():
            return self.affect is not None and self.affect[:2] == (run, trial)

        deadline = STEADY.now().nanoseconds + int(timeout_s * 1e9)
        if not echoed() and self.affect is not None and self.affect[:2] != (run, trial - 1):
            self._outcome.publish(self._last_outcome)  # a restarted or a late affect node
        while True:
            left = (deadline - STEADY.now().nanoseconds) * 1e-9
            if left <= 0.0:
                return None
            if await self._waiters.until(echoed, min(left, RESEND_S)):
                return self.affect[2:]
            self._outcome.publish(self._last_outcome)

    async def _call(self, service: ifc.Service) -> bool:
        client = self._module_clients[service.name]
        response = await call_service(self, client, service.type.Request(),
                                      self.module.config.module_timeout_s)
        return bool(response.success)

    async def _act(self, request, response):
        self._in_trial = True
        distance_m = self.distance_m
        try:
            return await self._trial(response)
        finally:
            self._in_trial = False
            if self.distance_m != distance_m:
                self._publish_inputs()

    async def _trial(self, response):
        response.success = False
        distance_m = await self._distance()
        if distance_m is None:
            response.message = (f'no {ifc.OBJECT_DISTANCE.name} within '
                                f'{self.module.config.input_timeout_s:g} s (is sim_node '
                                'running?): no trial was run.')
            self.get_logger().error(response.message)
            return response
        try:
            state = self.module.state_of(distance_m)
        except ValueError as exc:
            response.message = str(exc)
            self.get_logger().error(response.message)
            return response
        affect = await self._fresh_affect()
        if affect is None:
            response.message = (
                f'no {ifc.AFFECT_STATE.name} update for trial {self.trial} within '
                f'{self.module.config.input_timeout_s:g} s (is affect_node running?): '
                'no trial was run.')
            self.get_logger().error(response.message)
            return response
        frustration, elated = affect
        option = self.module.choose(state, frustration)
        response.message = option
        try:
            success = None
            if option == 'reach':
                success = await self._call(ifc.REACH)
            elif option == 'walk':
                success = await self._call(ifc.WALK)
                if success:
                    success = await self._call(ifc.REACH)
        except TimeoutError as exc:
            self.get_logger().error(f"trial {self.trial + 1} ('{option}') aborted: {exc}")
            return response
        outcome = self.module.outcome_of(option, success)
        reward = self.module.learn(state, option, outcome, elated)
        self.trial += 1
        self._last_outcome = Int32MultiArray(layout=_vector_layout(names.OUTCOME_FIELDS),
                                             data=[self.trial, int(outcome), self.run, state])
        self._outcome.publish(self._last_outcome)
        self._choice.publish(String(data=option))
        self._reward.publish(Float64(data=reward))
        self._publish_q()
        response.success = outcome == Outcome.SUCCESS
        return response

    def _publish_inputs(self) -> None:
        """Acknowledge the inputs now held, so a caller can wait for a placement to arrive."""
        _, trial, f, elated = self.affect if self.affect is not None else (0, -1, float('nan'),
                                                                           False)
        d = self.distance_m if self.distance_m is not None else float('nan')
        self._inputs.publish(labelled_array([d, trial, f, float(elated)],
                                            [','.join(names.DECISION_INPUTS_FIELDS)]))

    def _publish_q(self) -> None:
        self._q.publish(labelled_array(self.module.q.values, Q_LABELS))


def _vector_layout(fields):
    msg = Int32MultiArray()
    msg.layout.dim.append(MultiArrayDimension(label=','.join(fields), size=len(fields),
                                              stride=len(fields)))
    return msg.layout


def main(args=None):
    """Console script ``decision_node``."""
    end_process(run_node(DecisionNode, args))


if __name__ == '__main__':
    main()
