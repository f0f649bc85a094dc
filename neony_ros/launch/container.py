"""Several of the package's nodes in one process, on one executor: ROS 2's composition.

``neony_container sim_node walking_node ... [--ros-args ...]`` builds the named nodes in one
rclpy context (one DDS participant) and spins them on one
:class:`neony_ros.ros.executor.LeanExecutor`, as ``ros2 run`` would each in a process of its own:
the same node names, parameters (one ``--params-file`` addresses each node by name), topics
and services. Messages between them still go through DDS (Fast DDS delivers within the
participant), but no process boundary: no wake-up of another process, no copy through shared
memory, one interpreter's start-up instead of one per node. ``neony_launch --compose`` runs a
whole run's graph in one such process (:mod:`neony_ros.launch.run`).

``neony_container [EXE ...] --help`` (or ``-h``, before any ``--ros-args``) prints the usage,
what it can host and the parameters of the nodes named (none named: of every one it can host),
and starts nothing.

On Ctrl-C or SIGTERM every node is finished in start order (the recorder's bag), then
destroyed (:func:`neony_ros.ros.process.run_nodes`). Behind the launcher's start gate, a go
line names the executables to build: a run releases its trial nodes first and the
experimenter once the recorder listens, as it releases node processes.
"""

import importlib
import inspect
import sys

from neony_ros.config.docs import container_help, HELP_FLAGS, wants_help
from neony_ros.config.registry import BY_EXECUTABLE, HOSTABLE


def node_class(exe: str):
    """Return the rclpy Node class that executable ``exe`` runs (its module's only one)."""
    from rclpy.node import Node

    module = importlib.import_module(BY_EXECUTABLE[exe].module)
    found = [c for _, c in inspect.getmembers(module, inspect.isclass)
             if issubclass(c, Node) and c.__module__ == module.__name__]
    if len(found) != 1:
        raise LookupError(f'{module.__name__} defines {len(found)} Node classes; a hosted '
                          'node module defines exactly one.')
    return found[0]


def parse(argv) -> tuple:
    """Split ``argv`` into the executables to host and the rest (``--ros-args ...``).

    Raises ValueError with one sentence for none, an unknown or a repeated executable.
    """
    argv = list(argv)
    cut = argv.index('--ros-args') if '--ros-args' in argv else len(argv)
    exes, rest = argv[:cut], argv[cut:]
    if not exes:
        raise ValueError(f'name the nodes to host, e.g. neony_container sim_node affect_node; '
                         f'allowed: {", ".join(HOSTABLE)}.')
    unknown = [e for e in exes if e not in HOSTABLE]
    if unknown:
        raise ValueError(f'{", ".join(unknown)} cannot be hosted; allowed: '
                         f'{", ".join(HOSTABLE)}.')
    repeated = sorted({e for e in exes if exes.count(e) > 1})
    if repeated:
        raise ValueError(f'{", ".join(repeated)} named twice: a container hosts each node once.')
    return exes, rest


def _help(argv) -> int:
    """Print the help for the executables named in ``argv`` (help flags left out); exit code.

    An executable it cannot host is the usual sentence and 2; none named: every one it can.
    """
    cut = argv.index('--ros-args') if '--ros-args' in argv else len(argv)
    exes = [a for a in argv[:cut] if a not in HELP_FLAGS]
    if exes:
        try:
            exes, _ = parse(exes)
        except ValueError as exc:
            print(f'neony_container: {exc}', file=sys.stderr)
            return 2
    print(container_help(__doc__.splitlines()[0], exes), end='', flush=True)
    return 0


def main(argv=None):
    """Console script ``neony_container``: host the named nodes until Ctrl-C.

    ``--help``/``-h`` before any ``--ros-args``: print the help (:func:`_help`) and exit,
    before rclpy is imported.
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    if wants_help(argv):
        sys.stdout.flush()
        raise SystemExit(_help(argv))
    from neony_ros.ros.process import end_process, run_nodes

    try:
        exes, rest = parse(argv)
    except ValueError as exc:
        print(f'neony_container: {exc}', file=sys.stderr)
        end_process(2)
        return
    makers = {exe: node_class(exe) for exe in exes}
    end_process(run_nodes(makers, [sys.argv[0]] + rest, name='container'))


if __name__ == '__main__':
    main()
