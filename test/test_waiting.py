"""Awaiting with timeouts (neony_ros.nodes.waiting) leaves nothing behind in the node."""

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from neony_ros.nodes.waiting import wait_for


def test_a_thousand_timed_waits_leave_no_entity_in_the_callback_group():
    """A wait leaves no reference behind (rclpy 7.1 keeps one per entity: ros2/rclpy#1356).

    A wait's timer is taken out of its group again, so a node that waits a few times per trial
    does not grow with the trials (``make soak``).
    """
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('waiting_test', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        group = node.default_callback_group
        before = len(group.entities)
        results = []

        async def waits():
            for k in range(1000):
                future = Future()
                if k % 2:
                    future.set_result(True)  # done at once: no timer at all
                    results.append(await wait_for(node, future, 10.0, None))
                else:  # the timer fires: the wait times out
                    results.append(await wait_for(node, future, 1e-4, None))
        task = executor.create_task(waits())
        executor.spin_until_future_complete(task, timeout_sec=60.0)
        assert task.done() and results == [False, True] * 500
        assert len(group.entities) == before
        assert not list(node.timers)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
