"""Every name of the graph as plain data, importable without rclpy.

Topic and service names, the layout of each array message, the decision's choices, the
outcome codes, the protocols, conditions and infant groups, the onset default and the seed
range. The nodes are listed in :mod:`neony_ros.config.registry`; :mod:`neony_ros.ros.topics`
gives each topic name here its message type and QoS (``names.CHOICE`` is the name
``'/decision/choice'``, ``topics.CHOICE`` the Topic of that name).
"""

import enum

from neony_ros.joints import ARM_JOINT_NAMES, LEG_JOINT_NAMES

# ---------------------------------------------------------------------------- choices, codes

#: What the decision node can choose, in the order of its Q-table's columns.
OPTIONS = ('reach', 'walk', 'none')
#: The outcome codes on /decision/outcome.
OUTCOME_FAILURE, OUTCOME_NONE, OUTCOME_SUCCESS = -1, 0, 1


class Outcome(enum.IntEnum):
    """The outcome of one decision trial, as carried on ``/decision/outcome``."""

    FAILURE = OUTCOME_FAILURE
    NONE = OUTCOME_NONE
    SUCCESS = OUTCOME_SUCCESS


#: The frame of every pose the graph publishes or takes (the MuJoCo world's).
WORLD_FRAME = 'world'

PROTOCOLS = ('robot', 'infant')
CONDITIONS = ('no_elation', 'elation', 'dynamic', 'any_spell')
#: The infant groups of the study (neony_ros.model.protocol.GROUPS says how each is modelled).
GROUP_NAMES = ('nine_month', 'non_walker', 'walker_with_help', 'walker_without_help')
#: Robot protocol: the walking onset once this many epochs are complete (paper: 40).
DEFAULT_ONSET_EPOCH = 40
#: The nodes' seed parameters: [0, SEED_MAX].
SEED_MAX = 2**31 - 1

# ---------------------------------------------------------------------------- topics, services

# affect node
FRUSTRATION = '/affect/frustration'
ELATION = '/affect/elation'
SENSE_OF_CONTROL = '/affect/sense_of_control'
AFFECT_STATE = '/affect/state'
AFFECT_STATE_FIELDS = ('trial', 'frustration', 'elation', 'sense_of_control', 'run')

# decision node
DECISION_ACT = '/decision/act'
CHOICE = '/decision/choice'
REWARD = '/decision/reward'
Q_VALUES = '/decision/q_values'
OUTCOME = '/decision/outcome'
OUTCOME_FIELDS = ('trial', 'outcome', 'run', 'state')
DECISION_INPUTS = '/decision/inputs'
DECISION_INPUTS_FIELDS = ('distance_m', 'affect_trial', 'frustration', 'elation')

# modules the decision node calls
REACH = '/reaching/reach'
WALK = '/walking/walk'

# sim node
CLOCK = '/clock'
JOINT_STATES = '/joint_states'
ODOM = '/neony/odom'
TOUCH = '/neony/touch'
FALLEN = '/neony/fallen'
OBJECT_POSE = '/object/pose'
OBJECT_DISTANCE = '/object/distance'
REAL_TIME_FACTOR = '/sim/real_time_factor'
JOINT_TRAJECTORY = '/neony/joint_trajectory'
OBJECT_PLACE = '/object/place'
JOINT_TARGETS = '/neony/joint_targets'
MOTION_RESULT = '/neony/motion_result'
#: The commanders of the package whose motions' results go to a topic of their own (the node's
#: fully qualified name -> that topic), so that a module hears only its own motions (rclpy 7.1
#: has no content-filtered subscriptions). Every other command id's result goes to
#: MOTION_RESULT.
WALKING_MOTION_RESULT = '/neony/motion_result/walking'
REACHING_MOTION_RESULT = '/neony/motion_result/reaching'
MOTION_RESULT_OF = {'/walking': WALKING_MOTION_RESULT, '/reaching': REACHING_MOTION_RESULT}
SCENE = '/neony/scene'
#: A ``done`` result's keys, in order: what the motion did and the state it ended in (units in
#: the key; ``end_q*``: the torso's unit quaternion; ``target_<joint>_rad``: the joint targets
#: in force after the motion, every actuated joint in /joint_states order).
MOTION_RESULT_TARGET_KEYS = tuple(f'target_{j}_rad' for j in LEG_JOINT_NAMES + ARM_JOINT_NAMES)
MOTION_RESULT_KEYS = ('status', 'touched', 'fell', 'advance_m', 'start_x_m', 'start_y_m',
                      'end_x_m', 'end_y_m', 'end_z_m', 'end_qw', 'end_qx', 'end_qy', 'end_qz',
                      'end_yaw_rad', 'object_x_m', 'object_y_m', 'object_z_m',
                      'object_distance_m', 'start_stamp_ns', 'end_stamp_ns',
                      *MOTION_RESULT_TARGET_KEYS)


def motion_result_topic(command_id: str) -> str:
    """Return the topic the result of the trajectory with this command id is published on."""
    for node, topic in MOTION_RESULT_OF.items():
        if command_id.startswith(node + '/'):
            return topic
    return MOTION_RESULT


SIM_RESET = '/sim/reset'
SIM_STEP = '/sim/step'
SIM_SET_PARAMETERS = '/sim/set_parameters'

# walking node
WALKING_REWARD = '/walking/reward'
WALKING_Q_TABLE = '/walking/q_table'
WALKING_REWARD_TERMS = ('progress', 'backwards', 'goal', 'fall')
WALKING_TRANSITION = '/walking/transition'
WALKING_TRANSITION_FIELDS = ('episode', 'step', 'posture', 'next_posture', *WALKING_REWARD_TERMS,
                             'reward', 'advance_m', 'distance_m', 'lateral_m')
WALKING_EPISODE = '/walking/episode'
WALKING_EPISODE_FIELDS = ('episode', 'success', 'fell', 'steps', 'advance_m',
                          'start_distance_m', 'end_distance_m', 'end_lateral_m', 'stalled',
                          'return', 'practice', 'noise_deg')

# parameter services the experimenter sets (walking onset, elation condition)
WALKING_SET_PARAMETERS = '/walking/set_parameters'
AFFECT_SET_PARAMETERS = '/affect/set_parameters'
DECISION_SET_PARAMETERS = '/decision/set_parameters'

# experimenter node
EXPERIMENT_EPOCH = '/experiment/epoch'
EXPERIMENT_TRIAL = '/experiment/trial'
#: ``trial_in_epoch`` counts within the epoch (1..trials_per_epoch); ``trial`` everywhere else
#: (/decision/outcome, /affect/state) is the trial of the run, 1, 2, ... (one meaning per name).
EXPERIMENT_TRIAL_FIELDS = ('epoch', 'trial_in_epoch')
EXPERIMENT_CONDITION = '/experiment/condition'
EXPERIMENT_PROTOCOL = '/experiment/protocol'
EXPERIMENT_DONE = '/experiment/done'
EXPERIMENT_REACH_RATES = '/experiment/reach_rates'

# recorder node
RECORDER_PAUSE = '/recorder/pause'
RECORDER_RESUME = '/recorder/resume'
RECORDER_SPLIT = '/recorder/split'

# player node
PLAYER_PAUSE = '/player/pause'
PLAYER_RESUME = '/player/resume'
PLAYER_STEP = '/player/step'

#: Topics every ROS node has (not the graph's own).
ROS_SYSTEM_TOPICS = ('/parameter_events', '/rosout')

# ---------------------------------------------------------------------------- groups of topics

#: The topics a run's trials are rebuilt from (read from a bag, or subscribed to live).
RUN_TOPICS = (EXPERIMENT_PROTOCOL, EXPERIMENT_CONDITION, EXPERIMENT_EPOCH, EXPERIMENT_TRIAL,
              EXPERIMENT_DONE, CHOICE, OUTCOME, AFFECT_STATE, Q_VALUES, EXPERIMENT_REACH_RATES)
#: Volatile event topics of a trial: the recorder must subscribe to them before trials start
#: (it finds topics by polling the graph; what is published before it subscribes is lost).
RECORDED_EVENTS = (CHOICE, OUTCOME, REWARD)
#: The experimenter's topics: transient-local, so a recorder that subscribes late still gets
#: their history; it must subscribe before it is stopped.
EXPERIMENT_TOPICS = (EXPERIMENT_EPOCH, EXPERIMENT_TRIAL, EXPERIMENT_DONE)
