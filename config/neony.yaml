# Defaults of every neony_ros node, as ros__parameters (mirrors the typed defaults in code:
# neony_ros/model/*.py; test/test_config.py checks they agree). Pass it with
#   ros2 run neony_ros <exe> --ros-args --params-file config/neony.yaml
affect:
  ros__parameters:
    leak_rate: 1.0          # L in df/dt = -L*f + A_o (paper: 1)
    dt: 1.0                 # integration step per outcome (s)
    input_failure: 1.0      # A_o of a failure
    input_success: 0.0      # A_o of a success
    input_none: 0.0         # A_o of 'none' (no response)
    elation_mode: "off"     # off | on | dynamic
    spell_threshold: 0.6    # dynamic: frustration counted as a frustrated spell
    spell_trials: 5         # dynamic: minimum spell length (outcomes)
    drop: 0.4               # dynamic: one-step fall that ends a spell in elation
    duration_trials: 20     # dynamic: outcomes that elation lasts

decision:
  ros__parameters:
    seed: 0
    learning_rate: 0.1      # alpha
    reward_success: 60.0    # paper: 60
    reward_failure: -30.0   # paper: -30
    reward_none: 0.0
    initial_q: 0.0
    tau_min: 1.0            # tau = tau_min + tau_gain * frustration
    tau_gain: 20.0
    distance_bin_edges_m: [0.16, 0.20, 0.24, 0.28, 0.32]
    module_timeout_s: 30.0
    affect_timeout_s: 5.0
