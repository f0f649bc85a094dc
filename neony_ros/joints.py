"""The robot's actuated joint names, in the order used everywhere (no MuJoCo, no rclpy).

The MJCF model (``physics/models/neony.xml``) names its joints and actuators the same; the
physics wrapper checks the model against these at load time.
"""

#: The 4 joints of each leg, left leg first: the order of every posture's 8 angles.
LEG_JOINT_NAMES: tuple[str, ...] = (
    'left_hip_pitch', 'left_knee', 'left_ankle_pitch', 'left_ankle_roll',
    'right_hip_pitch', 'right_knee', 'right_ankle_pitch', 'right_ankle_roll',
)

#: The 3 joints of each arm, left arm first; after the legs in ``/joint_states``.
ARM_JOINT_NAMES: tuple[str, ...] = (
    'left_shoulder_pitch', 'left_shoulder_roll', 'left_elbow',
    'right_shoulder_pitch', 'right_shoulder_roll', 'right_elbow',
)

#: The hip pitch joints (the reach leans the trunk with them).
HIP_PITCH_JOINT_NAMES: tuple[str, ...] = ('left_hip_pitch', 'right_hip_pitch')
