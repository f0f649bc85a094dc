"""A node's process: init rclpy, build the node, spin, stop cleanly; the exit code.

``--help`` or ``-h`` before any ``--ros-args`` prints the node's help instead
(:func:`run_node`: what it is, its usage and parameters) and starts nothing.
"""

from contextlib import contextmanager
import faulthandler
import os
import signal
import sys
from typing import Callable, Dict, Optional

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import uninstall_signal_handlers

from neony_ros.config.docs import node_help, wants_help
from neony_ros.config.registry import BY_NAME
from neony_ros.params import UsageError
from neony_ros.ros.counting import print_published
from neony_ros.ros.env import apply_ros_defaults
from neony_ros.ros.executor import executor_class
from neony_ros.ros.gate import GATE_STDIN, go_words, LaterReleases, START_GATE_ENV
from neony_ros.ros.parameters import check_params_files, remember_args


@contextmanager
def _signals_held():
    """Hold SIGINT/SIGTERM for a moment; a signal that came meanwhile is delivered after.

    rclpy 7.1 segfaults when Ctrl-C interrupts the construction of an executor (its
    signal-handler guard condition is finalised half-registered): docs/known-issues.md.
    """
    held = {signal.SIGINT, signal.SIGTERM}
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


#: When set, every node process profiles its spinning (cProfile) into ``<dir>/<node>.prof``
#: (``python -m neony_ros.bench.end_to_end --profile`` uses it for the multi-process graph).
PROFILE_DIR_ENV = 'NEONY_PROFILE_DIR'


@contextmanager
def _profiled(name: Callable[[], str]):
    """Profile the body into ``<dir>/<name()>.prof`` when :data:`PROFILE_DIR_ENV` is set."""
    folder = os.environ.get(PROFILE_DIR_ENV)
    if not folder:
        yield
        return
    import cProfile
    profile = cProfile.Profile()
    profile.enable()
    try:
        yield
    finally:
        profile.disable()
        os.makedirs(folder, exist_ok=True)
        profile.dump_stats(os.path.join(folder, f'{name()}.prof'))


#: Chooses the executor of every node process: ``lean`` (default, LeanExecutor, only on the
#: rclpy it was written for: :func:`neony_ros.ros.executor.executor_class`) or ``rclpy`` (rclpy's
#: SingleThreadedExecutor: for comparisons, or to rule the LeanExecutor out).
EXECUTOR_ENV = 'NEONY_EXECUTOR'
EXECUTORS = {'lean': executor_class, 'rclpy': lambda: SingleThreadedExecutor}

#: Longest the DDS teardown of a stopping node may take before the process is cut short.
TEARDOWN_S = 1.5  # a teardown takes ~4 ms; livelocked it never ends. The launcher promises a
#                   Ctrl-C of a whole graph in 5 s, this bound included.


@contextmanager
def _bounded_teardown(limit_s: float = TEARDOWN_S):
    """Exit the process (code 1, with every thread's traceback) if the body takes over ``limit_s``.

    Fast DDS 2.14 can livelock while deleting a participant: ``rmw`` detaches the
    participant's listener with no time limit, and that detach spins on a mutex a discovery
    thread needs to finish the listener callback it is in, so the two wait on each other. It
    happens when other participants leave at the same moment (a whole graph stopped at
    once; docs/known-issues.md), and the node then sits there until killed. The thread
    holding the GIL is stuck in C, so no Python thread can act; faulthandler's watchdog is a
    C thread and can. By then the node's work is done (its counts printed, the recorder's bag
    finished): only the goodbye to the other
    participants is lost, and they drop this one when its lease runs out.
    """
    faulthandler.dump_traceback_later(limit_s, exit=True)
    try:
        yield
    finally:
        faulthandler.cancel_dump_traceback_later()


class _Stop:
    """The process's stop request: the signals received, and how to wake the executor."""

    def __init__(self):
        self.received = []
        self.wake = None  # set once the node's wake-up guard condition exists
        self.gated = False  # waiting for the launcher's go: a signal ends the process at once

    def __bool__(self) -> bool:
        return bool(self.received)

    def on_signal(self, signum, frame) -> None:
        self.received.append(signum)
        if len(self.received) > 1 or self.gated:
            raise KeyboardInterrupt
        if self.wake is not None:
            self.wake()


def _stop_without_raising() -> _Stop:
    """Make Ctrl-C and SIGTERM stop the node's spinning; a second signal raises as usual.

    Python's default SIGINT handler raises KeyboardInterrupt in whatever Python code runs,
    also inside rclpy's conversion of a message it is taking, where pybind11 turns it into
    "RuntimeError: Unable to convert call argument" and the node dies with a traceback
    (docs/known-issues.md). Installed before ``rclpy.init``, this handler is the one
    rclpy's own chains to: the first signal only marks the stop and wakes the executor
    (:func:`run_node` spins until a stop is marked). rclpy alone cannot be relied on to end
    ``spin``: its signal thread first wakes the executor and only then shuts the context down,
    so an executor that checks the context in between waits again, for good (an affect node
    ignored Ctrl-C that way in 2 of about 460 stops of the suite).
    """
    stop = _Stop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, stop.on_signal)
    return stop


def _released(stopping: _Stop) -> Optional[list]:
    """Wait for the launcher's go when started behind a gate (:data:`START_GATE_ENV`).

    Returns the executables the go line names (``go`` alone: every one, ``[]`` here), or
    None when the launcher withdrew (end of input, another line, a signal): the process then
    ends without joining the graph. Not gated: ``[]`` at once.
    """
    gate = os.environ.pop(START_GATE_ENV, None)
    if gate is None:
        return []
    if gate != GATE_STDIN:
        print(f'error: {START_GATE_ENV}={gate!r}; allowed: {GATE_STDIN}.', file=sys.stderr)
        return None
    stopping.gated = True
    try:
        line = sys.stdin.readline()
    except KeyboardInterrupt:
        return None
    finally:
        stopping.gated = False
    released = go_words(line)
    return None if released is None or stopping else released


def _init_failure(exc: Exception) -> str:
    """Return what ``rclpy.init`` refused, as a sentence: rcl's own, or the unknown arguments.

    rclpy's UnknownROSArgsError says only the list (``['--help']``): arguments after
    ``--ros-args`` that are not ROS's, such as a node's ``--help``, which goes before it.
    """
    if type(exc).__name__ != 'UnknownROSArgsError':
        return str(exc)
    return (f"unknown ROS argument(s) {exc} after --ros-args; a node's own arguments (--help) "
            'go before --ros-args.')


def run_node(make_node: Callable[[], Node], args=None) -> int:
    """Init rclpy, build the node, spin until Ctrl-C or shutdown; return a process exit code.

    :func:`run_nodes` with one node (it is released by a plain ``go`` line). A command line
    (``args``, else ``sys.argv``) asking for help (:func:`neony_ros.config.docs.wants_help`)
    prints it and returns 0 at once, before anything starts (no rclpy.init, no file): see
    :func:`print_help`.
    """
    argv = sys.argv if args is None else list(args)
    if wants_help(argv[1:]):
        return print_help(make_node, argv[0] if argv else '')
    return run_nodes({'': make_node}, args)


def print_help(make_node: Callable, prog: str = '') -> int:
    """Print the ``--help`` of the node ``make_node`` builds; return 0 (the exit code).

    The node is the one of the module ``make_node`` is defined in (``neony_ros.nodes.<name>``,
    the registry's node ``<name>``, also when run as ``python -m``):
    :func:`neony_ros.config.docs.node_help`, with the first line of the module's docstring.
    Another module's node gets its docstring's first line and a generic usage.
    """
    module = sys.modules.get(getattr(make_node, '__module__', ''), None)
    summary = ((getattr(module, '__doc__', None) or '').strip().splitlines() or [''])[0]
    summary = summary.replace('``', '')  # reST code marks: plain text on a terminal
    spec = getattr(module, '__spec__', None)  # python -m neony_ros.nodes.<name>: __main__
    dotted = getattr(spec, 'name', None) or getattr(module, '__name__', '')
    name = dotted.rpartition('.')[2]
    if name in BY_NAME and dotted == BY_NAME[name].module:
        print(node_help(name, summary), end='', flush=True)
    else:
        print(f'{summary}\n\nusage: {os.path.basename(prog) or "node"} '
              '[--ros-args -p name:=value ... --params-file FILE]', flush=True)
    return 0


def run_nodes(makers: Dict[str, Callable[[], Node]], args=None, name: str = '') -> int:
    """Init rclpy, build the nodes, spin them on one executor until a stop; the exit code.

    ``makers`` maps each executable to what builds its node, in start order. Behind the
    launcher's gate (:data:`START_GATE_ENV`) a go line naming executables builds those nodes
    and ``go`` alone every one not built yet; the rest wait for later go lines, read while the
    built ones spin (:class:`LaterReleases`: a container is released in steps, as a run's
    processes are). A bad ``--params-file`` or a refused parameter value prints one sentence
    and returns 2. Ctrl-C and SIGTERM stop alike (:func:`_stop_without_raising`; rclpy's own
    handlers shut the context down besides): spinning ends, further signals are ignored, and
    the nodes are finished and destroyed here: every node's ``finish()`` method, if it has
    one (the recorder's bag), runs on either signal (test_recorder checks SIGTERM, the other
    tests Ctrl-C), in start order, then the DDS teardown, bounded by :data:`TEARDOWN_S`
    (:func:`_bounded_teardown`). The executor is a SingleThreadedExecutor
    (:class:`neony_ros.ros.executor.LeanExecutor`, which keeps its wait set between turns): the
    trial and motion services are coroutines awaiting nested calls, which the EventsExecutor
    of rclpy 7.1 does not run, and spun in a node's process the EventsExecutor ignored Ctrl-C
    and kept a core busy after shutdown. A process that ran prints, once spinning ended, how
    many messages its nodes published on each topic (:func:`neony_ros.ros.counting.published_line`:
    every node of the package is a :class:`~neony_ros.ros.counting.CountedNode`), so a bag
    can be checked against its publishers: into its log only, when stdout is not a terminal
    (:func:`neony_ros.ros.counting.print_published`).
    """
    apply_ros_defaults()
    choice = os.environ.get(EXECUTOR_ENV, 'lean')
    if choice not in EXECUTORS:
        print(f'error: {EXECUTOR_ENV}={choice!r} is not an executor; allowed: '
              f'{", ".join(EXECUTORS)}.', file=sys.stderr)
        return 2
    try:
        check_params_files(sys.argv if args is None else args)
    except UsageError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    stopping = _stop_without_raising()
    gated = START_GATE_ENV in os.environ
    first = _released(stopping)
    if first is None:
        return 0
    if '' in makers:  # one node (run_node): any go line releases it
        first = []
    unknown = [exe for exe in first if exe not in makers]
    if unknown:
        print(f'error: the go line names {", ".join(unknown)}, which this process does not '
              f'host; it hosts: {", ".join(makers)}.', file=sys.stderr)
        return 2
    pending = dict(makers)
    due = first or list(pending)
    later = LaterReleases() if gated and len(due) < len(pending) else None
    if later is not None:
        later.start()
    try:
        rclpy.init(args=args)
        remember_args(rclpy.get_default_context(), args)
    except Exception as exc:  # rclpy raises RCLError for unparsable --ros-args/params files
        print(f'error: could not start ROS: {_init_failure(exc)}', file=sys.stderr)
        return 2
    nodes, executor = [], None
    try:
        with _signals_held():
            executor = EXECUTORS[choice]()()
        with _profiled(lambda: name or (nodes[0].get_name() if nodes else 'unbuilt')):
            _spin_releases(executor, pending, due, nodes, stopping, later)
    except UsageError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):  # Ctrl-C at any point: clean stop
        pass
    except Exception:
        # A callback still running when the signal shut the context down (creating a timer,
        # taking a message on a context already gone) fails; that is the stop, not an error.
        if not stopping and rclpy.ok():
            raise
    finally:
        # First stop rclpy's signal thread (uninstalling joins it): a signal wakes that thread
        # and the main thread at once, and the thread may still be triggering the executor's
        # signal guard condition while executor.shutdown() frees it. rclpy 7.1 orders it the
        # other way round (try_shutdown uninstalls last), which can segfault in
        # rcl_trigger_guard_condition (docs/known-issues.md).
        uninstall_signal_handlers()
        for sig in (signal.SIGINT, signal.SIGTERM):  # the stop is bounded: let it finish
            signal.signal(sig, signal.SIG_IGN)
        if nodes:  # final now: nothing publishes once spinning ended
            print_published()
        if executor is not None:
            executor.shutdown()
        for node in nodes:
            if callable(getattr(node, 'finish', None)):
                node.finish()  # a node's own last work (the recorder's bag), before DDS goes
        with _bounded_teardown():
            for node in reversed(nodes):
                node.destroy_node()
            rclpy.try_shutdown()
            # The participant goes now (the others see it leave at once), not in Python's
            # finalisation: end_process may skip that.
            rclpy.get_default_context().destroy()
    return 0


def _spin_releases(executor, pending: dict, due: list, nodes: list, stopping: _Stop,
                   later: Optional[LaterReleases]) -> None:
    """Build the released nodes (into ``nodes``) and spin them; again at each later release."""
    while True:
        for exe in due:
            if exe in pending:
                # it may publish at once (latched values in its constructor)
                nodes.append(pending.pop(exe)())
                if stopping.wake is None:
                    stopping.wake = nodes[0].create_guard_condition(lambda: None).trigger
                    if later is not None:
                        later.wake = stopping.wake
                executor.add_node(nodes[-1])
        while not stopping and rclpy.ok():
            executor.spin_once()
            if later is not None and not later.queue.empty():
                break
        due = later.due() if later is not None and not stopping and rclpy.ok() else None
        if not due:
            return


_IN_COMMAND = []  # set while node mains run inside another command (neony_bag record/play)


@contextmanager
def inside_command():
    """Run node mains inside another command: they end by SystemExit, the command goes on."""
    _IN_COMMAND.append(True)
    try:
        yield
    finally:
        _IN_COMMAND.pop()


def end_process(code: int):
    """End a node executable with ``code`` at once, after :func:`run_node` returned it.

    Its node is destroyed, its DDS participant deleted and its last lines printed by then;
    what is left is Python's finalisation of the interpreter (rclpy, numpy, MuJoCo), 0.1-0.2 s
    of CPU per node process, which a stopping graph of 7 to 16 processes would pay on 2 cores
    within the launcher's 5 s for a Ctrl-C. Inside another command (:func:`inside_command`)
    it raises SystemExit.
    """
    if _IN_COMMAND:
        raise SystemExit(code)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)

