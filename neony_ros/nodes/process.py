"""A node's process: init rclpy, build the node, spin, stop cleanly; the exit code."""

from contextlib import contextmanager
import signal
import sys
from typing import Callable

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import uninstall_signal_handlers

from neony_ros.nodes.parameters import ConfigError, remember_args
from neony_ros.rosenv import apply_ros_defaults


@contextmanager
def _signals_held():
    """Hold SIGINT/SIGTERM for a moment; a signal that came meanwhile is delivered after.

    rclpy 7.1 segfaults when Ctrl-C interrupts the construction of an executor (its
    signal-handler guard condition is finalised half-registered): measured here, 1 start in
    5 stopped right after start-up died with SIGSEGV.
    """
    held = {signal.SIGINT, signal.SIGTERM}
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def run_node(make_node: Callable[[], Node], args=None) -> int:
    """Init rclpy, build the node, spin until Ctrl-C or shutdown; return a process exit code.

    A bad ``--params-file`` or a refused parameter value prints one sentence and returns 2.
    Ctrl-C and SIGTERM stop alike: ``rclpy.init`` installs handlers for both (rclpy 7.1's
    default ``SignalHandlerOptions.ALL``) that shut the context down, spinning ends, and the
    node is destroyed here, so work a node finishes in ``destroy_node`` (the recorder's bag)
    is done on either signal (test_recorder checks SIGTERM, the other tests Ctrl-C).
    The executor is a SingleThreadedExecutor: the trial and motion services are coroutines
    awaiting nested calls, which the EventsExecutor of rclpy 7.1 does not run, and spun in a
    node's process the EventsExecutor ignored Ctrl-C and kept a core busy after shutdown.
    """
    apply_ros_defaults()
    try:
        rclpy.init(args=args)
        remember_args(rclpy.get_default_context(), args)
    except Exception as exc:  # rclpy raises RCLError for unparsable --ros-args/params files
        print(f'error: could not start ROS: {exc}', file=sys.stderr)
        return 2
    node = executor = None
    try:
        with _signals_held():
            executor = SingleThreadedExecutor()
        node = make_node()
        executor.add_node(node)
        executor.spin()
    except ConfigError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):  # Ctrl-C at any point: clean stop
        pass
    finally:
        # First stop rclpy's signal thread (uninstalling joins it): a signal wakes that thread
        # and the main thread at once, and the thread may still be triggering the executor's
        # signal guard condition while executor.shutdown() frees it. rclpy 7.1 orders it the
        # other way round (try_shutdown uninstalls last): measured here, 6 of 40 recorders
        # stopped with Ctrl-C died with SIGSEGV in rcl_trigger_guard_condition that way.
        uninstall_signal_handlers()
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0

