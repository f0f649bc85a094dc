"""Awaiting inside coroutine callbacks: conditions, futures and service calls, with timeouts."""

import heapq
from typing import Callable, Optional
import weakref

from rclpy.callback_groups import ReentrantCallbackGroup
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

    def __init__(self, node: Node):
        self._node = node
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
        if await wait_for(self._node, future, timeout_s):
            return True
        self._items = [(p, f) for p, f in self._items if f is not future]
        return False


class _Deadlines:
    """Every timeout of one node's waits on one steady timer, armed for the earliest.

    A timer per wait (created, then destroyed) changed the node's entities twice per wait:
    rclpy woke the executor each time, the executor rebuilt its plan of the node, and rclpy
    7.1 kept a reference per timer in its callback group for good (ros2/rclpy#1356). The timer
    lives in a reentrant group of its own, so it fires while the awaiting coroutine holds its
    own (maybe mutually exclusive) group. A wait that times out has its future cancelled.
    """

    def __init__(self, node: Node):
        self._heap = []  # (deadline ns, sequence, awaited future)
        self._count = 0
        self._prune_at = 256  # size at which waits already over are dropped (then doubled)
        self._armed_ns = None  # the deadline the timer is set for (None: cancelled)
        self._timer = node.create_timer(3600.0, self._fire, clock=STEADY,
                                        callback_group=ReentrantCallbackGroup())
        self._timer.cancel()

    def add(self, timeout_s: float, future: Future) -> None:
        """Cancel ``future`` ``timeout_s`` from now unless it is no longer pending by then."""
        deadline = STEADY.now().nanoseconds + max(1, round(timeout_s * 1e9))
        self._count += 1
        heap = self._heap
        if len(heap) >= self._prune_at:  # waits that ended early, long before their deadline
            heap[:] = [item for item in heap if item[2]._pending()]
            heapq.heapify(heap)
            self._prune_at = max(256, 2 * len(heap))
        heapq.heappush(heap, (deadline, self._count, future))
        if self._armed_ns is None or deadline < self._armed_ns:
            self._arm(deadline)

    def __len__(self) -> int:
        return len(self._heap)

    def _arm(self, deadline: int) -> None:
        self._armed_ns = deadline
        self._timer.timer_period_ns = max(1, deadline - STEADY.now().nanoseconds)
        self._timer.reset()

    def _fire(self) -> None:
        now = STEADY.now().nanoseconds
        heap = self._heap
        # Expired waits time out; those whose future completed are dropped on the way.
        while heap and (heap[0][0] <= now or not heap[0][2]._pending()):
            _, _, future = heapq.heappop(heap)
            if future._pending():
                future.cancel()
        if heap:
            self._arm(heap[0][0])
        else:
            self._armed_ns = None
            self._timer.cancel()


_deadlines: 'weakref.WeakKeyDictionary[Node, _Deadlines]' = weakref.WeakKeyDictionary()


def deadlines(node: Node) -> _Deadlines:
    """Return the node's deadline timer (made at its first timed wait)."""
    found = _deadlines.get(node)
    if found is None:
        found = _deadlines[node] = _Deadlines(node)
    return found


async def wait_for(node: Node, future: Future, timeout_s: float) -> bool:
    """Await ``future`` for at most ``timeout_s`` of wall time; return whether it completed.

    rclpy futures have no timeout of their own: the node's deadline timer (one per node, see
    :class:`_Deadlines`) cancels the future when the time is up, which ends the await. The
    coroutine awaits the future itself (no second future completed from a done callback: rclpy
    runs such a callback as a task of its own, with a wake-up of the executor).
    """
    if future.done():
        return True
    if future.cancelled():
        return False
    deadlines(node).add(timeout_s, future)
    await future
    return not future.cancelled()


async def sleep(node: Node, duration_s: float) -> None:
    """Yield to the executor for ``duration_s`` of wall time (for polling what has no event)."""
    await wait_for(node, Future(), duration_s)


async def call_service(node: Node, client, request, timeout_s: float,
                       retry_s: Optional[float] = None,
                       on_retry: Optional[Callable[[str], None]] = None):
    """Call ``client`` and await its response; raise TimeoutError with a sentence on failure.

    A request sent before the server is discovered would be lost, so readiness is awaited
    first (polled every 5 ms within the same deadline).

    ``retry_s`` (only for a request that may be served twice, e.g. setting a parameter): a
    request not answered within ``retry_s`` is sent again, the wait doubling each time, until
    ``timeout_s``; ``on_retry`` gets a sentence each time. A server's answer can be lost at
    start-up: the client sees the server ready before the server's writer of answers has
    matched the client's reader (docs/known-issues.md).
    """
    start = STEADY.now().nanoseconds

    def left():
        return timeout_s - (STEADY.now().nanoseconds - start) * 1e-9

    while not client.service_is_ready():
        if left() <= 0.0:
            raise TimeoutError(f'service {client.srv_name} is not available '
                               f'(waited {timeout_s:g} s).')
        await sleep(node, min(0.005, left()))
    wait = retry_s
    while True:
        future = client.call_async(request)
        if await wait_for(node, future, max(min(left(), wait or left()), 1e-3)):
            return future.result()
        client.remove_pending_request(future)
        if wait is None or left() <= 0.0:
            raise TimeoutError(f'service {client.srv_name} did not answer within '
                               f'{timeout_s:g} s.')
        if on_retry is not None:
            on_retry(f'service {client.srv_name} did not answer within {wait:g} s; asking '
                     'again (an answer can be lost while the server matches this client).')
        wait *= 2
