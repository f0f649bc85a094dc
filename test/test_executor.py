"""LeanExecutor runs the same callbacks, in the same order, as rclpy's SingleThreadedExecutor."""

import time

import pytest
import rclpy
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import Int32
from std_srvs.srv import Trigger

from neony_ros.ros.env import apply_ros_defaults
from neony_ros.ros.executor import LeanExecutor

EXECUTORS = [SingleThreadedExecutor, LeanExecutor]


@pytest.fixture
def context():
    apply_ros_defaults()
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)


def spin_until(executor, predicate, timeout_s=10.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while not predicate() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    return predicate()


def scenario(context, executor_class) -> list:
    """Return the callbacks, in the order they ran, of a node that uses every kind of entity.

    It publishes to itself, calls its own service from a coroutine, and makes and destroys
    entities inside callbacks.
    """
    executor = executor_class(context=context)
    node = Node('order', context=context)
    executor.add_node(node)
    log = []
    reentrant = ReentrantCallbackGroup()
    pub = node.create_publisher(Int32, 'order_numbers', 100)
    node.create_subscription(Int32, 'order_numbers', lambda m: log.append(('sub', m.data)), 100)

    def serve(request, response):
        log.append(('service',))
        response.success, response.message = True, 'served'
        return response
    node.create_service(Trigger, 'order_service', serve, callback_group=reentrant)
    client = node.create_client(Trigger, 'order_service', callback_group=reentrant)
    state = {'n': 0, 'late': None, 'done': False}

    async def tick():
        state['n'] += 1
        log.append(('tick', state['n']))
        if state['n'] <= 3:
            pub.publish(Int32(data=state['n']))
        if state['n'] == 2:  # an entity made inside a callback is waited on from the next turn
            state['late'] = node.create_timer(
                0.001, lambda: (log.append(('late',)), node.destroy_timer(state['late'])))
        if state['n'] == 4:
            response = await client.call_async(Trigger.Request())
            log.append(('answer', response.message))
            state['done'] = True
            node.destroy_timer(timer)
    assert spin_until(executor, client.service_is_ready)
    timer = node.create_timer(0.01, tick, callback_group=reentrant)
    try:
        assert spin_until(executor, lambda: state['done'] and len(
            [e for e in log if e[0] == 'sub']) == 3)
        for _ in range(5):  # nothing else runs: the destroyed timers are gone from the wait set
            executor.spin_once(timeout_sec=0.02)
    finally:
        executor.shutdown()
        node.destroy_node()
    return log


def test_the_lean_executor_runs_every_callback_rclpy_runs_and_in_causal_order(context):
    rclpy_log = scenario(context, SingleThreadedExecutor)
    lean_log = scenario(context, LeanExecutor)
    # Timers and DDS delivery race, so the interleaving of kinds may differ; each kind's own
    # sequence and every cause-before-effect may not.
    assert sorted(lean_log) == sorted(rclpy_log)
    for log in (rclpy_log, lean_log):
        assert [e for e in log if e[0] == 'tick'] == [('tick', k) for k in range(1, 5)]
        assert [e for e in log if e[0] == 'sub'] == [('sub', k) for k in range(1, 4)]
        assert log.index(('tick', 2)) < log.index(('late',))
        assert log.index(('tick', 4)) < log.index(('service',)) < log.index(('answer', 'served'))
        assert log.count(('late',)) == 1  # destroyed in its own callback: runs once


def test_ready_entities_run_in_rclpy_s_order_timers_subscriptions_guards_services(context):
    """Everything ready in one wait runs as rclpy orders it.

    Timers, then subscriptions, guard conditions, clients and services.
    """
    orders = []
    for executor_class in EXECUTORS:
        executor = executor_class(context=context)
        node = Node('ready', context=context)
        executor.add_node(node)
        log = []
        pub = node.create_publisher(Int32, 'ready_numbers', 10)
        sub = node.create_subscription(Int32, 'ready_numbers', lambda m: log.append('sub'), 10)
        guard = node.create_guard_condition(lambda: log.append('guard'))
        node.create_service(Trigger, 'ready_service',
                            lambda req, res: (log.append('service'), res)[1])
        client = node.create_client(Trigger, 'ready_service')
        try:
            assert spin_until(executor, lambda: client.service_is_ready() and
                              sub.get_publisher_count() == 1)
            future = client.call_async(Trigger.Request())
            pub.publish(Int32(data=1))
            guard.trigger()
            timer = node.create_timer(0.001, lambda: (log.append('timer'), timer.cancel()))
            # Let the request and the message arrive and the timer expire before any wait.
            deadline = time.monotonic() + 0.2
            while time.monotonic() < deadline:
                pass
            assert spin_until(executor, lambda: future.done() and len(log) == 4)
        finally:
            executor.shutdown()
            node.destroy_node()
        orders.append(log)
    assert orders[0] == ['timer', 'sub', 'guard', 'service']
    assert orders[1] == orders[0]


@pytest.mark.parametrize('executor_class', EXECUTORS, ids=lambda c: c.__name__)
def test_a_mutually_exclusive_group_runs_one_callback_at_a_time(context, executor_class):
    """A coroutine holding its group keeps the group's other callbacks waiting until it ends."""
    executor = executor_class(context=context)
    node = Node('exclusive', context=context)
    executor.add_node(node)
    group = MutuallyExclusiveCallbackGroup()
    log = []
    release = rclpy.task.Future()

    async def holder():
        log.append('holder starts')
        holder_timer.cancel()
        await release
        log.append('holder ends')

    def other():
        log.append('other')
        other_timer.cancel()
    holder_timer = node.create_timer(0.01, holder, callback_group=group)
    other_timer = node.create_timer(0.02, other, callback_group=group)
    try:
        assert spin_until(executor, lambda: 'holder starts' in log)
        for _ in range(10):
            executor.spin_once(timeout_sec=0.01)
        assert log == ['holder starts']
        release.set_result(True)
        assert spin_until(executor, lambda: 'other' in log)
        assert log == ['holder starts', 'holder ends', 'other']
    finally:
        executor.shutdown()
        node.destroy_node()


@pytest.mark.parametrize('executor_class', EXECUTORS, ids=lambda c: c.__name__)
def test_spin_once_with_a_timeout_returns_when_nothing_is_ready(context, executor_class):
    executor = executor_class(context=context)
    node = Node('idle', context=context)
    executor.add_node(node)
    try:
        t0 = time.monotonic()
        executor.spin_once(timeout_sec=0.05)
        assert 0.04 < time.monotonic() - t0 < 2.0
    finally:
        executor.shutdown()
        node.destroy_node()


def test_a_node_added_later_is_spun_and_a_removed_node_is_not(context):
    executor = LeanExecutor(context=context)
    first = Node('first', context=context)
    executor.add_node(first)
    heard = []
    executor.spin_once(timeout_sec=0.01)  # the kept wait set is sized for one node
    second = Node('second', context=context)
    second.create_timer(0.01, lambda: heard.append('second'))
    executor.add_node(second)
    try:
        assert spin_until(executor, lambda: heard)
        executor.remove_node(second)
        n = len(heard)
        for _ in range(5):
            executor.spin_once(timeout_sec=0.02)
        assert len(heard) == n
    finally:
        executor.shutdown()
        second.destroy_node()
        first.destroy_node()


@pytest.mark.parametrize('executor_class', EXECUTORS, ids=lambda c: c.__name__)
def test_an_exception_in_a_plain_callback_reaches_the_caller_of_spin_once(context,
                                                                         executor_class):
    executor = executor_class(context=context)
    node = Node('raising', context=context)
    executor.add_node(node)

    def fail():
        timer.cancel()
        raise ValueError('the callback failed')
    timer = node.create_timer(0.001, fail)
    try:
        with pytest.raises(ValueError, match='the callback failed'):
            for _ in range(100):
                executor.spin_once(timeout_sec=0.05)
    finally:
        executor.shutdown()
        node.destroy_node()


@pytest.mark.parametrize('executor_class', EXECUTORS, ids=lambda c: c.__name__)
def test_a_coroutine_whose_future_another_coroutine_completes_goes_on_at_once(context,
                                                                            executor_class):
    """One task ending what another awaits is enough: no further message, timer or timeout.

    The waiter is looked at before the task that completes its future, in the same turn.
    rclpy's executor wakes again because the message's callback triggered its guard
    condition; the lean executor, whose plain callbacks do not, polls instead of waiting
    because a suspended task's future is done.
    """
    executor = executor_class(context=context)
    node = Node('cascade', context=context)
    executor.add_node(node)
    pub = node.create_publisher(Int32, 'cascade_go', 10)
    go, handoff, log = rclpy.task.Future(), rclpy.task.Future(), []
    sub = node.create_subscription(Int32, 'cascade_go', lambda m: go.set_result(m.data), 10)

    async def completer():
        await go
        log.append('completer')
        handoff.set_result(True)

    async def waiter():
        await handoff
        log.append('waiter')
    executor.create_task(completer)
    executor.create_task(waiter)  # newer: rclpy's order looks at it first
    try:
        assert spin_until(executor, lambda: sub.get_publisher_count() == 1)
        for _ in range(5):  # both suspended, nothing pending
            executor.spin_once(timeout_sec=0.01)
        pub.publish(Int32(data=1))
        t0 = time.monotonic()
        while 'waiter' not in log and time.monotonic() - t0 < 10.0:
            executor.spin_once(timeout_sec=2.0)
        assert log == ['completer', 'waiter']
        assert time.monotonic() - t0 < 1.0
    finally:
        executor.shutdown()
        node.destroy_node()


def test_the_lean_executor_runs_only_on_the_rclpy_versions_the_suite_ran_it_on(capsys):
    from neony_ros.ros import executor as executors
    assert executors.lean_unsupported(executors.rclpy_version()) is None  # the pinned rclpy
    assert executors.executor_class() is LeanExecutor
    assert executors.lean_unsupported('7.1.6') is None
    assert 'rclpy 7.1.9 is not a version the suite has run it on (7.1.5, 7.1.6)' in \
        executors.lean_unsupported('7.1.9')  # a patch release may change what it reads
    assert 'rclpy 8.0.1 is not a version' in executors.lean_unsupported('8.0.1')
    assert 'cannot be read' in executors.lean_unsupported(None)
    executors._WARNED.clear()
    try:
        assert executors.executor_class('9.0.0') is SingleThreadedExecutor
        assert executors.executor_class('9.0.0') is SingleThreadedExecutor
    finally:
        executors._WARNED.clear()
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines == ["neony_ros: warning: LeanExecutor not used (rclpy 9.0.0 is not a version "
                     "the suite has run it on (7.1.5, 7.1.6)); spinning on rclpy's "
                     "SingleThreadedExecutor instead, which is correct but slower."], \
        'one line, once per process'
