"""Every topic and service name, its type and its QoS, in one place.

Only standard interfaces are used, so any ROS 2 tool can read every topic and every bag.
State-like topics (the object's distance) are *latched*: reliable, transient-local, depth 1,
so a late subscriber gets the current value at once. Traces (frustration, elation, Q-values)
are transient-local too, with a deep history so that no value of the trace is lost. Event
streams (outcomes, choices, rewards) are reliable with a deep queue.
"""

from dataclasses import dataclass

from geometry_msgs.msg import PointStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.srv import SetParameters
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64, Float64MultiArray, Int32, Int32MultiArray, String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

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
    """A topic's name, message type and QoS profile."""

    name: str
    type: type
    qos: QoSProfile


@dataclass(frozen=True)
class Service:
    """A service's name and type."""

    name: str
    type: type


# affect node
FRUSTRATION = Topic('/affect/frustration', Float64, TRACE)
ELATION = Topic('/affect/elation', Bool, TRACE)
SENSE_OF_CONTROL = Topic('/affect/sense_of_control', Float64, TRACE)
# [trial, frustration, elation (0/1), sense_of_control]: the same values as the three topics
# above, bundled with the index of the outcome they follow, so the decision node can tell a
# fresh update from a stale one (plain Float64 carries no stamp).
AFFECT_STATE = Topic('/affect/state', Float64MultiArray, TRACE)
AFFECT_STATE_FIELDS = ('trial', 'frustration', 'elation', 'sense_of_control')

# decision node
DECISION_ACT = Service('/decision/act', Trigger)
CHOICE = Topic('/decision/choice', String, EVENTS)
REWARD = Topic('/decision/reward', Float64, EVENTS)
Q_VALUES = Topic('/decision/q_values', Float64MultiArray, TRACE)
# [trial, outcome]: outcome is neony_ros.model.affect.Outcome (-1 failure, 0 none, 1 success).
OUTCOME = Topic('/decision/outcome', Int32MultiArray, EVENTS)
OUTCOME_FIELDS = ('trial', 'outcome')
# The inputs the decision node holds, republished whenever one changes: [distance_m,
# affect_trial, frustration, elation (0/1)]. An acknowledgement: the experimenter waits until
# the decision holds a new placement's distance (and the elation it set) before /decision/act.
DECISION_INPUTS = Topic('/decision/inputs', Float64MultiArray, LATCHED)
DECISION_INPUTS_FIELDS = ('distance_m', 'affect_trial', 'frustration', 'elation')

# modules the decision node calls
REACH = Service('/reaching/reach', Trigger)
WALK = Service('/walking/walk', Trigger)

# sim node
CLOCK = Topic('/clock', Clock, STREAM)
JOINT_STATES = Topic('/joint_states', JointState, STREAM)
ODOM = Topic('/neony/odom', Odometry, STREAM)
TOUCH = Topic('/neony/touch', Bool, LATCHED)
FALLEN = Topic('/neony/fallen', Bool, LATCHED)
OBJECT_POSE = Topic('/object/pose', PointStamped, LATCHED)
OBJECT_DISTANCE = Topic('/object/distance', Float64, LATCHED)
REAL_TIME_FACTOR = Topic('/sim/real_time_factor', Float64, STREAM)
JOINT_TRAJECTORY = Topic('/neony/joint_trajectory', JointTrajectory, EVENTS)
OBJECT_PLACE = Topic('/object/place', PointStamped, EVENTS)
SIM_RESET = Service('/sim/reset', Trigger)
SIM_STEP = Service('/sim/step', Trigger)
# The sim node's own parameter service (node name ``sim``): the walking node forwards ``mature``.
SIM_SET_PARAMETERS = Service('/sim/set_parameters', SetParameters)

# walking node
WALKING_REWARD = Topic('/walking/reward', Float64, EVENTS)
WALKING_Q_TABLE = Topic('/walking/q_table', Float64MultiArray, TRACE)

# parameter services the experimenter sets (walking onset, elation condition)
WALKING_SET_PARAMETERS = Service('/walking/set_parameters', SetParameters)
AFFECT_SET_PARAMETERS = Service('/affect/set_parameters', SetParameters)

# experimenter node
# Traces, not volatile events: the experimenter publishes its first epoch and trial within
# milliseconds of starting, before a recorder or launcher has matched its new publishers; a
# transient-local history hands them the ones they missed (measured: the first 2 of 3 trials
# of a run were lost to a volatile subscriber started before the experimenter).
EXPERIMENT_EPOCH = Topic('/experiment/epoch', Int32, TRACE)
# [epoch, trial]: published before the trial's /decision/act.
EXPERIMENT_TRIAL = Topic('/experiment/trial', Int32MultiArray, TRACE)
EXPERIMENT_TRIAL_FIELDS = ('epoch', 'trial')
EXPERIMENT_CONDITION = Topic('/experiment/condition', String, LATCHED)
EXPERIMENT_PROTOCOL = Topic('/experiment/protocol', String, LATCHED)
EXPERIMENT_DONE = Topic('/experiment/done', Bool, LATCHED)
# Infant protocol result: percentage of presentations with a reach, dims distance_cm x time.
EXPERIMENT_REACH_RATES = Topic('/experiment/reach_rates', Float64MultiArray, LATCHED)

# recorder node: the controls of rosbag2's recorder (its Pause, Resume and SplitBagfile have
# empty requests and responses; Trigger has the same empty request and answers with a sentence)
RECORDER_PAUSE = Service('/recorder/pause', Trigger)
RECORDER_RESUME = Service('/recorder/resume', Trigger)
RECORDER_SPLIT = Service('/recorder/split', Trigger)

# player node: the controls of rosbag2's player (Pause, Resume, PlayNext; PlayNext answers a
# bool success, as Trigger does)
PLAYER_PAUSE = Service('/player/pause', Trigger)
PLAYER_RESUME = Service('/player/resume', Trigger)
PLAYER_STEP = Service('/player/step', Trigger)
