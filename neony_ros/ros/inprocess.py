"""Several nodes on one executor in one process (tests, experiments, scripts).

Every spin is bounded: :meth:`InProcessGraph.spin_until` and the service helpers take a
timeout of wall time and never sleep.
"""

import time

import rclpy
from rclpy.node import Node
from std_srvs.srv import Trigger

from neony_ros.ros import executor as executors
from neony_ros.ros.env import apply_ros_defaults
from neony_ros.ros.parameters import remember_args
from neony_ros.ros.waiting import STEADY

#: Longest single wait of :meth:`InProcessGraph.spin_until` (s).
SPIN_STEP_S = 0.05


class InProcessGraph:
    """Nodes in one rclpy Context on one executor, plus a ``probe`` node for the caller."""

    def __init__(self, args=None, probe_name: str = 'probe', executor_class=None):
        apply_ros_defaults()
        self.context = rclpy.Context()
        rclpy.init(args=args, context=self.context)
        remember_args(self.context, args)
        if executor_class is None:  # LeanExecutor on the rclpy it was written for
            executor_class = executors.executor_class()
        self.executor = executor_class(context=self.context)
        self.nodes = []
        self._clients = {}
        self.probe = self.add(Node(probe_name, context=self.context))
        self._wake = self.probe.create_timer(SPIN_STEP_S, lambda: None, clock=STEADY)

    def add(self, node):
        """Put ``node`` on the executor; it is destroyed at close, in reverse order."""
        self.executor.add_node(node)
        self.nodes.append(node)
        return node

    def spin_until(self, predicate, timeout_s: float) -> bool:
        """Spin until ``predicate()`` is true or ``timeout_s`` passes; return the predicate."""
        deadline = time.monotonic() + timeout_s
        while not predicate():
            if time.monotonic() >= deadline:
                return bool(predicate())
            # No timeout here: rclpy makes (and later destroys) an rcl timer for every wait
            # with a timeout, which costs a trial more than its physics. The probe's
            # steady wake timer ends a wait at least every SPIN_STEP_S instead, so the deadline
            # is still checked.
            self.executor.spin_once()
        return True

    def call(self, client, request, timeout_s: float = 10.0):
        """Call a service and spin until it answers; TimeoutError with a sentence if not."""
        if not self.spin_until(client.service_is_ready, timeout_s):
            raise TimeoutError(f'service {client.srv_name} did not appear within {timeout_s:g} s')
        future = client.call_async(request)
        if not self.spin_until(future.done, timeout_s):
            client.remove_pending_request(future)
            raise TimeoutError(f'service {client.srv_name} did not answer within '
                               f'{timeout_s:g} s')
        return future.result()

    def trigger(self, name: str, timeout_s: float = 60.0):
        """Call the std_srvs/Trigger service ``name`` from the probe node."""
        client = self._clients.get(name)
        if client is None:
            client = self._clients[name] = self.probe.create_client(Trigger, name)
        return self.call(client, Trigger.Request(), timeout_s)

    def close(self) -> None:
        """Destroy the nodes in reverse order, then the executor and the context."""
        for node in reversed(self.nodes):
            self.executor.remove_node(node)
            node.destroy_node()
        self.executor.shutdown()
        rclpy.try_shutdown(context=self.context)
