"""A small in-process node graph for experiments: nodes on one SingleThreadedExecutor."""

import os
import time

from geometry_msgs.msg import Point, PointStamped
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger

from neony_ros import interfaces as ifc
from neony_ros.rosenv import apply_ros_defaults


def ros_environment(default_domain: int) -> None:
    """DDS on loopback and a ROS domain of the experiment's own unless the user chose one."""
    apply_ros_defaults()
    os.environ.setdefault('ROS_DOMAIN_ID', str(default_domain))


def overrides(values: dict) -> list:
    """Turn ``{name: value}`` into a node's parameter_overrides."""
    return [Parameter(name, value=value) for name, value in values.items()]


class Graph:
    """Nodes in one rclpy context on one SingleThreadedExecutor, with a probe node."""

    def __init__(self):
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.nodes = []
        self.probe = self.add(Node('experiment_probe', context=self.context))
        self._place = self.probe.create_publisher(ifc.OBJECT_PLACE.type, ifc.OBJECT_PLACE.name,
                                                  ifc.OBJECT_PLACE.qos)
        self._clients = {}
        self.distance_m = None
        self.probe.create_subscription(ifc.OBJECT_DISTANCE.type, ifc.OBJECT_DISTANCE.name,
                                       self._on_distance, ifc.OBJECT_DISTANCE.qos)

    def _on_distance(self, msg) -> None:
        self.distance_m = msg.data

    def add(self, node):
        """Put ``node`` on the executor."""
        self.executor.add_node(node)
        self.nodes.append(node)
        return node

    def spin_until(self, predicate, timeout_s: float) -> bool:
        """Spin until ``predicate()`` or the timeout; return the predicate."""
        deadline = time.monotonic() + timeout_s
        while not predicate():
            if time.monotonic() > deadline:
                return bool(predicate())
            self.executor.spin_once(timeout_sec=0.05)
        return True

    def trigger(self, name: str, timeout_s: float = 60.0):
        """Call a Trigger service and return its response (RuntimeError on a timeout)."""
        client = self._clients.get(name)
        if client is None:
            client = self._clients[name] = self.probe.create_client(Trigger, name)
        if not self.spin_until(client.service_is_ready, timeout_s):
            raise RuntimeError(f'service {name} never appeared')
        future = client.call_async(Trigger.Request())
        if not self.spin_until(future.done, timeout_s):
            raise RuntimeError(f'service {name} did not answer within {timeout_s:g} s')
        return future.result()

    def place_object(self, x: float, y: float, z: float, expected_distance_m: float) -> None:
        """Move the ball and wait until the sim reports the expected distance."""
        if not self.spin_until(lambda: self._place.get_subscription_count() > 0, 10.0):
            raise RuntimeError('no sim node subscribes to /object/place')
        self._place.publish(PointStamped(point=Point(x=float(x), y=float(y), z=float(z))))
        if not self.spin_until(lambda: self.distance_m is not None
                               and abs(self.distance_m - expected_distance_m) < 1e-6, 10.0):
            raise RuntimeError('the sim did not report the placed object')

    def close(self) -> None:
        """Destroy everything."""
        for node in reversed(self.nodes):
            self.executor.remove_node(node)
            node.destroy_node()
        self.executor.shutdown()
        rclpy.try_shutdown(context=self.context)
