"""Building and reading standard messages: labelled arrays, stamps, durations, trajectories."""

from typing import Sequence

from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point, PointStamped
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from neony_ros.names import WORLD_FRAME


def labelled_array(values, labels: Sequence[str]) -> Float64MultiArray:
    """Pack an N-d array into Float64MultiArray with one labelled dimension per axis."""
    import numpy as np
    a = np.asarray(values, dtype=float)
    if a.ndim != len(labels):
        raise ValueError(f'{a.ndim}-d array needs {a.ndim} labels, got {len(labels)}.')
    msg = Float64MultiArray()
    stride = a.size
    for size, label in zip(a.shape, labels):
        msg.layout.dim.append(MultiArrayDimension(label=label, size=size, stride=stride))
        stride //= max(size, 1)
    msg.data = a.ravel().tolist()
    return msg


def place_message(x: float, y: float, z: float) -> PointStamped:
    """Return the ``/object/place`` request for the ball at (x, y, z) in the world frame."""
    msg = PointStamped(point=Point(x=float(x), y=float(y), z=float(z)))
    msg.header.frame_id = WORLD_FRAME
    return msg


def stamp_ns(stamp) -> int:
    """Return a builtin_interfaces Time (or Duration) as whole nanoseconds."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def duration_msg(seconds: float) -> Duration:
    """Return ``seconds`` as a Duration of whole nanoseconds (what the sim reads back)."""
    sec, nanosec = divmod(round(float(seconds) * 1e9), 1_000_000_000)
    return Duration(sec=sec, nanosec=nanosec)


def trajectory_message(names, times_s, positions) -> JointTrajectory:
    """Build the JointTrajectory for (names, times, positions rows), times in whole ns."""
    import numpy as np
    msg = JointTrajectory(joint_names=list(names))
    for t, row in zip(times_s, np.atleast_2d(positions), strict=True):
        msg.points.append(JointTrajectoryPoint(positions=[float(v) for v in row],
                                               time_from_start=duration_msg(t)))
    return msg

