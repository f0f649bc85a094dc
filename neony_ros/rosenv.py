"""Environment defaults every process of the project applies before rclpy starts DDS."""

import os

#: Set (to 1) by ``neony_launch`` for a node process it starts early, while it still checks
#: the domain: the process does its imports (0.25-0.4 s of CPU each), then waits for the
#: line ``go`` on its stdin before it joins DDS (``nodes/process.py``).
START_GATE_ENV = 'NEONY_START_GATE'


def apply_ros_defaults(environ=os.environ, own_domain: bool = False) -> None:
    """Keep DDS discovery on loopback unless the user chose otherwise (set it explicitly).

    ``own_domain``: also pick a ROS domain of this process's own (20-99, from the pid) unless
    ``ROS_DOMAIN_ID`` is set, so a benchmark, experiment or test run never meets another's nodes.
    """
    environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    if own_domain:
        environ.setdefault('ROS_DOMAIN_ID', str(20 + os.getpid() % 80))
