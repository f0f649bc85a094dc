"""Suite-wide environment: DDS on loopback and a ROS domain of the suite's own."""

import os
import sys

# Set before any test imports rclpy: rcl reads these when a context is initialised.
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
# Two suite runs on one machine must never cross-talk: derive a domain from the pid unless
# the caller chose one (0-101 are the domains Fast DDS maps to valid ports on Linux).
os.environ.setdefault('ROS_DOMAIN_ID', str(20 + os.getpid() % 80))
os.environ.setdefault('MUJOCO_GL', 'egl')
sys.path.insert(0, os.path.dirname(__file__))
