"""A SingleThreadedExecutor whose turn costs what is ready, not what exists.

rclpy 7.1's executor rebuilds everything for every wait: it filters each entity of each node
through its callback group (a MutuallyExclusiveCallbackGroup asserts membership by building a
weak reference per entity), enters every handle's context manager, creates a new rcl wait
set, adds every entity, and after the wait reads every entity's handle pointer to find the
ready ones. With about 200 entities (the six nodes of one process) that was 0.4 ms of CPU per
turn, and a trial is a chain of 20-35 turns: more than the trial's physics.

:class:`LeanExecutor` keeps the same semantics (the same order of callbacks, the same tasks
and coroutine handling, callback groups honoured) and caches what does not change between
turns: the entities of every node with their handle pointers (rebuilt when any node gains or
loses an entity), and the wait set (rebuilt when the number of entities changes). A turn then
adds the entities to the kept wait set, waits, and looks up the ready pointers.

What it gives up: rclpy holds each handle's "in use" guard during the wait so that another
thread cannot destroy the entity under it. This executor is for one thread, whose callbacks
create and destroy entities only between waits (every node of this package); an entity
destroyed from another thread while it waits is not supported.
"""

from typing import Callable, List, Optional, Union

from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.executors import (
    ConditionReachedException,
    ExternalShutdownException,
    ShutdownException,
    SingleThreadedExecutor,
    TimeoutException,
    TimeoutObject,
)
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.timer import Timer
from rclpy.utilities import timeout_sec_to_nsec
from rclpy.waitable import NumberOfEntities


def _can_execute(entity) -> bool:
    """``Executor.can_execute`` without the membership assertion of rclpy's groups."""
    if entity._executor_event:
        return False
    group = entity.callback_group
    kind = type(group)
    if kind is ReentrantCallbackGroup:
        return True
    if kind is MutuallyExclusiveCallbackGroup:
        return group._active_entity is None
    return group.can_execute(entity)


class _NodePlan:
    """One node's entities, each with its handle pointer, in rclpy's order of dispatch."""

    __slots__ = ('node', 'key', 'timers', 'subscriptions', 'guards', 'clients', 'services',
                 'waitables', 'room')

    def __init__(self, node):
        self.node = node
        self.key = _copy_key(_entities_key(node))  # copies: the node's lists change
        self.timers = [(t, t.handle.pointer) for t in node.timers]
        self.subscriptions = [(s, s.handle.pointer) for s in node.subscriptions]
        self.guards = [(g, g.handle.pointer) for g in node.guards]
        self.clients = [(c, c.handle.pointer) for c in node.clients]
        self.services = [(s, s.handle.pointer) for s in node.services]
        self.waitables = list(node.waitables)
        room = NumberOfEntities(len(self.subscriptions), len(self.guards), len(self.timers),
                                len(self.clients), len(self.services))
        for waitable in self.waitables:
            room += waitable.get_num_entities()
        self.room = (room.num_subscriptions, room.num_guard_conditions, room.num_timers,
                     room.num_clients, room.num_services, room.num_events)

    def current(self) -> bool:
        """Whether the node still has exactly these entities."""
        return _entities_key(self.node) == self.key


def _entities_key(node) -> tuple:
    """Return the node's entity lists (rclpy's own; compared element by element, in C)."""
    return (node._timers, node._subscriptions, node._guards, node._clients, node._services,
            list(node.waitables))


def _copy_key(key: tuple) -> tuple:
    return tuple(list(part) for part in key)


#: The kinds of entity a plan holds, with the wait set's method that adds one (rclpy's order).
_ADD_ORDER = (('subscriptions', 'add_subscription'), ('clients', 'add_client'),
              ('services', 'add_service'), ('timers', 'add_timer'),
              ('guards', 'add_guard_condition'))


#: Spare room of a new wait set, so that entities made and destroyed during a run (a
#: timeout's timer, a service client) do not make a new one each time.
_SPARE = 1.5


class LeanExecutor(SingleThreadedExecutor):
    """A SingleThreadedExecutor that keeps its wait set and entity lists between turns."""

    def __init__(self, *, context=None) -> None:
        super().__init__(context=context)
        self._plans = {}  # node -> (key, _NodePlan)
        self._wait_set = None
        self._room = None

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
            with self._tasks_lock:
                tasks = list(self._tasks)
            if tasks:
                for task, entity, node in reversed(tasks):
                    if (not task.executing() and not task.done() and
                            (node is None or node in nodes_to_use)):
                        yielded_work = True
                        yield task, entity, node
                with self._tasks_lock:
                    self._tasks = [t for t in self._tasks
                                   if not t[0].done() and not t[0].cancelled()]

            plans = self._plan(nodes_to_use)
            waiting = {kind: [e for plan in plans for e, _ in getattr(plan, kind)
                              if _can_execute(e)] for kind, _ in _ADD_ORDER}
            for gc in waiting['guards']:
                if gc._executor_triggered:  # triggered but not handled: again
                    gc.trigger()
            waitables = [w for plan in plans for w in plan.waitables if _can_execute(w)]
            if timeout_timer is not None:
                waiting['timers'].append(timeout_timer)
            guards = waiting['guards']
            guards += (self._guard, self._sigint_gc)

            wait_set = self._wait_set  # entries not added this turn stay empty
            wait_set.clear_entities()
            for kind, add in _ADD_ORDER:
                add = getattr(wait_set, add)
                for entity in waiting[kind]:
                    add(entity.handle)
            for waitable in waitables:
                waitable.add_to_wait_set(wait_set)

            if not self._context.ok():  # the kept wait set belongs to a context now gone
                raise ExternalShutdownException()
            wait_set.wait(timeout_nsec)
            if self._is_shutdown:
                raise ShutdownException()
            if not self._context.ok():
                raise ExternalShutdownException()

            ready = {kind: set(wait_set.get_ready_entities(name))
                     for kind, name in (('subscriptions', 'subscription'), ('timers', 'timer'),
                                        ('clients', 'client'), ('services', 'service'))}
            guards_ready = set(wait_set.get_ready_entities('guard_condition'))
            for gc in guards:  # guard conditions are taken by the wait
                if gc.handle.pointer in guards_ready:
                    gc._executor_triggered = True

            # Waitables first (all nodes), then each node's timers, subscriptions, guard
            # conditions, clients and services: rclpy's order.
            # before any callback runs
            ready_waitables = {wt for wt in waitables if wt.is_ready(wait_set)}
            for plan in plans:
                for wt in plan.waitables:
                    if wt in ready_waitables and wt.callback_group.can_execute(wt):
                        yielded_work = True
                        yield self._make_handler(wt, plan.node, self._take_waitable), wt, \
                            plan.node
            dispatch = (
                # is_timer_ready: rcl reports a cancelled timer as ready
                ('timers', lambda t, p: p in ready['timers'] and t.handle.is_timer_ready(),
                 self._take_timer),
                ('subscriptions', lambda _e, p: p in ready['subscriptions'],
                 self._take_subscription),
                ('guards', lambda g, _p: g._executor_triggered, self._take_guard_condition),
                ('clients', lambda _e, p: p in ready['clients'], self._take_client),
                ('services', lambda _e, p: p in ready['services'], self._take_service))
            for plan in plans:
                for kind, is_ready, take in dispatch:
                    for entity, pointer in getattr(plan, kind):
                        if is_ready(entity, pointer) and entity.callback_group.can_execute(entity):
                            yielded_work = True
                            yield self._make_handler(entity, plan.node, take), entity, plan.node

            if timeout_nsec == 0 or (
                    timeout_timer is not None and
                    timeout_timer.handle.pointer in ready['timers']):
                raise TimeoutException()
        if self._is_shutdown:
            raise ShutdownException()
        if condition():
            raise ConditionReachedException()
