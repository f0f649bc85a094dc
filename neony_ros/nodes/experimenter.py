"""experimenter_node (node name ``experimenter``): runs the paper's protocols through the graph.

The schedule comes from :mod:`neony_ros.model.protocol` (robot protocol, paper Sec. V; infant
protocol, paper Sec. II). Per trial: ``/sim/reset`` (the start pose), place the ball on
``/object/place`` at the trial's jittered offset from where the torso stands after a reset,
wait until the decision node acknowledges that placement, publish ``/experiment/trial``
``[epoch, trial_in_epoch]``, call ``/decision/act`` once.

Synchronisation (explicit, never by sleeping): in another process the decision node may see a
new ``/object/distance`` later than this node does. The decision node republishes the inputs it
holds on ``/decision/inputs`` ``[distance_m, affect_trial, frustration, elation]`` whenever one
changes outside a trial; after a placement this node waits for a message that arrived after the
placement was sent and carries the placement's distance (to 1e-9 m) and, when the condition
fixes it, the elation it set. Only then is ``/decision/act`` called, so a choice is always made
for this trial's placement and elation, never the previous one's.

Onset and conditions are parameters of other nodes, set through their parameter services:
``mature`` of the walking node (and the sim's, so the maturity tie changes at once even before
the next walk), ``elation_mode`` of the affect node and, in the infant protocol, ``interest``
of the decision node (the group's heightened interest in distal objects). Publishes
``/experiment/epoch`` at every epoch start, ``/experiment/condition`` and
``/experiment/protocol`` (latched),
``/experiment/done`` (latched; true at the end, false when a run stopped on an error) and, for
the infant protocol, ``/experiment/reach_rates`` (latched, percent, dims ``distance_cm`` x
``time``). One log line per epoch gives its choice shares and those so far.
"""

import math
import time

from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.parameter import Parameter
from std_msgs.msg import Bool, Int32, Int32MultiArray, MultiArrayDimension, String

from neony_ros import names
from neony_ros.model import protocol as proto
from neony_ros.model.decision import OPTIONS
from neony_ros.params import UsageError
from neony_ros.physics.robot import arm_length_m, Robot
from neony_ros.ros import topics as ifc
from neony_ros.ros.counting import CountedNode
from neony_ros.ros.messages import labelled_array, place_message
from neony_ros.ros.parameters import declare_config
from neony_ros.ros.process import end_process, run_node
from neony_ros.ros.waiting import call_service, sleep, STEADY, Waiters

#: A parameter set that gets no answer within this long is asked again, the wait doubling
#: (within start_timeout_s): an answer lost at start-up cost the whole run (docs/known-issues.md).
SET_RETRY_S = 1.0

def _param_message(name: str, value):
    return Parameter(name, value=value).to_parameter_msg()


class ExperimentAborted(RuntimeError):
    """A peer refused or did not answer: the run stops with this sentence."""


class ExperimenterNode(CountedNode):
    """Runs one protocol run (a schedule of trials) once its peers are up."""

    def __init__(self, **node_kwargs):
        super().__init__('experimenter', **node_kwargs)
        self.config = c = declare_config(self, proto.ExperimenterConfig)
        robot = Robot()  # the package's model, in its stand pose: where a reset puts the torso
        self.robot_arm_m = arm_length_m(robot.model)
        self.torso_xy = tuple(float(v) for v in robot.torso_position()[:2])
        self.scale = proto.infant_scale(self.robot_arm_m, c.infant_arm_m)
        try:
            self.trials = proto.schedule(c, self.robot_arm_m)
        except ValueError as exc:  # parameters that are each in range but not together
            raise UsageError(f'experimenter: {exc}') from None
        self.condition_name = c.condition if c.protocol == 'robot' else c.group
        self.records = []  # (Trial, choice, success) per finished trial
        self.reach_rates = None
        self.done = None  # True when finished, False when aborted
        self.failure = None
        self.wall_s = {}  # epoch -> wall seconds
        # Set by main(): the process ends when the run stops on an error (or, with
        # exit_when_done, when it is done). In a shared in-process graph it never does.
        self.process_exit = False
        # Latest acknowledgement from the decision node, and how many have arrived.
        self.inputs = None
        self.inputs_count = 0
        self.sim_distance_m = None  # the sim's last /object/distance, read for a failure's message
        self._place_matched = False  # the first placement has waited for its readers
        self._io = ReentrantCallbackGroup()
        self._waiters = Waiters(self)
        ifc.subscribe(self, ifc.DECISION_INPUTS, self._on_inputs, callback_group=self._io)
        # Only a failure's message names it: polled, not woken by every motion's end.
        self._distance = ifc.poll(self, ifc.OBJECT_DISTANCE)
        self._pub = {t.name: ifc.advertise(self, t) for t in (
            ifc.EXPERIMENT_EPOCH, ifc.EXPERIMENT_TRIAL, ifc.EXPERIMENT_CONDITION,
            ifc.EXPERIMENT_PROTOCOL, ifc.EXPERIMENT_DONE, ifc.EXPERIMENT_REACH_RATES,
            ifc.OBJECT_PLACE)}
        self._peers = {s.name: self.create_client(s.type, s.name, callback_group=self._io)
                       for s in (ifc.SIM_RESET, ifc.DECISION_ACT, ifc.SIM_SET_PARAMETERS,
                                 ifc.WALKING_SET_PARAMETERS, ifc.AFFECT_SET_PARAMETERS,
                                 ifc.DECISION_SET_PARAMETERS)}
        self._pub[ifc.EXPERIMENT_PROTOCOL.name].publish(String(data=c.protocol))
        self._pub[ifc.EXPERIMENT_CONDITION.name].publish(String(data=self.condition_name))
        self._start = self.create_timer(0.0, self._run, clock=STEADY,
                                        callback_group=MutuallyExclusiveCallbackGroup())
        epochs = sorted({t.epoch for t in self.trials})
        what = f'condition={c.condition}' if c.protocol == 'robot' else f'group={c.group}'
        self.get_logger().info(
            f'ready: protocol={c.protocol} {what} seed={c.seed}: {len(self.trials)} trials in '
            f'{len(epochs)} epochs'
            + (f', scale {self.scale:.3f} (robot arm {self.robot_arm_m:.3f} m / infant arm '
               f'{c.infant_arm_m:g} m)' if c.protocol == 'infant' else ''))

    # ------------------------------------------------------------- inputs
    def _on_inputs(self, msg) -> None:
        if len(msg.data) != len(names.DECISION_INPUTS_FIELDS):
            self.get_logger().error(
                f'ignored a {ifc.DECISION_INPUTS.name} message with {len(msg.data)} values; '
                f'expected [{", ".join(names.DECISION_INPUTS_FIELDS)}].')
            return
        self.inputs = tuple(msg.data)
        self.inputs_count += 1
        self._waiters.check()

    # ----------------------------------------------------------- services
    async def _call(self, service: ifc.Service, request, timeout_s=None, retry_s=None):
        try:
            return await call_service(self, self._peers[service.name], request,
                                      timeout_s or self.config.service_timeout_s, retry_s,
                                      self.get_logger().warning)
        except TimeoutError as exc:
            raise ExperimentAborted(str(exc)) from exc

    async def _set(self, service: ifc.Service, name: str, value) -> None:
        request = service.type.Request(parameters=[_param_message(name, value)])
        # Setting a parameter twice is setting it once: asked again when an answer is lost.
        response = await self._call(service, request, self.config.start_timeout_s,
                                    retry_s=SET_RETRY_S)
        result = response.results[0] if response.results else None
        if result is None or not result.successful:
            reason = result.reason if result is not None else 'no result'
            raise ExperimentAborted(f'{service.name} refused {name}={value!r}: {reason}')

    async def _set_maturity(self, mature: bool) -> None:
        # The walking node's 'mature' is the switch; the sim's is set too so the maturity tie
        # (the young robot's, and the infant's seat belt) changes now, not at the next walk.
        await self._set(ifc.WALKING_SET_PARAMETERS, 'mature', mature)
        await self._set(ifc.SIM_SET_PARAMETERS, 'mature', mature)

    async def _matched(self, publisher, parameter: str, hint: str, deadline: float) -> None:
        """Await as many matched subscriptions of ``publisher`` as ``parameter`` wants."""
        wanted = getattr(self.config, parameter)
        while publisher.get_subscription_count() < wanted:
            left = deadline - time.monotonic()
            if left <= 0.0:
                raise ExperimentAborted(
                    f'{publisher.topic_name} has {publisher.get_subscription_count()} matched '
                    f'subscription(s) after {self.config.start_timeout_s:g} s; {parameter} '
                    f'wants {wanted} ({hint}).')
            await sleep(self, min(0.005, left))

    async def _place(self, trial: proto.Trial, expected_elated) -> None:
        """Reset the robot, place the ball, await the decision's acknowledgement."""
        response = await self._call(ifc.SIM_RESET, ifc.SIM_RESET.type.Request())
        if not response.success:
            raise ExperimentAborted(f'/sim/reset failed: {response.message}')
        x0, y0 = self.torso_xy
        target = trial.placed_distance_m
        n = self.inputs_count
        place = place_message(x0 + trial.dx_m, y0 + trial.dy_m, self.config.object_height_m)

        def acknowledged():
            if self.inputs_count <= n or self.inputs is None:
                return False
            d, _trial, _f, elated = self.inputs
            if not abs(d - target) <= proto.PLACED_MATCH_M:
                return False
            return expected_elated is None or (elated > 0.5) == expected_elated

        timeout = self.config.start_timeout_s
        publisher = self._pub[ifc.OBJECT_PLACE.name]
        deadline = time.monotonic() + timeout
        if not self._place_matched:
            # The first placement (and trial) waits for every expected reader (the sim's, a
            # recorder's, the launcher's): these publishers are new to the graph and each
            # reader matches them in its own time.
            await self._matched(publisher, 'place_subscribers', 'is sim_node running, and the '
                                'recorder if one was counted?', deadline)
            await self._matched(self._pub[ifc.EXPERIMENT_TRIAL.name], 'trial_subscribers',
                                'is the launcher or recorder that was counted running?',
                                deadline)
            self._place_matched = True
        ok = False
        # A placement sent before the sim has matched this publisher would be lost: send it
        # once the sim subscribes, and again each second until acknowledged (placing the ball
        # where it already is changes nothing).
        while not ok and time.monotonic() < deadline:
            if publisher.get_subscription_count() > 0:
                publisher.publish(place)
            ok = await self._waiters.until(acknowledged, min(1.0, deadline - time.monotonic()))
        if not ok:
            latest = self._distance.take_latest()
            if latest is not None:
                self.sim_distance_m = latest.data
            sim = 'none' if self.sim_distance_m is None else f'{self.sim_distance_m:.6f} m'
            held = 'nothing' if self.inputs is None else \
                f'distance {self.inputs[0]:.6f} m, elation {self.inputs[3]:g}'
            raise ExperimentAborted(
                f'the decision node did not acknowledge trial {trial.epoch}.{trial.index} '
                f'(ball at {target:.6f} m, elation {expected_elated}) within {timeout:g} s: '
                f'it holds {held}; the sim last reported {sim} (is decision_node running, and '
                'does the sim use the package model?).')

    # ---------------------------------------------------------------- run
    async def _run(self) -> None:
        self._start.cancel()
        try:
            await self._protocol()
            self.done = True
        except ExperimentAborted as exc:
            self.failure = str(exc)
            self.done = False
            self.get_logger().error(f'run stopped: {exc}')
        self._pub[ifc.EXPERIMENT_DONE.name].publish(Bool(data=bool(self.done)))
        if self.process_exit and (self.config.exit_when_done or not self.done):
            self.context.try_shutdown()  # ends the spin of main(), which gives the exit code

    async def _protocol(self) -> None:
        c = self.config
        mature = elation = interest = None
        epoch = None
        n_epochs = len({t.epoch for t in self.trials})
        epoch_start = time.monotonic()
        first_elated = None  # records index after the first elated walking trial of a life
        for trial in self.trials:
            if trial.after_elation is not None and first_elated is not None \
                    and len(self.records) - first_elated >= trial.after_elation:
                continue  # this stage of life is reached: on to the seated test
            if trial.epoch != epoch:
                if epoch is not None:
                    self._progress(epoch, n_epochs, time.monotonic() - epoch_start)
                    if epoch == 0 and c.infant_history == 'life':
                        self._log_life(first_elated)
                epoch, epoch_start = trial.epoch, time.monotonic()
                self._pub[ifc.EXPERIMENT_EPOCH.name].publish(Int32(data=epoch))
            # A life changes maturity within its epoch 0: settings follow each trial.
            if trial.mature != mature:
                await self._set_maturity(trial.mature)
                if mature is not None:
                    where = f'epoch {epoch}' if trial.index == 1 else \
                        f'trial {epoch}.{trial.index}'
                    self.get_logger().info(
                        f'walking onset before {where}' if trial.mature else
                        f'seated (mature false) before {where}')
                mature = trial.mature
            if trial.elation_mode != elation:
                await self._set(ifc.AFFECT_SET_PARAMETERS, 'elation_mode', trial.elation_mode)
                elation = trial.elation_mode
            if trial.interest is not None and trial.interest != interest:
                await self._set(ifc.DECISION_SET_PARAMETERS, 'interest', trial.interest)
                interest = trial.interest
            expected = {'on': True, 'off': False}.get(elation)
            await self._place(trial, expected)
            self._pub[ifc.EXPERIMENT_TRIAL.name].publish(_int_array(
                [trial.epoch, trial.index], names.EXPERIMENT_TRIAL_FIELDS))
            response = await self._call(ifc.DECISION_ACT, ifc.DECISION_ACT.type.Request())
            if response.message not in OPTIONS:
                raise ExperimentAborted(f'/decision/act refused trial {trial.epoch}.'
                                        f'{trial.index}: {response.message}')
            self.records.append((trial, response.message, bool(response.success)))
            if (trial.after_elation is not None and first_elated is None
                    and response.message == 'walk' and response.success
                    and await self._elated_after(len(self.records))):
                first_elated = len(self.records)
        self._progress(epoch, n_epochs, time.monotonic() - epoch_start)
        if c.protocol == 'infant':
            self._publish_reach_rates()
        else:
            after = [ch for t, ch, _ in self.records if t.mature]
            shares = proto.choice_shares(after)
            self.get_logger().info('after onset: ' + _shares_text(shares)
                                   + f' over {len(after)} trials')

    async def _elated_after(self, k: int) -> bool:
        """Await the affect's update for this run's trial ``k``; return whether it is elated."""
        timeout = self.config.start_timeout_s
        if not await self._waiters.until(
                lambda: self.inputs is not None and self.inputs[1] >= k, timeout):
            raise ExperimentAborted(
                f"the decision node did not pass on the affect node's update for trial {k} "
                f'within {timeout:g} s (is affect_node running?).')
        return self.inputs[3] > 0.5

    def _log_life(self, first_elated) -> None:
        """Say where the group's life ended (history 'life')."""
        lived = sum(t.epoch == 0 for t, _, _ in self.records)
        if first_elated is not None:
            self.get_logger().info(
                f'life of {self.config.group}: first elated walk at trial {first_elated}; '
                f'seated after {lived} trials')
        elif self.records and self.records[-1][0].after_elation is not None:
            self.get_logger().warning(
                f'life of {self.config.group}: never elated after a walk within '
                f'{self.config.epochs} epochs; seated at their end ({lived} trials)')
        else:
            self.get_logger().info(f'life of {self.config.group}: seated after {lived} trials')

    def _progress(self, epoch: int, n_epochs: int, wall_s: float) -> None:
        self.wall_s[epoch] = wall_s
        this = [ch for t, ch, _ in self.records if t.epoch == epoch]
        so_far = [ch for _, ch, _ in self.records]
        if self.config.protocol == 'robot':
            name = f'epoch {epoch}/{self.config.epochs}' + (
                ' (mature)' if epoch > self.config.onset_epoch else ' (young)')
        else:
            name = 'prior experience' if epoch == 0 else \
                f'time {epoch}/{self.config.infant_repetitions}'
        self.get_logger().info(f'{name}: {_shares_text(proto.choice_shares(this))}; so far '
                               f'{_shares_text(proto.choice_shares(so_far))} '
                               f'({len(so_far)} trials, {wall_s:.1f} s)')

    def _publish_reach_rates(self) -> None:
        trials = [t for t, _, _ in self.records]
        choices = [ch for _, ch, _ in self.records]
        rates = proto.reach_rates(trials, choices, self.config.infant_repetitions)
        self.reach_rates = rates
        labels = ('distance_cm:' + ','.join(str(d) for d in proto.INFANT_DISTANCES_CM),
                  'time:' + ','.join(str(k) for k in range(1, rates.shape[1] + 1)))
        self._pub[ifc.EXPERIMENT_REACH_RATES.name].publish(labelled_array(rates, labels))
        for cm, row in zip(proto.INFANT_DISTANCES_CM, rates):
            cells = ' '.join('  -  ' if math.isnan(v) else f'{v:5.1f}' for v in row)
            self.get_logger().info(f'reach % at {cm} cm ({cm / 100 * self.scale:.3f} m), '
                                   f'time 1..{rates.shape[1]}: {cells}')


def _shares_text(shares) -> str:
    return ' '.join(f'{o} {shares[o]:.2f}' for o in OPTIONS)


def _int_array(values, fields) -> Int32MultiArray:
    msg = Int32MultiArray(data=[int(v) for v in values])
    msg.layout.dim.append(MultiArrayDimension(label=','.join(fields), size=len(fields),
                                              stride=len(fields)))
    return msg


def main(args=None):
    """Console script ``experimenter_node``: exit 1 when the run stopped on an error."""
    made = []

    def make():
        made.append(ExperimenterNode())
        made[-1].process_exit = True
        return made[-1]
    code = run_node(make, args)
    if code == 0 and made and made[0].done is False:
        code = 1
    end_process(code)


if __name__ == '__main__':
    main()
