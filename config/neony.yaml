# Defaults of every neony_ros node, as ros__parameters (mirrors the typed defaults in code:
# neony_ros/model/*.py; test/test_config.py checks they agree). Pass it with
#   ros2 run neony_ros <exe> --ros-args --params-file config/neony.yaml
affect:
  ros__parameters:
    leak_rate: 1.0          # L in df/dt = -L*f + A_o (paper: 1)
    dt: 1.0                 # integration step per outcome (s)
    input_failure: 1.0      # A_o of a failure
    input_success: 0.0      # A_o of a success
    input_none: 1.0         # A_o of 'none' (no response; 0 before 2026-12-18, docs/mechanism.md)
    elation_mode: "off"     # off | on | dynamic | any_spell
    spell_threshold: 0.6    # detected elation: frustration counted as a frustrated spell
    spell_trials: 10        # detected elation: a prolonged spell, in outcomes (was 2)
    spell_scope: per_object # detected elation: spells counted per decision state or globally (was global)
    drop: 0.4               # detected elation: a sudden one-step fall of frustration
    duration_trials: 150    # detected elation: outcomes it lasts, temporary (was 50, before that 200)

decision:
  ros__parameters:
    seed: 0
    learning_rate: 0.5      # alpha (0.1 before 2026-12-23; docs/mechanism.md)
    reward_success: 60.0    # paper: 60
    reward_failure: -30.0   # paper: -30
    reward_none: 0.0
    initial_q: 0.0
    tau_min: 1.0            # tau = tau_min + tau_gain * frustration
    tau_gain: 8.0           # (was 4, before that 20; docs/mechanism.md)
    interest: 0.0           # raise 'reach' by this in a distance state met for the first time
    distance_bin_edges_m: [0.16, 0.20, 0.24, 0.28, 0.32]
    module_timeout_s: 30.0
    input_timeout_s: 5.0

sim:
  ros__parameters:
    timestep_s: 0.005       # physics step (s), implicitfast
    state_rate_hz: 10.0     # /joint_states and /neony/odom rate during a motion (sim time)
    seed: 0                 # reset-noise generator
    reset_noise_deg: 0.0    # joint noise on /sim/reset (deg); keep < 1
    mature: true            # false = young robot (maturity tie on); true = walking onset
    fall_height_m: 0.25     # torso below this = fallen
    fall_tilt_rad: 0.7      # torso tilt above this = fallen
    mode: "lockstep"        # lockstep | realtime
    real_time_factor: 1.0   # realtime mode only
    object_distance_m: 0.4  # initial ball distance in front of the torso (m)
    object_height_m: 0.375  # initial ball centre height (m)
    viewer: false           # MuJoCo passive viewer (realtime mode, needs a display)
    clock_max_rate_hz: 100.0  # lockstep: /clock at most this often (wall Hz) during a motion; 0 = every sample
    odom_every_sample: false  # lockstep: odom with every state sample (else at motion ends)
    idle_rate_hz: 2.0       # lockstep: republish the held state while idle (wall Hz; 0 = off)
    scene_rate_hz: 10.0     # /neony/scene (markers) at most this often in sim time; 0 = off

walking:
  ros__parameters:
    seed: 0
    # The 6 postures (deg; left hip pitch, knee, ankle pitch, ankle roll, then the right leg)
    posture_p1_deg: [26.5, 61.8, 35.3, 3.7, 8.7, 48.9, 40.2, 3.7]      # shift onto left
    posture_p2_deg: [29.5, 63.6, 34.1, 9.0, 37.5, 80.2, 42.7, 8.9]     # lift right
    posture_p3_deg: [30.2, 63.3, 33.1, 8.5, 34.3, 48.4, 14.1, 8.5]     # place right ahead
    posture_p4_deg: [8.7, 48.9, 40.2, -3.7, 26.5, 61.8, 35.3, -3.7]    # shift onto right
    posture_p5_deg: [37.5, 80.2, 42.7, -8.9, 29.5, 63.6, 34.1, -9.0]   # lift left
    posture_p6_deg: [34.3, 48.4, 14.1, -8.5, 30.2, 63.3, 33.1, -8.5]   # place left (start)
    reward_progress: 10.0   # closer than ever this episode by > deadband (paper: 10)
    reward_backwards: -3.0  # this transition moved back by > deadband (paper: -3)
    reward_goal: 60.0       # additional, on reaching the goal distance (paper: 60)
    reward_fall: -30.0      # losing balance, replaces the other terms (paper: -30)
    progress_deadband_m: 0.01
    learning_rate: 0.1      # alpha (0.5 until 2026-12-25, the exact module's)
    discount: 0.9           # gamma
    temperature: 2.0        # softmax tau
    initial_q: 0.0
    step_budget: 60         # transitions per episode
    goal_distance_m: 0.2    # goal: torso-object distance at most this (within reach) ...
    goal_near_m: 0.13       # ... the ball at least this far ahead in the torso's frame ...
    goal_lateral_m: 0.04    # ... and at most this far to its side (the reach's tolerance)
    stall_transitions: 12   # an episode ends after this many transitions without new ground
    transition_s: 0.4
    hold_s: 0.8             # long enough that a falling transition falls within itself
    execution_noise_deg: 1.5  # practice: execution error (deg sd) at the first mature walk; 0 = exact
    practice_walks: 150.0   # ... halved after this many mature walks
    practice_exponent: 2.0  # ... slowly at first, then fast around practice_walks (1 = hyperbolic)
    stepping_prior: 30.0    # Q the stepping cycle's 6 transitions start with; 0 = learned from nothing
    mature: true            # forwarded to the sim before every episode (walking onset)
    motion_timeout_s: 5.0

reaching:
  ros__parameters:
    arm_reach_deg: [90.0, 22.0, 0.0]   # shoulder pitch, shoulder roll (+ adduction), elbow
    arm_rest_deg: [0.0, -8.0, 10.0]
    lean_deg: 10.0          # extra hip flexion during the reach
    reach_s: 0.8
    hold_s: 0.4
    return_s: 0.6
    motion_timeout_s: 5.0

experimenter:
  ros__parameters:
    protocol: "robot"       # robot (paper Sec. V) | infant (paper Sec. II)
    condition: "no_elation" # robot: no_elation | elation | dynamic | any_spell
    group: "non_walker"     # infant: nine_month | non_walker | walker_with_help | walker_without_help
    seed: 0                 # schedule and placement jitter
    epochs: 100
    trials_per_epoch: 10
    onset_epoch: 40         # walking onset once 40 epochs are done (paper: 40)
    switch_probability: 0.4 # close <-> far before a trial, until the onset (paper: 0.4)
    elation_from_epoch: 0   # condition elation: on once this many epochs are done (0 = all run)
    close_distance_m: 0.17  # inside the reach
    far_distance_m: 0.4     # out of reach, reachable by walking
    jitter_m: 0.005         # +- placement jitter ahead and sideways
    object_height_m: 0.375  # chest height
    infant_arm_m: 0.35      # infant shoulder-to-fingertip; scale = robot arm (MJCF) / this
    infant_jitter_m: 0.002  # infant: +- jitter, small so each distance keeps one decision state
    infant_repetitions: 3   # "time" 1..3
    infant_prior_trials: 30 # prior experience before the infant test
    infant_history: prior   # infant: prior (presentations; walkers elated by hypothesis) | life (stages of one dynamic robot)
    life_nine_month_epochs: 10  # life: young epochs a 9-month-old has lived
    life_walker_trials: 150 # life: trials a walker without help has lived after its first elated walk
    infant_interest: 20.0   # infant: decision 'interest' of the groups GROUPS marks interested
    service_timeout_s: 600.0
    exit_when_done: false   # true: exit 0 when the run is done
    start_timeout_s: 60.0
    place_subscribers: 1    # matched /object/place subscriptions before the first placement (2 with a recorder)
    trial_subscribers: 0    # matched /experiment/trial subscriptions before the first trial (neony_launch: 1, 2 recording)

recorder:
  ros__parameters:
    output: ""              # bag folder (must not exist or be empty); "" = runs/<date-time>/bag
    topics: []              # absolute names; [] = every topic, including ones appearing later
    exclude: []             # regular expressions (re.search) of topics not to record
    throttle: "/neony/scene=1"  # TOPIC=HZ,...: at most this rate in the bag (sim time)
    compression: "zstd"     # none | zstd | lz4 (MCAP chunk compression)
    chunk_size: 786432      # bytes per MCAP chunk (rosbag2's default, 768 KiB)
    max_chunk_age_s: 1.0    # wall time after which an open chunk is written: what SIGKILL can lose
    polling_interval_s: 0.1 # how often the graph is searched for new topics (wall time)
    queue_depth: 10000      # history depth of each recording subscription

player:
  ros__parameters:
    bag: ""                 # bag folder or .mcap file (required)
    rate: 1.0               # replay speed factor (run time)
    loop: false
    topics: []              # [] = every topic of the bag
    start_offset_s: 0.0     # start this long after the bag's first message
    clock: false            # publish /clock from the bag's log times
    clock_rate_hz: 40.0     # /clock rate between messages (wall time)
    paused: false           # start paused (/player/resume, /player/step)
    start_delay_s: 1.0      # wall time for discovery before the first message
    wait_for_subscribers: 0 # also wait until this many subscriptions are matched (0 = no)
    queue_depth: 1000       # history depth of each replay publisher
    wait_acked_s: 5.0       # at the end, wait this long at most for reliable acknowledgements

viewer:
  ros__parameters:
    address: "127.0.0.1"    # bind address of the WebSocket server (loopback: this machine only)
    port: 8765              # ws://address:port (Foxglove's default); 0 = any free port
    topics: []              # [] = every topic, including ones appearing later
    polling_interval_s: 0.2 # how often the graph is searched for topics that came or went
