"""Suite-wide environment: DDS on loopback and a ROS domain of the suite's own."""

import os
import sys

from neony_ros.rosenv import apply_ros_defaults

# Set before any test imports rclpy: rcl reads these when a context is initialised.
# Two suite runs on one machine must never cross-talk: a domain of the run's own unless the
# caller chose one; child processes inherit it.
apply_ros_defaults(own_domain=True)
os.environ.setdefault('MUJOCO_GL', 'egl')
sys.path.insert(0, os.path.dirname(__file__))
