"""The one client of the sim node that the walking and reaching nodes share.

A motion is a ``/neony/joint_trajectory`` message whose ``header.frame_id`` is a command id
this client chooses (``<node>/<nonce>/<n>``: unique per client instance, so two commanders
never take each other's results). The sim answers every trajectory with one
``/neony/motion_result`` (diagnostic_msgs/DiagnosticStatus, ``name`` = that id; for the
package's walking and reaching nodes on their own ``/neony/motion_result/<node>``, so a module
hears only its own motions): done, rejected or cancelled, and for a done motion the state it
ended in (touched, fell, advance, the torso pose, the ball, the joint targets then in force, the
end stamp). A motion is over when ITS result arrives, and its outcome is that one message: no
counting of other topics, no comparison of cached stamps, so a sim that restarts (its clock back
at 0) or a second commander changes nothing.

Motions are built from the COMMANDED joint targets, never from measured angles: a trunk still
settling when a lockstep motion ends would otherwise shift every motion a little, and reaches in
a row drift until the robot falls. After a motion they are the ones its result carries; before
a motion sequence they are read from the sim's latched ``/neony/joint_targets``, whose readers
are polled (never woken per sample: that topic changes with every motion of every module, and
a reset or another commander changes it too), so a module's hot path is its own results only.

A trajectory the sim has not received (a sim that was restarted and whose subscription is not
matched yet: DDS delivers a volatile message only to readers matched when it is written) is
resent every ``RESEND_S`` of wall time with the same id until its result arrives; the sim runs
each id once and answers a repeated id with the stored result. Every wait is bounded by a
wall-clock timeout; failures raise :class:`SimError` with one sentence.
"""

from dataclasses import dataclass
import struct
import uuid

from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node

from neony_ros import names
from neony_ros.joints import ARM_JOINT_NAMES, LEG_JOINT_NAMES
from neony_ros.ros import topics as ifc
from neony_ros.ros.messages import place_message, stamp_ns, trajectory_message
from neony_ros.ros.waiting import call_service, sleep, STEADY, Waiters
from neony_ros.ros.wire import decode_diagnostic_status

#: Wall time (s) after which a trajectory without a result is sent again (same id).
RESEND_S = 0.5
#: Wall time (s) between two looks while a sim's first answer is awaited.
POLL_S = 0.005


class SimError(RuntimeError):
    """The sim did not do what was asked; the message is one sentence for the user."""


@dataclass(frozen=True)
class MotionOutcome:
    """What one motion did and the state it left, from its ``/neony/motion_result``."""

    command_id: str
    touched: bool
    fell: bool
    #: Forward (world x) displacement of the torso over the motion (m).
    advance_m: float
    start_xy: tuple
    end_xy: tuple
    #: Torso height (m) and orientation (unit quaternion w, x, y, z) at the motion's end.
    end_z_m: float
    end_quaternion: tuple
    #: Torso heading (yaw about world z, rad) at the motion's end.
    end_yaw_rad: float
    object_xy: tuple
    object_z_m: float
    #: Horizontal torso-to-ball distance at the end (m): the decision module's input.
    object_distance_m: float
    start_ns: int
    end_ns: int
    #: The joint targets in force after the motion (joint name -> rad).
    targets: dict

    @classmethod
    def from_values(cls, command_id: str, values: dict) -> 'MotionOutcome':
        """Read a ``done`` result's key/values (see ``interfaces.MOTION_RESULT_KEYS``)."""
        def xy(prefix):
            return (float(values[f'{prefix}_x_m']), float(values[f'{prefix}_y_m']))
        targets = {j: float(values[k]) for j, k in zip(
            LEG_JOINT_NAMES + ARM_JOINT_NAMES, names.MOTION_RESULT_TARGET_KEYS, strict=True)}
        return cls(command_id=command_id, touched=values['touched'] == 'true',
                   fell=values['fell'] == 'true', advance_m=float(values['advance_m']),
                   start_xy=xy('start'), end_xy=xy('end'), end_z_m=float(values['end_z_m']),
                   end_quaternion=tuple(float(values[f'end_q{c}']) for c in 'wxyz'),
                   end_yaw_rad=float(values['end_yaw_rad']), object_xy=xy('object'),
                   object_z_m=float(values['object_z_m']),
                   object_distance_m=float(values['object_distance_m']),
                   start_ns=int(values['start_stamp_ns']), end_ns=int(values['end_stamp_ns']),
                   targets=targets)


class SimClient:
    """Send motions and await their own results; read the targets; reset, place, set maturity.

    Create it in the node's constructor; its subscriptions and clients share one reentrant
    callback group, so coroutine service callbacks of the node can await it.
    """

    def __init__(self, node: Node):
        self._node = node
        self.group = ReentrantCallbackGroup()
        self._waiters = Waiters(node)
        self._prefix = f'{node.get_fully_qualified_name()}/{uuid.uuid4().hex[:8]}'
        self._count = 0
        self._results = {}  # command id -> (message, {key: value}) (None while awaited)
        self._targets = None  # joint name -> commanded angle (rad)
        self._target_readers = ifc.poll(node, ifc.JOINT_TARGETS)
        #: The topic the sim answers this client's motions on.
        self.result_topic = ifc.motion_result_topic(self._prefix + '/')
        # Raw: a result's 33 key/value strings read from its bytes (decode_diagnostic_status),
        # not converted into 33 Python KeyValue messages first.
        ifc.subscribe(node, self.result_topic, self._on_result, self.group, raw=True)
        self._traj = ifc.advertise(node, ifc.JOINT_TRAJECTORY)
        # Placing the ball is rare (the modules never do): its pose is polled while awaited.
        self._object = None  # latest /object/pose point
        self._object_readers = ifc.poll(node, ifc.OBJECT_POSE)
        self._place = ifc.advertise(node, ifc.OBJECT_PLACE)
        self._reset = node.create_client(ifc.SIM_RESET.type, ifc.SIM_RESET.name,
                                         callback_group=self.group)
        self._params = node.create_client(ifc.SIM_SET_PARAMETERS.type,
                                          ifc.SIM_SET_PARAMETERS.name, callback_group=self.group)

    # ------------------------------------------------------------- callbacks
    def _on_result(self, data: bytes) -> None:
        try:
            _level, name, message, _hardware_id, values = decode_diagnostic_status(data)
        except (ValueError, UnicodeDecodeError, struct.error, IndexError) as exc:
            self._node.get_logger().error(
                f'ignored a {self.result_topic.name} message that is not a readable '
                f'DiagnosticStatus ({exc}).')
            return
        if name in self._results:
            self._results[name] = (message, values)
            self._waiters.check()

    # ---------------------------------------------------------------- state
    def _read_targets(self, newer_than_ns: int = None) -> None:
        """Take the latest ``/neony/joint_targets`` the readers hold into the cache.

        With ``newer_than_ns`` (a result's end stamp), a sample is taken only if the sim
        published it after that motion (a reset, another commander's motion); older ones are
        the ones the result carried already.
        """
        msg = self._target_readers.take_latest()
        if msg is not None and (newer_than_ns is None
                                or stamp_ns(msg.header.stamp) > newer_than_ns):
            self._targets = dict(zip(msg.name, msg.position))

    async def targets(self, timeout_s: float) -> dict:
        """Return the joint targets in force (joint name -> rad), awaiting the first ones."""
        self._read_targets()
        start = STEADY.now().nanoseconds
        while self._targets is None:  # only before the sim's first targets reached this node
            if (STEADY.now().nanoseconds - start) * 1e-9 >= timeout_s:
                raise SimError(f'no {ifc.JOINT_TARGETS.name} within {timeout_s:g} s '
                               '(is sim_node running?)')
            await sleep(self._node, POLL_S)
            self._read_targets()
        return dict(self._targets)

    async def _until_subscribed(self, publisher, timeout_s: float) -> None:
        start = STEADY.now().nanoseconds
        while publisher.get_subscription_count() == 0:
            if (STEADY.now().nanoseconds - start) * 1e-9 >= timeout_s:
                raise SimError(f'no sim subscribes to {publisher.topic_name} within '
                               f'{timeout_s:g} s (is sim_node running?)')
            await sleep(self._node, POLL_S)

    # --------------------------------------------------------------- motions
    def next_id(self) -> str:
        """Return a command id no other commander uses."""
        self._count += 1
        return f'{self._prefix}/{self._count}'

    async def move(self, names, times, positions, what: str, timeout_s: float) -> MotionOutcome:
        """Send one trajectory and await ITS result: what it did and the state it left."""
        await self._until_subscribed(self._traj, timeout_s)
        msg = trajectory_message(names, times, positions)
        msg.header.frame_id = command_id = self.next_id()
        self._results[command_id] = None
        start = STEADY.now().nanoseconds
        try:
            while True:
                self._traj.publish(msg)
                left = timeout_s - (STEADY.now().nanoseconds - start) * 1e-9
                if await self._waiters.until(lambda: self._results[command_id] is not None,
                                             max(min(RESEND_S, left), 1e-3)):
                    break
                if left <= RESEND_S:
                    raise SimError(f'the sim did not finish the {what} within {timeout_s:g} s '
                                   '(is sim_node running?)')
            message, values = self._results[command_id]
        finally:
            del self._results[command_id]
        if values.get('status') != 'done':
            raise SimError(f'the {what} was {values.get("status")}: {message}')
        outcome = MotionOutcome.from_values(command_id, values)
        # The next motion starts from the targets this one left in force: the result's, unless
        # the sim has published newer ones since (the latched samples up to this motion's are
        # taken and dropped here, so a later read never returns an older state).
        self._targets = dict(outcome.targets)
        self._read_targets(newer_than_ns=outcome.end_ns)
        return outcome

    # ------------------------------------------------------------- commands
    async def reset(self, timeout_s: float) -> str:
        """Call ``/sim/reset``; return its message."""
        response = await self._call(self._reset, ifc.SIM_RESET.type.Request(), timeout_s)
        if not response.success:
            raise SimError(f'{ifc.SIM_RESET.name} failed: {response.message}')
        return response.message

    async def place(self, x: float, y: float, z: float, timeout_s: float) -> None:
        """Move the ball (world frame) and await the sim's ``/object/pose`` showing it there."""
        await self._until_subscribed(self._place, timeout_s)
        msg = place_message(x, y, z)
        self._place.publish(msg)
        wanted = (msg.point.x, msg.point.y, msg.point.z)
        start = STEADY.now().nanoseconds
        while True:
            latest = self._object_readers.take_latest()
            if latest is not None:
                self._object = latest.point
            if self._object is not None and (self._object.x, self._object.y,
                                             self._object.z) == wanted:
                return
            if (STEADY.now().nanoseconds - start) * 1e-9 >= timeout_s:
                raise SimError(f'the sim did not show the ball at ({x:g}, {y:g}, {z:g}) within '
                               f'{timeout_s:g} s')
            await sleep(self._node, POLL_S)

    async def set_mature(self, mature: bool, timeout_s: float) -> None:
        """Set the sim's ``mature`` parameter and await its acknowledgement.

        Setting a value is idempotent, so a request that gets no answer (a restarted sim whose
        service has not matched this client yet) is sent again every ``2 * RESEND_S`` within
        ``timeout_s``.
        """
        value = ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=bool(mature))
        request = ifc.SIM_SET_PARAMETERS.type.Request(
            parameters=[Parameter(name='mature', value=value)])
        start = STEADY.now().nanoseconds
        while True:
            left = timeout_s - (STEADY.now().nanoseconds - start) * 1e-9
            try:
                response = await self._call(self._params, request, min(2 * RESEND_S, left))
                break
            except SimError as exc:
                if left <= 2 * RESEND_S:
                    raise SimError(f'{ifc.SIM_SET_PARAMETERS.name} gave no answer within '
                                   f"{timeout_s:g} s ({str(exc).rstrip('.')})") from exc
        result = response.results[0] if response.results else None
        if result is None or not result.successful:
            reason = result.reason if result is not None else 'no result'
            raise SimError(f'the sim refused mature={bool(mature)}: {reason}')

    async def _call(self, client, request, timeout_s: float):
        try:
            return await call_service(self._node, client, request, timeout_s)
        except TimeoutError as exc:
            raise SimError(str(exc)) from exc
