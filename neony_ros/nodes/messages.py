"""Building and reading standard messages: labelled arrays, stamps, durations, trajectories."""

from typing import Sequence

from builtin_interfaces.msg import Duration
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint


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


#: How much earlier than start + T a motion's final state may be stamped: the sim runs
#: round(T / timestep) steps, so the end moves by at most half a step, and the largest timestep
#: the sim accepts is 0.01 s. Modules also wait for that motion's own /neony/fallen or
#: /neony/touch, which the sim publishes only at a motion's end, so no earlier sample can pass.
MOTION_END_TOLERANCE_NS = 5_000_000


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

