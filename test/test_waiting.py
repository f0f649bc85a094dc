"""Awaiting with timeouts (neony_ros.ros.waiting): exact timeouts, nothing left behind."""

import time

import rclpy
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from neony_ros.ros.executor import LeanExecutor
from neony_ros.ros.waiting import deadlines, sleep, wait_for


def _graph(name):
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(name, context=context)
    return context, node


def test_a_thousand_timed_waits_make_one_timer_and_leave_nothing_behind():
    """Every wait of a node shares one deadline timer; the node does not grow with the waits.

    (A timer per wait changed the node's entities twice per wait, and rclpy 7.1 keeps a
    reference per entity in its callback group for good: ros2/rclpy#1356, ``make soak``.)
    """
    context, node = _graph('waiting_test')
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
                    future.set_result(True)  # done at once: no deadline at all
                    results.append(await wait_for(node, future, 10.0))
                else:  # the deadline passes: the wait times out
                    results.append(await wait_for(node, future, 1e-4))
        task = executor.create_task(waits())
        executor.spin_until_future_complete(task, timeout_sec=60.0)
        assert task.done() and results == [False, True] * 500
        assert len(group.entities) == before
        assert len(list(node.timers)) == 1
        assert len(deadlines(node)) == 0
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def test_overlapping_waits_each_time_out_at_their_own_deadline():
    """Three coroutines wait at once (the latest-made the shortest); each wakes on time.

    One of them holds a mutually exclusive group: its timeout still fires.
    """
    context, node = _graph('deadline_test')
    executor = LeanExecutor(context=context)
    executor.add_node(node)
    woke = {}
    t0 = time.monotonic()

    async def wait(name, seconds):
        await sleep(node, seconds)
        woke[name] = time.monotonic() - t0

    async def held():  # a timer's coroutine: holds its mutually exclusive group meanwhile
        starter.cancel()
        await wait('held', 0.3)
    try:
        executor.create_task(wait('long', 0.6))
        starter = node.create_timer(1e-6, held, callback_group=MutuallyExclusiveCallbackGroup())
        executor.create_task(wait('short', 0.1))
        deadline = time.monotonic() + 10.0
        while len(woke) < 3 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=1.0)
        assert sorted(woke, key=woke.get) == ['short', 'held', 'long']
        for name, seconds in (('short', 0.1), ('held', 0.3), ('long', 0.6)):
            assert seconds <= woke[name] < seconds + 0.25
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def test_waits_that_end_early_do_not_pile_up_until_their_deadlines():
    """Ten thousand waits answered at once, each with a long timeout, keep a small heap."""
    context, node = _graph('prune_test')
    executor = LeanExecutor(context=context)
    executor.add_node(node)
    try:
        async def waits():
            for _ in range(10_000):
                future = Future()
                executor.create_task(future.set_result, True)  # answered in the next turn
                assert await wait_for(node, future, 60.0)
        task = executor.create_task(waits())
        executor.spin_until_future_complete(task, timeout_sec=60.0)
        assert task.done() and task.exception() is None
        assert len(deadlines(node)) <= 512
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def test_a_lost_answer_is_asked_again_only_where_allowed_and_each_retry_is_said():
    """A server that never answers the first request (as if its answer were lost on the wire)."""
    from std_srvs.srv import Trigger

    from neony_ros.ros.waiting import call_service

    context, node = _graph('retry_test')
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    calls, held = [], Future()

    async def serve(request, response):
        calls.append(len(calls) + 1)
        if len(calls) == 1:
            await held  # never answered: the caller must ask again
        response.success = True
        response.message = f'call {calls[-1]}'
        return response

    group = ReentrantCallbackGroup()  # the held request must not hold up the next ones
    node.create_service(Trigger, '/retry_test/serve', serve, callback_group=group)
    client = node.create_client(Trigger, '/retry_test/serve', callback_group=group)
    said, results = [], []

    async def call(**retry):
        try:
            results.append((await call_service(node, client, Trigger.Request(), 3.0,
                                               **retry)).message)
        except TimeoutError as exc:
            results.append(str(exc))
    try:
        task = executor.create_task(call(retry_s=0.2, on_retry=said.append))
        executor.spin_until_future_complete(task, timeout_sec=30.0)
        assert results == ['call 2'] and len(calls) == 2
        assert said == ['service /retry_test/serve did not answer within 0.2 s; asking again '
                        '(an answer can be lost while the server matches this client).']
        calls.clear()
        task = executor.create_task(call())  # not allowed to ask twice: one request, timeout
        executor.spin_until_future_complete(task, timeout_sec=30.0)
        assert results[-1] == 'service /retry_test/serve did not answer within 3 s.'
        assert len(calls) == 1
    finally:
        held.set_result(None)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
