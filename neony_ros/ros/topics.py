"""Every topic and service: its name (from :mod:`neony_ros.names`), its type and its QoS.

Only standard interfaces are used, so any ROS 2 tool can read every topic and every bag.
State-like topics (the object's distance) are *latched*: reliable, transient-local, depth 1,
so a late subscriber gets the current value at once. Traces (frustration, elation, Q-values)
are transient-local too, with a deep history so that no value of the trace is lost. Event
streams (outcomes, choices, rewards) are reliable with a deep queue.

Subscriptions use ``Topic.sub_qos``, derived once from the publisher's profile, so that a
plain client is heard: a publisher with rclpy's default QoS (``create_publisher(T, name, 10)``:
reliable, volatile, keep-last 10, what most user code and ``ros2 topic pub`` use) matches every
subscription, and a latched value is still received where one is offered. A transient-local
reader does not match a volatile writer and a volatile reader gets no latched value, so a
latched topic is read by two readers (transient-local and volatile) whose copies of one sample
are delivered once (:func:`subscribe`). rclpy's ``BEST_AVAILABLE`` policies cannot do this:
they are resolved once, from the publishers discovered when the subscription is created, and a
node usually starts before its publishers (then the reader is transient-local and a default-QoS
publisher that comes later is ignored: Fast DDS 2.14, rclpy 7.1).
"""

from collections import deque
from dataclasses import dataclass, field
from typing import Optional

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PointStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.srv import SetParameters
from rclpy.callback_groups import CallbackGroup
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64, Float64MultiArray, Int32, Int32MultiArray, String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from neony_ros import names

LATCHED = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
# Sensor-like streams (clock, joint states, odometry): reliable, so a lockstep motion's final
# state is never dropped, with a short queue.
STREAM = QoSProfile(depth=100, history=HistoryPolicy.KEEP_LAST,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)
# Traces whose every value matters (frustration per outcome, Q after every trial) and whose
# latest value a late subscriber needs: transient-local with a deep history. With depth 1 a
# reliable writer overwrites a sample a slow reader has not yet acknowledged: values are lost.
TRACE = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST,
                   reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.TRANSIENT_LOCAL)
EVENTS = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)


@dataclass(frozen=True)
class Topic:
    """A topic's name, message type, publisher QoS and the subscription QoS derived from it."""

    name: str
    type: type
    qos: QoSProfile
    sub_qos: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, 'sub_qos', reader_profiles(self.qos))


def reader_profiles(qos: QoSProfile, depth: Optional[int] = None) -> tuple:
    """Return the reader profiles that hear a default-QoS writer and a writer of ``qos``.

    Always a reliable volatile reader (it matches any reliable writer); for a transient-local
    ``qos`` a transient-local reader too, which alone receives the latched value.
    """
    depth = qos.depth if depth is None else depth
    volatile = QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
    if qos.durability != DurabilityPolicy.TRANSIENT_LOCAL:
        return (volatile,)
    latched = QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    return (latched, volatile)


class Subscriptions:
    """The readers of one topic (see :func:`subscribe`); each sample reaches the callback once."""

    # Copies of one sample reach the two readers within a queue's length of each other: keys
    # of this many recent samples suffice to drop the second copy.
    SEEN = 4096

    def __init__(self, node, topic: Topic, callback, callback_group=None,
                 depth: Optional[int] = None, raw: bool = False, newest_only: bool = False):
        self.topic = topic
        self._callback = callback
        profiles = reader_profiles(topic.qos, depth) if depth is not None else topic.sub_qos
        self._seen, self._order = set(), deque()
        # newest_only: a sample stamped before one already passed on is dropped (see _once).
        self._newest_only, self._newest_t = newest_only, None
        handler = callback if len(profiles) == 1 else self._once
        # In a pair, the transient-local reader is incompatible with every volatile writer by
        # design (the volatile reader hears those): without a QoS-event handler it does not
        # warn about it, and is one waitable fewer in each executor turn. The volatile reader
        # keeps its handler, so a writer neither reader matches (best effort) is still named.
        self.readers = [node.create_subscription(
            topic.type, topic.name, handler, profile, callback_group=callback_group, raw=raw,
            event_callbacks=(_QUIET_READER if len(profiles) > 1 and
                             profile.durability == DurabilityPolicy.TRANSIENT_LOCAL else None))
            for profile in profiles]

    def _once(self, msg, info) -> None:
        # A sample's identity: its writer's sequence number and source timestamp (rclpy 7.1
        # gives no writer GID per message; two writers stamping the same nanosecond with the
        # same sequence number is not a case that happens).
        key = (info.get('source_timestamp'), info.get('publication_sequence_number'))
        if key in self._seen:
            return
        self._seen.add(key)
        self._order.append(key)
        if len(self._order) > self.SEEN:
            self._seen.discard(self._order.popleft())
        if self._newest_only and key[0] is not None:
            # A transient-local reader that matched the writer after the volatile one gets the
            # history later, from Fast DDS's own thread: its older samples come after a newer
            # one the volatile reader delivered. For a state, that older value is stale.
            if self._newest_t is not None and key[0] < self._newest_t:
                return
            self._newest_t = key[0]
        self._callback(msg)

    def take_latest(self):
        """Take every sample the readers hold; return the newest (None: none held).

        For a subscription in a :class:`Polled` group, read when needed instead of per sample.
        """
        latest, latest_t = None, None
        for reader in self.readers:
            while True:
                with reader.handle:
                    taken = reader.handle.take_message(reader.msg_type, reader.raw)
                if taken is None:
                    break
                msg, info = taken
                t = info.get('source_timestamp')
                if latest is None or t is None or latest_t is None or t >= latest_t:
                    latest, latest_t = msg, t
        return latest

    def get_publisher_count(self) -> int:
        """Return how many publishers a reader matched (as ``Subscription``'s own)."""
        return max(r.get_publisher_count() for r in self.readers)

    def destroy(self, node) -> None:
        """Destroy every reader."""
        for reader in self.readers:
            node.destroy_subscription(reader)


class Polled(CallbackGroup):
    """A group whose subscriptions are never waited on: read them with ``take_latest``.

    A latched state a node needs now and then (the joint targets before a motion) costs
    nothing per sample this way: no executor turn, no Python message, until it is read.
    """

    def can_execute(self, entity) -> bool:
        return False

    def beginning_execution(self, entity) -> bool:
        return False

    def ending_execution(self, entity) -> None:
        pass


def poll(node, topic: Topic) -> Subscriptions:
    """Subscribe to ``topic`` without a callback; read it with ``take_latest()``."""
    return Subscriptions(node, topic, _never_called, Polled())


def _never_called(msg) -> None:
    raise AssertionError('a polled subscription was executed')


def subscribe(node, topic: Topic, callback, callback_group=None,
              depth: Optional[int] = None, raw: bool = False, newest_only: bool = False):
    """Subscribe ``callback`` to ``topic`` with its ``sub_qos``; return the Subscriptions.

    Every node's subscriptions go through here, so a plain default-QoS publisher is heard and a
    latched value arrives. ``depth`` overrides the queue depth (a recorder that loses nothing);
    ``raw`` hands the callback the CDR bytes. ``newest_only``: for a state whose latest value
    is all that counts, a sample older (by source timestamp) than one already handed on is
    dropped, as the pair may deliver a late-matched history after newer live samples.
    """
    return Subscriptions(node, topic, callback, callback_group, depth, raw, newest_only)


def subscribe_in_order(node, topic: Topic, callback, depth: int):
    """Subscribe with ONE reader of the writers' own QoS: each writer's samples in order.

    The reader pair of :func:`subscribe` merges two streams: when the transient-local reader
    matches a writer late, the history it then receives (samples the volatile reader was not
    matched in time to hear) comes after later samples the volatile reader already
    delivered, out of order. Whoever counts samples by their order (``neony_launch``'s
    reading of a run: the k-th ``/experiment/trial`` tag is the k-th trial) reads with this.
    It hears the package's nodes, not a default-QoS publisher of a latched topic.
    """
    qos = QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST,
                     reliability=topic.qos.reliability, durability=topic.qos.durability)
    return node.create_subscription(topic.type, topic.name, callback, qos)


def advertise(node, topic: Topic):
    """Create the node's publisher of ``topic`` with its QoS; return it.

    Without rclpy's default QoS-event handler: each one is a waitable that every executor turn
    adds to its wait set, and the publishers are most of a node's entities (without them the
    wait-set cost of a turn of the five-node graph is 0.35 ms, with them 0.66 ms). An
    incompatible pairing is still reported, once, by the subscription's handler (every
    node's, through :func:`subscribe`, and any ``ros2 topic echo``).
    """
    return node.create_publisher(topic.type, topic.name, topic.qos,
                                 event_callbacks=_QUIET_PUBLISHER)


_QUIET_PUBLISHER = PublisherEventCallbacks(use_default_callbacks=False)
_QUIET_READER = SubscriptionEventCallbacks(use_default_callbacks=False)


@dataclass(frozen=True)
class Service:
    """A service's name and type."""

    name: str
    type: type


# affect node
FRUSTRATION = Topic(names.FRUSTRATION, Float64, TRACE)
ELATION = Topic(names.ELATION, Bool, TRACE)
SENSE_OF_CONTROL = Topic(names.SENSE_OF_CONTROL, Float64, TRACE)
# [trial, frustration, elation (0/1), sense_of_control, run]: the same values as the three
# topics above, bundled with the (run, trial) of the outcome they follow (0, 0 before any), so
# the decision node can tell the update caused by its own last trial from a stale one or from
# a restarted affect node's (plain Float64 carries no stamp).
AFFECT_STATE = Topic(names.AFFECT_STATE, Float64MultiArray, TRACE)

# decision node
DECISION_ACT = Service(names.DECISION_ACT, Trigger)
CHOICE = Topic(names.CHOICE, String, EVENTS)
REWARD = Topic(names.REWARD, Float64, EVENTS)
Q_VALUES = Topic(names.Q_VALUES, Float64MultiArray, TRACE)
# [trial, outcome, run, state]: outcome is neony_ros.model.affect.Outcome (-1 failure,
# 0 none, 1 success); run is a positive id the decision node draws at start-up, so a restarted
# decision node's trial 1 is not taken for the previous run's; state is the decision's distance
# state of the trial (which object the outcome was about: the elation detector needs it). The
# decision node sends its last outcome again until the affect node echoes (run, trial): see
# nodes/decision.py.
OUTCOME = Topic(names.OUTCOME, Int32MultiArray, EVENTS)
# The inputs the decision node holds, republished whenever one changes: [distance_m,
# affect_trial, frustration, elation (0/1)]. An acknowledgement: the experimenter waits until
# the decision holds a new placement's distance (and the elation it set) before /decision/act.
# A trace: the experimenter counts every message, and a bag must hold each (a depth-1 writer
# may overwrite one a reader has not yet acknowledged when two changes come together).
DECISION_INPUTS = Topic(names.DECISION_INPUTS, Float64MultiArray, TRACE)

# modules the decision node calls
REACH = Service(names.REACH, Trigger)
WALK = Service(names.WALK, Trigger)

# sim node
CLOCK = Topic(names.CLOCK, Clock, STREAM)
JOINT_STATES = Topic(names.JOINT_STATES, JointState, STREAM)
ODOM = Topic(names.ODOM, Odometry, STREAM)
TOUCH = Topic(names.TOUCH, Bool, LATCHED)
FALLEN = Topic(names.FALLEN, Bool, LATCHED)
OBJECT_POSE = Topic(names.OBJECT_POSE, PointStamped, LATCHED)
OBJECT_DISTANCE = Topic(names.OBJECT_DISTANCE, Float64, LATCHED)
REAL_TIME_FACTOR = Topic(names.REAL_TIME_FACTOR, Float64, STREAM)
JOINT_TRAJECTORY = Topic(names.JOINT_TRAJECTORY, JointTrajectory, EVENTS)
OBJECT_PLACE = Topic(names.OBJECT_PLACE, PointStamped, EVENTS)
# The joint targets in force (the commanded posture every motion starts from), latched:
# published at start-up, after every motion and on reset. Motions are built from these, never
# from the measured /joint_states (a settling trunk would shift every motion a little).
JOINT_TARGETS = Topic(names.JOINT_TARGETS, JointState, LATCHED)
# One result per /neony/joint_trajectory message: name = the trajectory's header.frame_id
# (the command id its sender chose), level OK (done) / WARN (cancelled) / ERROR (rejected),
# message = one sentence, values = MOTION_RESULT_KEYS as strings. On MOTION_RESULT, or on the
# commander's own topic (names.MOTION_RESULT_OF) for the package's walking and reaching nodes.
MOTION_RESULT = Topic(names.MOTION_RESULT, DiagnosticStatus, EVENTS)
WALKING_MOTION_RESULT = Topic(names.WALKING_MOTION_RESULT, DiagnosticStatus, EVENTS)
REACHING_MOTION_RESULT = Topic(names.REACHING_MOTION_RESULT, DiagnosticStatus, EVENTS)
MOTION_RESULTS = {t.name: t for t in (MOTION_RESULT, WALKING_MOTION_RESULT,
                                      REACHING_MOTION_RESULT)}


def motion_result_topic(command_id: str) -> Topic:
    """Return the Topic the result of the trajectory with this command id goes to."""
    return MOTION_RESULTS[names.motion_result_topic(command_id)]
# The robot, the ball and the floor as markers, one or more per MJCF geom (frame world), at
# most scene_rate_hz in sim time, with every final state and while idle (as /joint_states).
SCENE = Topic(names.SCENE, MarkerArray, STREAM)
SIM_RESET = Service(names.SIM_RESET, Trigger)
SIM_STEP = Service(names.SIM_STEP, Trigger)
# The sim node's own parameter service (node name ``sim``): the walking node forwards ``mature``.
SIM_SET_PARAMETERS = Service(names.SIM_SET_PARAMETERS, SetParameters)

# walking node
WALKING_REWARD = Topic(names.WALKING_REWARD, Float64, EVENTS)
WALKING_Q_TABLE = Topic(names.WALKING_Q_TABLE, Float64MultiArray, TRACE)
# One per transition and one per episode, as data: a labelled Float64MultiArray (one
# dimension, label = the fields joined by commas) with the values in this order.
WALKING_TRANSITION = Topic(names.WALKING_TRANSITION, Float64MultiArray, EVENTS)
WALKING_EPISODE = Topic(names.WALKING_EPISODE, Float64MultiArray, EVENTS)

# parameter services the experimenter sets (walking onset, elation condition)
WALKING_SET_PARAMETERS = Service(names.WALKING_SET_PARAMETERS, SetParameters)
AFFECT_SET_PARAMETERS = Service(names.AFFECT_SET_PARAMETERS, SetParameters)
DECISION_SET_PARAMETERS = Service(names.DECISION_SET_PARAMETERS, SetParameters)

# experimenter node
# Traces, not volatile events: the experimenter publishes its first epoch and trial within
# milliseconds of starting, before a recorder or launcher has matched its new publishers; a
# transient-local history hands them the ones they missed (a volatile reader started before
# the experimenter misses them).
EXPERIMENT_EPOCH = Topic(names.EXPERIMENT_EPOCH, Int32, TRACE)
# [epoch, trial_in_epoch]: published before the trial's /decision/act.
EXPERIMENT_TRIAL = Topic(names.EXPERIMENT_TRIAL, Int32MultiArray, TRACE)
EXPERIMENT_CONDITION = Topic(names.EXPERIMENT_CONDITION, String, LATCHED)
EXPERIMENT_PROTOCOL = Topic(names.EXPERIMENT_PROTOCOL, String, LATCHED)
EXPERIMENT_DONE = Topic(names.EXPERIMENT_DONE, Bool, LATCHED)
# Infant protocol result: percentage of presentations with a reach, dims distance_cm x time.
EXPERIMENT_REACH_RATES = Topic(names.EXPERIMENT_REACH_RATES, Float64MultiArray, LATCHED)

# recorder node: the controls of rosbag2's recorder (its Pause, Resume and SplitBagfile have
# empty requests and responses; Trigger has the same empty request and answers with a sentence)
RECORDER_PAUSE = Service(names.RECORDER_PAUSE, Trigger)
RECORDER_RESUME = Service(names.RECORDER_RESUME, Trigger)
RECORDER_SPLIT = Service(names.RECORDER_SPLIT, Trigger)

# player node: the controls of rosbag2's player (Pause, Resume, PlayNext; PlayNext answers a
# bool success, as Trigger does)
PLAYER_PAUSE = Service(names.PLAYER_PAUSE, Trigger)
PLAYER_RESUME = Service(names.PLAYER_RESUME, Trigger)
PLAYER_STEP = Service(names.PLAYER_STEP, Trigger)
