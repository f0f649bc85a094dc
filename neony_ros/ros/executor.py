"""A SingleThreadedExecutor whose turn costs what is ready, not what exists.

rclpy 7.1's executor rebuilds everything for every wait: it filters each entity of each node
through its callback group (a MutuallyExclusiveCallbackGroup asserts membership by building a
weak reference per entity), enters every handle's context manager, creates a new rcl wait
set, adds every entity, and after the wait reads every entity's handle pointer to find the
ready ones. With about 200 entities (the six nodes of one process) that is 0.4 ms of CPU per
turn, and a trial is a chain of 20-35 turns: more than the trial's physics.

:class:`LeanExecutor` keeps the same semantics (the same order of callbacks, the same tasks
and coroutine handling, callback groups honoured) and caches what does not change between
turns: the entities of every node with their handle pointers (rebuilt when any node gains or
loses an entity), and the wait set (rebuilt when the number of entities changes). A turn then
adds the entities to the kept wait set, waits, and looks up the ready pointers.

A turn adds each node's entities to the wait set by callback group (one check per group, not
per entity) and, after the wait, looks up only the handles that are ready and sorts them into
rclpy's order, instead of testing every entity. A turn of the five-node graph (a guard
condition and its callback) costs about 43 us of CPU, 103 us without these two, about 400 us
with rclpy's executor.

Three more differences in how the work runs, not in what runs:

- A plain (not ``async``) callback runs at once, without rclpy's Task and coroutines around
  it (a Task, a handler coroutine, an ``_execute`` coroutine and ``await_or_execute`` per
  callback), and without triggering the executor's guard condition twice per callback, which
  wakes the next wait at once only to rebuild the wait set: with one thread, the next turn
  rebuilds it anyway. Callback groups are honoured (``beginning_execution`` /
  ``ending_execution``) and an exception reaches ``spin_once``'s caller as with rclpy.
  ``async`` callbacks and waitables run as rclpy runs them.
- rclpy resumes every task in progress at every turn, to find out whether the future it
  awaits is done. Here a task whose coroutine is suspended in ``await`` on an rclpy Future
  that is still pending is not resumed (resuming it would only suspend it again); when the
  future is done, the next turn resumes it, and the wait before that turn does not block.
- QoS event handlers (one per subscription: incompatible QoS, lost messages, ...) are in the
  wait set at most every :data:`EVENT_PERIOD_S` (0.1 s); a wait without them ends when they
  are due, so an event is handled within that time (rclpy: at the next wake-up).

What it gives up: rclpy holds each handle's "in use" guard during the wait so that another
thread cannot destroy the entity under it. This executor is for one thread, whose callbacks
create and destroy entities only between waits (every node of this package); an entity
destroyed from another thread while it waits is not supported.

It uses about 30 private names of rclpy 7.1 (Jazzy) and reads coroutine frames, so it is used
only on the rclpy versions the suite has run it on (:data:`TESTED_ON`); on any other, or when
the version cannot be read, :func:`executor_class` says so in one line and returns rclpy's
executor.
"""

from importlib import metadata
import inspect
import os
from pathlib import Path
import re
import sys
import time
from typing import Callable, List, Optional, Union

from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.event_handler import EventHandler
from rclpy.exceptions import InvalidHandle
from rclpy.executors import (
    ConditionReachedException,
    ExternalShutdownException,
    ShutdownException,
    SingleThreadedExecutor,
    TimeoutException,
    TimeoutObject,
)
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.subscription import Subscription
from rclpy.task import Future
from rclpy.timer import Timer
from rclpy.utilities import timeout_sec_to_nsec
from rclpy.waitable import NumberOfEntities


def _group_free(group) -> Optional[bool]:
    """Whether a group's entities may run now; None: ask the group entity by entity."""
    kind = type(group)
    if kind is ReentrantCallbackGroup:
        return True
    if kind is MutuallyExclusiveCallbackGroup:
        return group._active_entity is None
    return None


def _can_execute(entity) -> bool:
    """``Executor.can_execute`` without the membership assertion of rclpy's groups."""
    if entity._executor_event:
        return False
    free = _group_free(entity.callback_group)
    return entity.callback_group.can_execute(entity) if free is None else free


#: The code of the generator a coroutine suspended in ``await future`` waits in.
_FUTURE_AWAIT = Future.__await__.__code__


def _awaited_future(task) -> Optional[Future]:
    """Return the rclpy Future a started task's coroutine is suspended on (None: unknown)."""
    step = task._handler
    if not inspect.iscoroutine(step):
        return None
    while True:
        inner = getattr(step, 'cr_await', None)
        if inner is None:
            inner = getattr(step, 'gi_yieldfrom', None)
        if inner is None:
            break
        step = inner
    if getattr(step, 'gi_code', None) is not _FUTURE_AWAIT or step.gi_frame is None:
        return None
    return step.gi_frame.f_locals.get('self')


def _waiting_on_pending(task) -> bool:
    """Whether resuming ``task`` could only suspend it again (its future is still pending)."""
    future = _awaited_future(task)
    return future is not None and future._pending()


def _run_subscription(_executor, sub) -> None:
    try:
        with sub.handle:
            info = sub.handle.take_message(sub.msg_type, sub.raw)
    except InvalidHandle:  # destroyed by an earlier callback of this turn
        return
    if info is None:
        return
    if sub._callback_type is Subscription.CallbackType.MessageOnly:
        sub.callback(info[0])
    else:
        sub.callback(*info)


def _run_timer(_executor, timer) -> None:
    try:
        with timer.handle:
            timer.handle.call_timer()
    except InvalidHandle:
        return
    timer.callback()


def _run_guard(_executor, guard) -> None:
    guard._executor_triggered = False
    guard.callback()


def _run_client(executor, client) -> None:
    try:
        with client.handle:
            header, response = client.handle.take_response(client.srv_type.Response)
    except InvalidHandle:
        return
    if header is None:
        return
    try:
        future = client.get_pending_request(header.request_id.sequence_number)
    except KeyError:  # the request was cancelled
        return
    future._set_executor(executor)
    future.set_result(response)


def _run_service(_executor, service) -> None:
    try:
        with service.handle:
            request, header = service.handle.service_take_request(service.srv_type.Request)
    except InvalidHandle:
        return
    if header is None:
        return
    response = service.callback(request, service.srv_type.Response())
    service.send_response(response, header)


#: How a plain callback of each kind runs (see the module docstring).
_RUN = {'timers': _run_timer, 'subscriptions': _run_subscription, 'guards': _run_guard,
        'clients': _run_client, 'services': _run_service}


class _Call:
    """One ready entity's plain callback, run when called (what ``spin_once`` expects)."""

    __slots__ = ('_executor', '_entity', '_run', '_exception')

    def __init__(self, executor, entity, run):
        self._executor, self._entity, self._run = executor, entity, run
        self._exception = None

    def __call__(self) -> None:
        entity = self._entity
        group = entity.callback_group
        if not group.beginning_execution(entity):
            return  # its group is busy: it stays ready for a later turn
        try:
            with self._executor._work_tracker:
                self._run(self._executor, entity)
        except Exception as exc:  # noqa: B902 - spin_once raises it, as rclpy's Task does
            self._exception = exc
        finally:
            group.ending_execution(entity)

    def exception(self):
        return self._exception

    def result(self) -> None:
        if self._exception is not None:
            raise self._exception


def _plain(kind: str, entity) -> bool:
    """Whether the entity's callback runs as a plain call (clients have no user callback)."""
    return kind == 'clients' or (entity.callback is not None
                                 and not inspect.iscoroutinefunction(entity.callback))


#: The kinds of entity in rclpy's order of dispatch, the wait set's method that adds one and
#: the name of its ready entities.
_KINDS = ('timers', 'subscriptions', 'guards', 'clients', 'services')
_ADD = {'timers': 'add_timer', 'subscriptions': 'add_subscription',
        'guards': 'add_guard_condition', 'clients': 'add_client', 'services': 'add_service'}
_READY = {'timers': 'timer', 'subscriptions': 'subscription', 'guards': 'guard_condition',
          'clients': 'client', 'services': 'service'}
_TAKE = {'timers': '_take_timer', 'subscriptions': '_take_subscription',
         'guards': '_take_guard_condition', 'clients': '_take_client',
         'services': '_take_service'}

#: QoS events (incompatible QoS, lost messages, ...) are waited on at most this often (s): each
#: subscription has an event handler, a third of every wait set, and they are rarely ready. A
#: wait without them is cut short when they are due, so an event is seen within this time.
EVENT_PERIOD_S = 0.1


class _NodePlan:
    """One node's entities: by callback group for the wait set, by handle for dispatch."""

    __slots__ = ('node', 'key', 'groups', 'entries', 'guards', 'waitables', 'events', 'room')

    def __init__(self, node):
        self.node = node
        self.key = _copy_key(_entities_key(node))  # copies: the node's lists change
        #: (kind, handle pointer) -> ((kind's place, entity's place), entity, plain call)
        self.entries = {}
        groups = {}  # callback group -> [(kind, handle, entity)], in rclpy's order
        for k, kind in enumerate(_KINDS):
            for i, entity in enumerate(getattr(node, kind)):
                handle = entity.handle
                self.entries[(kind, handle.pointer)] = ((k, i), entity, _plain(kind, entity))
                groups.setdefault(entity.callback_group, []).append((kind, handle, entity))
        self.groups = list(groups.items())
        #: (place, guard, plain call): guards are dispatched by their flag, not by pointer
        self.guards = [(i, g, _plain('guards', g)) for i, g in enumerate(node.guards)]
        waitables = list(node.waitables)
        self.events = [w for w in waitables if isinstance(w, EventHandler)]
        self.waitables = [w for w in waitables if not isinstance(w, EventHandler)]
        room = NumberOfEntities(len(node._subscriptions), len(node._guards), len(node._timers),
                                len(node._clients), len(node._services))
        for waitable in waitables:
            room += waitable.get_num_entities()
        self.room = (room.num_subscriptions, room.num_guard_conditions, room.num_timers,
                     room.num_clients, room.num_services, room.num_events)

    def current(self) -> bool:
        """Whether the node still has exactly these entities."""
        return _entities_key(self.node) == self.key


def _entities_key(node) -> tuple:
    """Return the node's entity lists (rclpy's own; compared element by element, in C)."""
    return (node._timers, node._subscriptions, node._guards, node._clients, node._services,
            node._Node__waitables)  # rclpy keeps it private (name-mangled) behind a generator


def _copy_key(key: tuple) -> tuple:
    return tuple(list(part) for part in key)


#: Spare room of a new wait set, so that entities made and destroyed during a run (a
#: timeout's timer, a service client) do not make a new one each time.
_SPARE = 1.5


class LeanExecutor(SingleThreadedExecutor):
    """A SingleThreadedExecutor that keeps its wait set and entity lists between turns."""

    def __init__(self, *, context=None) -> None:
        super().__init__(context=context)
        self._plans = {}  # node -> _NodePlan
        self._wait_set = None
        self._room = None
        self._events_due = 0.0  # monotonic time the QoS events are next waited on

    def shutdown(self, timeout_sec: Optional[float] = None) -> bool:
        """Shut down as rclpy's executor does, and free the kept wait set first."""
        self._drop_wait_set()
        self._plans.clear()
        return super().shutdown(timeout_sec)

    def _drop_wait_set(self) -> None:
        if self._wait_set is not None:
            self._wait_set.destroy_when_not_in_use()
        self._wait_set = self._room = None

    def _plan(self, nodes) -> List[_NodePlan]:
        """Return the nodes' entities (a node's rebuilt when it changed); keep a wait set."""
        plans = []
        changed = False
        for node in nodes:
            plan = self._plans.get(node)
            if plan is None or not plan.current():
                plan = self._plans[node] = _NodePlan(node)
                changed = True
            plans.append(plan)
        if changed:
            for node in [n for n in self._plans if n not in nodes]:
                del self._plans[node]
            # The executor's two guard conditions and a timeout's timer besides.
            need = [sum(col) for col in zip((0, 2, 1, 0, 0, 0), *(p.room for p in plans))]
            if self._room is None or any(n > r for n, r in zip(need, self._room)):
                self._drop_wait_set()
                self._room = tuple(int(n * _SPARE) + 4 for n in need)
                self._wait_set = _rclpy.WaitSet(*self._room, self._context.handle)
        return plans

    def _task_unblocked(self) -> bool:
        """Whether a task in progress awaits a future that is no longer pending."""
        with self._tasks_lock:
            tasks = [t for t, _, _ in self._tasks]
        for task in tasks:
            if not task.executing() and not task.done():
                future = _awaited_future(task)
                if future is not None and not future._pending():
                    return True
        return False

    def _wait_for_ready_callbacks(
        self,
        timeout_sec: Optional[Union[float, TimeoutObject]] = None,
        nodes: Optional[list] = None,
        condition: Callable[[], bool] = lambda: False,
    ):
        """Yield ready callbacks as rclpy's executor does (see the module docstring)."""
        timeout_timer = None
        timeout_nsec = timeout_sec_to_nsec(
            timeout_sec.timeout if isinstance(timeout_sec, TimeoutObject) else timeout_sec)
        if timeout_nsec > 0:
            timeout_timer = Timer(None, None, timeout_nsec, self._clock, context=self._context)
        try:
            yield from self._turns(timeout_nsec, timeout_timer, nodes, condition)
        finally:
            if timeout_timer is not None:
                timeout_timer.destroy()

    def _turns(self, timeout_nsec, timeout_timer, nodes, condition):
        yielded_work = False
        while not yielded_work and not self._is_shutdown and not condition():
            nodes_to_use = self.get_nodes() if nodes is None else nodes
            # Tasks in progress (coroutines awaiting a future) before waiting for new work.
            for item in self._ready_tasks(nodes_to_use):
                yielded_work = True
                yield item
            plans = self._plan(nodes_to_use)
            wait_set, waitables = self._wait(plans, timeout_nsec, timeout_timer)
            ready = {kind: wait_set.get_ready_entities(name) for kind, name in _READY.items()}
            for pointer in ready['guards']:  # guard conditions are taken by the wait
                for plan in plans:
                    entry = plan.entries.get(('guards', pointer))
                    if entry is not None:
                        entry[1]._executor_triggered = True

            # Waitables first (all nodes), then each node's timers, subscriptions, guard
            # conditions, clients and services: rclpy's order.
            # before any callback runs
            ready_waitables = [wt for wt in waitables if wt.is_ready(wait_set)]
            for plan in plans:
                for wt in plan.waitables + plan.events:
                    if wt in ready_waitables and wt.callback_group.can_execute(wt):
                        yielded_work = True
                        yield self._make_handler(wt, plan.node, self._take_waitable), wt, \
                            plan.node
            for _, kind, entity, plain, plan in _hits(plans, ready):
                # is_timer_ready: rcl reports a cancelled timer as ready
                if kind == 'timers' and not entity.handle.is_timer_ready():
                    continue
                if entity.callback_group.can_execute(entity):
                    yielded_work = True
                    yield (_Call(self, entity, _RUN[kind]) if plain else self._make_handler(
                        entity, plan.node, getattr(self, _TAKE[kind]))), entity, plan.node

            if timeout_nsec == 0 or (
                    timeout_timer is not None and
                    timeout_timer.handle.pointer in ready['timers']):
                raise TimeoutException()
        if self._is_shutdown:
            raise ShutdownException()
        if condition():
            raise ConditionReachedException()

    def _ready_tasks(self, nodes_to_use):
        """Yield the tasks that may run now (as rclpy does, newest first), then prune done ones."""
        with self._tasks_lock:
            tasks = list(self._tasks)
        if not tasks:
            return
        for task, entity, node in reversed(tasks):
            if (not task.executing() and not task.done() and
                    (node is None or node in nodes_to_use) and
                    not _waiting_on_pending(task)):
                yield task, entity, node
        with self._tasks_lock:
            self._tasks = [t for t in self._tasks if not t[0].done() and not t[0].cancelled()]

    def _wait(self, plans, timeout_nsec, timeout_timer):
        """Fill the kept wait set from the plans and wait; return it and this turn's waitables."""
        wait_set = self._wait_set  # entries not added this turn stay empty
        wait_set.clear_entities()
        add = {kind: getattr(wait_set, name) for kind, name in _ADD.items()}
        for plan in plans:
            for group, items in plan.groups:
                free = _group_free(group)
                if free is False:
                    continue
                for kind, handle, entity in items:
                    if free is None and not group.can_execute(entity):
                        continue
                    if kind == 'guards' and entity._executor_triggered:
                        entity.trigger()  # triggered but not handled: again
                    add[kind](handle)
        add['guards'](self._guard.handle)
        add['guards'](self._sigint_gc.handle)
        if timeout_timer is not None:
            add['timers'](timeout_timer.handle)
        now = time.monotonic()
        events = now >= self._events_due
        if events:
            self._events_due = now + EVENT_PERIOD_S
        waitables = [w for plan in plans
                     for w in (plan.waitables + plan.events if events else plan.waitables)
                     if _can_execute(w)]
        for waitable in waitables:
            waitable.add_to_wait_set(wait_set)

        if not self._context.ok():  # the kept wait set belongs to a context now gone
            raise ExternalShutdownException()
        # A task whose future completed during this turn's tasks (one task ending what
        # another awaits) runs in the next turn: this wait only polls. Without the QoS
        # events, the wait ends when they are due.
        wait_ns = 0 if self._task_unblocked() else timeout_nsec
        if not events:
            due_ns = max(0, int((self._events_due - now) * 1e9))
            if wait_ns < 0 or wait_ns > due_ns:
                wait_ns = due_ns
        wait_set.wait(wait_ns)
        if self._is_shutdown:
            raise ShutdownException()
        if not self._context.ok():
            raise ExternalShutdownException()
        return wait_set, waitables


def _hits(plans, ready) -> list:
    """Return the ready timers, subscriptions, clients, services and guards, in rclpy's order."""
    hits = []
    for place, plan in enumerate(plans):
        entries = plan.entries
        for kind in ('timers', 'subscriptions', 'clients', 'services'):
            for pointer in ready[kind]:
                entry = entries.get((kind, pointer))
                if entry is not None:
                    hits.append(((place,) + entry[0], kind, entry[1], entry[2], plan))
        for i, guard, plain in plan.guards:
            if guard._executor_triggered:
                hits.append(((place, _KINDS.index('guards'), i), 'guards', guard, plain, plan))
    hits.sort(key=lambda hit: hit[0])
    return hits


#: The exact rclpy versions the suite has run LeanExecutor on (it reads rclpy internals that a
#: patch release may change): the PyPI wheel ros-jazzy-rclpy 7.1.6, whose rclpy distribution
#: says 7.1.5, and the 7.1.6 of a ROS install's package.xml. Add a version only after
#: ``make test`` passed on it.
TESTED_ON = ('7.1.5', '7.1.6')
_WARNED = []  # the fallback's line is printed once per process


def rclpy_version() -> Optional[str]:
    """Return the version of the rclpy in use (its dist metadata, or a colcon/apt install's)."""
    try:
        return metadata.version('rclpy')
    except metadata.PackageNotFoundError:
        pass
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        manifest = Path(prefix) / 'share' / 'rclpy' / 'package.xml' if prefix else None
        if manifest is not None and manifest.is_file():
            found = re.search(r'<version>\s*([^<\s]+)\s*</version>', manifest.read_text())
            if found:
                return found.group(1)
    return None


def lean_unsupported(version: Optional[str]) -> Optional[str]:
    """Return why LeanExecutor must not run on rclpy ``version``, or None when it may."""
    if version is None:
        return 'the version of rclpy cannot be read'
    if version not in TESTED_ON:
        return (f'rclpy {version} is not a version the suite has run it on '
                f'({", ".join(TESTED_ON)})')
    return None


def executor_class(version: Optional[str] = None, stream=None):
    """Return LeanExecutor on an rclpy the suite ran it on, else rclpy's executor, with a line.

    ``version``: the rclpy version to judge (default: the one in use, :func:`rclpy_version`).
    """
    why = lean_unsupported(rclpy_version() if version is None else version)
    if why is None:
        return LeanExecutor
    if not _WARNED:
        _WARNED.append(why)
        print(f"neony_ros: warning: LeanExecutor not used ({why}); spinning on rclpy's "
              'SingleThreadedExecutor instead, which is correct but slower.',
              file=stream or sys.stderr, flush=True)
    return SingleThreadedExecutor
