"""Environment defaults every process of the project applies before rclpy starts DDS."""

import os


def apply_ros_defaults(environ=os.environ, own_domain: bool = False) -> None:
    """Keep DDS discovery on loopback unless the user chose otherwise (set it explicitly).

    ``own_domain``: also pick a ROS domain of this process's own (20-99, from the pid) unless
    ``ROS_DOMAIN_ID`` is set, so a benchmark, experiment or test run never meets another's nodes.
    """
    environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    if own_domain:
        environ.setdefault('ROS_DOMAIN_ID', str(20 + os.getpid() % 80))
