"""A small in-process node graph for experiments: nodes on one SingleThreadedExecutor."""


from geometry_msgs.msg import Point, PointStamped
from rclpy.parameter import Parameter

from neony_ros.ros import topics as ifc
from neony_ros.ros.inprocess import InProcessGraph


def overrides(values: dict) -> list:
    """Turn ``{name: value}`` into a node's parameter_overrides."""
    return [Parameter(name, value=value) for name, value in values.items()]


class Graph(InProcessGraph):
    """The in-process graph with a probe that can place the ball and read its distance."""

    def __init__(self):
        super().__init__(probe_name='experiment_probe')
        self._place = self.probe.create_publisher(ifc.OBJECT_PLACE.type, ifc.OBJECT_PLACE.name,
                                                  ifc.OBJECT_PLACE.qos)
        self.distance_m = None
        ifc.subscribe(self.probe, ifc.OBJECT_DISTANCE, self._on_distance)

    def _on_distance(self, msg) -> None:
        self.distance_m = msg.data

    def place_object(self, x: float, y: float, z: float, expected_distance_m: float) -> None:
        """Move the ball and wait until the sim reports the expected distance."""
        if not self.spin_until(lambda: self._place.get_subscription_count() > 0, 10.0):
            raise RuntimeError('no sim node subscribes to /object/place')
        self._place.publish(PointStamped(point=Point(x=float(x), y=float(y), z=float(z))))
        if not self.spin_until(lambda: self.distance_m is not None
                               and abs(self.distance_m - expected_distance_m) < 1e-6, 10.0):
            raise RuntimeError('the sim did not report the placed object')
