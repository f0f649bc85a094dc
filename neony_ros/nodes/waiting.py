"""Awaiting inside coroutine callbacks: conditions, futures and service calls, with timeouts."""

import weakref

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.task import Future

# Timeouts are wall-clock limits: they must fire even while sim time (use_sim_time) stands still.
STEADY = Clock(clock_type=ClockType.STEADY_TIME)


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
                              callback_group=group, clock=STEADY)
    try:
        return bool(await waker)
    finally:
        destroy_timer(node, timer)


def destroy_timer(node: Node, timer) -> None:
    """Destroy a timer and take it out of its callback group.

    rclpy 7.1 keeps a weak reference to every entity ever added to a callback group and never
    drops it (ros2/rclpy#1356): a timer per wait cost about 190 bytes for good, which was most
    of the experimenter's memory growth in ``make soak`` (0.8 MiB per 1,000 trials).
    """
    group = timer.callback_group
    node.destroy_timer(timer)
    group.entities.discard(weakref.ref(timer))


async def sleep(node: Node, duration_s: float, group) -> None:
    """Yield to the executor for ``duration_s`` of wall time (for polling what has no event)."""
    await wait_for(node, Future(), duration_s, group)


async def call_service(node: Node, client, request, timeout_s: float, group):
    """Call ``client`` and await its response; raise TimeoutError with a sentence on failure.

    A request sent before the server is discovered would be lost, so readiness is awaited
    first (polled every 5 ms within the same deadline).
    """
    start = STEADY.now().nanoseconds
    while not client.service_is_ready():
        left = timeout_s - (STEADY.now().nanoseconds - start) * 1e-9
        if left <= 0.0:
            raise TimeoutError(f'service {client.srv_name} is not available '
                               f'(waited {timeout_s:g} s).')
        await sleep(node, min(0.005, left), group)
    left = timeout_s - (STEADY.now().nanoseconds - start) * 1e-9
    future = client.call_async(request)
    if not await wait_for(node, future, max(left, 1e-3), group):
        client.remove_pending_request(future)
        raise TimeoutError(f'service {client.srv_name} did not answer within {timeout_s:g} s.')
    return future.result()

