"""Environment defaults every process of the project applies before rclpy starts DDS."""

import os


def apply_ros_defaults(environ=os.environ) -> None:
    """Keep DDS discovery on loopback unless the user chose otherwise (set it explicitly)."""
    environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
