"""Plumbing shared by every node: parameters from typed specs, awaiting with timeouts, main()."""

import sys
from typing import Callable, Optional, Sequence

from builtin_interfaces.msg import Duration
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from neony_ros import params
from neony_ros.rosenv import apply_ros_defaults

# Timeouts are wall-clock limits: they must fire even while sim time (use_sim_time) stands still.
_STEADY = Clock(clock_type=ClockType.STEADY_TIME)


class ConfigError(ValueError):
    """A parameter value that is not allowed; the message is one sentence for the user."""


def _descriptor(name: str, default, spec: params.Spec) -> ParameterDescriptor:
    d = ParameterDescriptor(name=name, description=spec.description,
                            additional_constraints=f'Allowed: {spec.allowed()}.',
                            read_only=spec.read_only)
    scalar = not isinstance(default, (tuple, list, str, bool))
    if scalar and spec.low is not None and spec.high is not None:
        if isinstance(default, int):
            d.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high),
                                            step=1)]
        else:
            d.floating_point_range = [FloatingPointRange(from_value=float(spec.low),
                                                         to_value=float(spec.high), step=0.0)]
    return d


def _coerce(value, default, spec: params.Spec):
    """Read a value the way the user meant it.

    An integer written for a floating-point parameter (``1`` for ``1.0``) is that number, and
    for a choice among ``'on'``/``'off'`` YAML's bools (``-p elation_mode:=off`` parses as
    false) are those words.
    """
    if isinstance(value, bool) and spec.choices and {'on', 'off'} <= set(spec.choices):
        return 'on' if value else 'off'
    if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if isinstance(default, tuple) and isinstance(value, (list, tuple)):
        return [float(v) if isinstance(v, int) and not isinstance(v, bool) else v for v in value]
    return value


def declare_config(node: Node, cls, on_change: Optional[Callable] = None,
                   extra: Sequence[str] = ()):
    """Declare every parameter of config dataclass ``cls`` on ``node``; return the config.

    Values from ``--params-file``/``-p`` are checked here with the project's own sentences
    (raising :class:`ConfigError`), an override naming no declared parameter is refused rather
    than ignored, and later ``set_parameters`` calls are validated before they apply; after a
    successful change ``on_change(new_config)`` runs. ``extra`` names parameters the node
    declares itself.
    """
    table = params.specs(cls)
    overrides = dict(getattr(node, '_parameter_overrides', {}))
    known = set(table) | set(extra) | {'use_sim_time'}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise ConfigError(
            f"node '{node.get_name()}' has no parameter(s) {', '.join(unknown)}; "
            f"its parameters are {', '.join(sorted(known))}.")
    values = {}
    for name, (default, spec) in table.items():
        value = default
        if name in overrides:
            value = _coerce(overrides[name].value, default, spec)
            why = params.check_value(name, value, default, spec)
            if why:
                raise ConfigError(why)
        values[name] = value
        node.declare_parameter(name, list(value) if isinstance(value, tuple) else value,
                               _descriptor(name, default, spec), ignore_override=True)

    def validate(changed):
        for p in changed:
            if p.name in table:
                default, spec = table[p.name]
                why = params.check_value(p.name, _coerce(p.value, default, spec), default, spec)
                if why:
                    return SetParametersResult(successful=False, reason=why)
        return SetParametersResult(successful=True)

    def applied(changed):
        if on_change is not None and any(p.name in table for p in changed):
            on_change(current_config(node, cls))

    node.add_on_set_parameters_callback(validate)
    node.add_post_set_parameters_callback(applied)
    return params.build(cls, values)


def current_config(node: Node, cls):
    """Build config ``cls`` from the node's current parameter values."""
    table = params.specs(cls)
    return params.build(cls, {name: _coerce(node.get_parameter(name).value, default, spec)
                              for name, (default, spec) in table.items()})


def set_parameter(node: Node, name: str, value) -> SetParametersResult:
    """Set one parameter on ``node`` (a convenience for launchers and tests)."""
    return node.set_parameters([Parameter(name, value=value)])[0]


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


class Waiters:
    """Coroutines awaiting a condition on state that subscription callbacks update.

    Callbacks call :meth:`check` after each update; :meth:`until` returns once the predicate
    holds, or False after ``timeout_s`` of wall time. No polling, no sleeps.
    """

    def __init__(self, node: Node, group):
        self._node, self._group = node, group
        self._items = []

    def check(self) -> None:
        """Wake every waiter whose predicate now holds."""
        for predicate, future in self._items:
            if not future.done() and predicate():
                future.set_result(True)
        self._items = [(p, f) for p, f in self._items if not f.done()]

    async def until(self, predicate, timeout_s: float) -> bool:
        """Await ``predicate()``; return whether it held within ``timeout_s``."""
        if predicate():
            return True
        future = Future()
        self._items.append((predicate, future))
        if await wait_for(self._node, future, timeout_s, self._group):
            return True
        self._items = [(p, f) for p, f in self._items if f is not future]
        return False


async def wait_for(node: Node, future: Future, timeout_s: float, group) -> bool:
    """Await ``future`` for at most ``timeout_s`` of wall time; return whether it completed.

    rclpy futures have no timeout of their own; a one-shot wall-clock timer in ``group``
    wakes the awaiting coroutine instead.
    """
    if future.done():
        return True
    waker = Future()
    future.add_done_callback(lambda _f: waker.done() or waker.set_result(True))
    timer = node.create_timer(timeout_s, lambda: waker.done() or waker.set_result(False),
                              callback_group=group, clock=_STEADY)
    try:
        return bool(await waker)
    finally:
        node.destroy_timer(timer)


async def sleep(node: Node, duration_s: float, group) -> None:
    """Yield to the executor for ``duration_s`` of wall time (for polling what has no event)."""
    await wait_for(node, Future(), duration_s, group)


async def call_service(node: Node, client, request, timeout_s: float, group):
    """Call ``client`` and await its response; raise TimeoutError with a sentence on failure.

    A request sent before the server is discovered would be lost, so readiness is awaited
    first (polled every 5 ms within the same deadline).
    """
    start = _STEADY.now().nanoseconds
    while not client.service_is_ready():
        left = timeout_s - (_STEADY.now().nanoseconds - start) * 1e-9
        if left <= 0.0:
            raise TimeoutError(f'service {client.srv_name} is not available '
                               f'(waited {timeout_s:g} s).')
        await sleep(node, min(0.005, left), group)
    left = timeout_s - (_STEADY.now().nanoseconds - start) * 1e-9
    future = client.call_async(request)
    if not await wait_for(node, future, max(left, 1e-3), group):
        client.remove_pending_request(future)
        raise TimeoutError(f'service {client.srv_name} did not answer within {timeout_s:g} s.')
    return future.result()


def run_node(make_node: Callable[[], Node], args=None) -> int:
    """Init rclpy, build the node, spin until Ctrl-C or shutdown; return a process exit code.

    A bad ``--params-file`` or a refused parameter value prints one sentence and returns 2.
    The executor is a SingleThreadedExecutor: the trial and motion services are coroutines
    awaiting nested calls, which the EventsExecutor of rclpy 7.1 does not run, and spun in a
    node's process the EventsExecutor ignored Ctrl-C and kept a core busy after shutdown.
    """
    apply_ros_defaults()
    try:
        rclpy.init(args=args)
    except Exception as exc:  # rclpy raises RCLError for unparsable --ros-args/params files
        print(f'error: could not start ROS: {exc}', file=sys.stderr)
        return 2
    node = executor = None
    try:
        node = make_node()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        executor.spin()
    except ConfigError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):  # Ctrl-C at any point: clean stop
        pass
    finally:
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0

