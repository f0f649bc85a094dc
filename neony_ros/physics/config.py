"""Typed parameters of the sim node (no rclpy): ``config/neony.yaml`` mirrors these defaults.

The model file is not in here: a path has no range to state, so the node declares ``model``
itself (empty = the package's ``models/neony.xml``) as a read-only start-up parameter.
"""

from dataclasses import dataclass

from neony_ros.names import SEED_MAX
from neony_ros.params import param
from neony_ros.physics.robot import DEFAULT_FALL_HEIGHT_M, DEFAULT_FALL_TILT_RAD

SIM_MODES = ('lockstep', 'realtime')


@dataclass(frozen=True)
class SimConfig:
    """Parameters of the sim node.

    ``mature``, the fall thresholds, the reset noise and the real-time factor may change at
    run time; the rest are fixed at start-up (read-only).
    """

    timestep_s: float = param(
        0.005, 'Physics timestep (s); a whole number of nanoseconds (0.005 with implicitfast '
        'walks; 0.01 is borderline).', low=0.0005, high=0.01, read_only=True)
    state_rate_hz: float = param(
        10.0, 'Rate of /joint_states and /neony/odom in sim time during a motion (Hz); '
        '1/(rate*timestep) must be a whole number of physics steps. The final state of a '
        'motion is always published; 10 Hz costs about 0.3 of raw physics speed, 20 Hz 0.4.',
        low=1.0, high=1000.0, read_only=True)
    seed: int = param(
        0, 'Seed of the reset-noise generator (numpy default_rng).', low=0, high=SEED_MAX,
        read_only=True)
    reset_noise_deg: float = param(
        0.0, 'Uniform noise added to every actuated joint angle on /sim/reset (deg); keep it '
        'well under 1 (2 deg makes the gait fall).', low=0.0, high=0.99)
    mature: bool = param(
        True, 'Walking maturity: false ties the torso softly to where it stands (the young '
        'robot: no progress, no falls); setting true is the walking onset.')
    fall_height_m: float = param(
        DEFAULT_FALL_HEIGHT_M, 'Torso height (m) below which the robot counts as fallen '
        '(standing: 0.346 m).', low=0.05, high=0.5)
    fall_tilt_rad: float = param(
        DEFAULT_FALL_TILT_RAD, 'Torso tilt (rad) above which the robot counts as fallen '
        '(walking stays below 0.2).', low=0.1, high=1.57)
    mode: str = param(
        'lockstep', "'lockstep': physics runs only while a commanded motion runs, as fast as "
        "possible (deterministic); 'realtime': free-running on a wall-clock timer.",
        choices=SIM_MODES, read_only=True)
    real_time_factor: float = param(
        1.0, "Target sim seconds per wall second in 'realtime' mode.", low=0.01, high=100.0)
    object_distance_m: float = param(
        0.4, 'Initial horizontal distance of the ball in front of the torso, on the midline '
        '(m); move it at run time with /object/place.', low=0.0, high=5.0, read_only=True)
    object_height_m: float = param(
        0.375, 'Initial height of the ball centre above the floor (m; chest height 0.375; the '
        'dowel is 0.6 m long).', low=0.05, high=0.6, read_only=True)
    viewer: bool = param(
        False, 'Open the MuJoCo passive viewer (needs a display; realtime mode only).',
        read_only=True)
    idle_rate_hz: float = param(
        2.0, 'Lockstep: wall-clock rate (Hz, steady clock) at which an idle sim republishes '
        'the held /clock, /joint_states and /neony/odom (same stamp: time does not move), so a '
        'late subscriber sees the state like a paused Gazebo; 0 = never.', low=0.0, high=100.0,
        read_only=True)
    clock_max_rate_hz: float = param(
        100.0, 'Lockstep: most /clock messages per wall-clock second during a motion (steady '
        'clock; 0 = one with every state sample). The clock is always published with a '
        "motion's final state, a reset, a step and while idle. Every use_sim_time node wakes "
        'for each /clock; a lockstep motion runs at 20-300x real time, so one per sample cost '
        'the graph more than its physics.', low=0.0, high=1e6, read_only=True)
    odom_every_sample: bool = param(
        False, 'Lockstep: publish /neony/odom with every /joint_states sample too (costs about '
        '0.1 of the physics speed); otherwise odom comes with the final state of every '
        'motion, reset and step. Realtime mode always publishes it with every sample.')
    scene_rate_hz: float = param(
        10.0, 'Most /neony/scene messages (the robot as markers, one per MJCF geom) per second '
        'of sim time during a motion (each every whole number of physics steps, so at most '
        'this rate); the scene also goes out with every final state and while idle. '
        '0 = no scene. Made only while /neony/scene has a subscriber (a viewer, the recorder); '
        'then it costs lockstep physics speed: 0.80 of raw mj_step without, 0.69 at 10 Hz, '
        '0.51 at 30 Hz (bench/sim_throughput --scene-rate-hz).', low=0.0, high=1000.0,
        read_only=True)
