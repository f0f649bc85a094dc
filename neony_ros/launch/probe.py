"""The launcher's own ROS node (a probe): one context, node and executor, and ``spin_until``.

Every place the launcher looks at a graph (a run's readers, the quick look's trials, a check
that a domain is free) makes its node with :func:`probe`: a context of its own (no rclpy
signal handlers: the launcher handles Ctrl-C), torn down in order when the block ends. A run
set keeps one probe per domain for all the runs it holds there (:func:`neony_ros.launch.run.
run_one`'s ``watch``): the probe has looked at the domain since it was made, so only its first
run waits for discovery.
"""

from contextlib import contextmanager
import time
from typing import Callable, Optional


class Probe:
    """A node and the executor that spins it, in a context of their own."""

    def __init__(self, name: str, domain_id: Optional[int] = None):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        self._rclpy = rclpy
        self.context = rclpy.Context()
        options = {} if domain_id is None else {'domain_id': domain_id}
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO,
                   **options)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._open = True
        self.domain_id = self.context.get_domain_id()
        self.born = time.monotonic()  # discovery on the domain runs from here
        self.runs = 0  # runs that this probe watched to their end (a kept probe: several)

    def looked_s(self) -> float:
        """How long this probe has been discovering its domain (s)."""
        return time.monotonic() - self.born

    def spin_once(self, timeout_sec: float) -> None:
        """Take at most one callback, waiting up to ``timeout_sec``."""
        self.executor.spin_once(timeout_sec=timeout_sec)

    def spin_until(self, predicate: Callable, timeout_s: float, period_s: float = 0.05,
                   stop: Optional[Callable] = None):
        """Spin until ``predicate()`` holds, ``timeout_s`` passed or ``stop()`` holds.

        Returns the value that ended the wait, not a second evaluation: a predicate over the
        graph can flip back (a topic that appeared meanwhile is not yet recorded), and a wait
        that was met must not be reported as one that timed out.
        """
        deadline = time.monotonic() + timeout_s
        while True:
            value = predicate()
            if value or time.monotonic() >= deadline or (stop and stop()):
                return value
            self.executor.spin_once(timeout_sec=period_s)

    def close(self) -> None:
        """Shut the executor down, destroy the node, shut the context down (once)."""
        if not self._open:
            return
        self._open = False
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)


@contextmanager
def probe(name: str = 'neony_launch', domain_id: Optional[int] = None):
    """Yield a :class:`Probe` on ``domain_id`` (None: ``ROS_DOMAIN_ID``); close it at the end."""
    p = Probe(name, domain_id)
    try:
        yield p
    finally:
        p.close()
