"""Several of the package's nodes in one process, on one executor: ROS 2's composition.

``neony_container sim_node walking_node ... [--ros-args ...]`` builds the named nodes in one
rclpy context (one DDS participant) and spins them on one
:class:`neony_ros.ros.executor.LeanExecutor`, as ``ros2 run`` would each in a process of its own:
the same node names, parameters (one ``--params-file`` addresses each node by name), topics
and services. Messages between them still go through DDS (Fast DDS delivers within the
participant), but no process boundary: no wake-up of another process, no copy through shared
memory, one interpreter's start-up instead of one per node. ``neony_launch --compose`` runs a
whole run's graph in one such process (:mod:`neony_ros.launch.run`).

On Ctrl-C or SIGTERM every node is finished in start order (the recorder's bag), then
destroyed (:func:`neony_ros.ros.process.run_nodes`). Behind the launcher's start gate, a go
line names the executables to build: a run releases its trial nodes first and the
experimenter once the recorder listens, as it releases node processes.
"""

import importlib
import inspect
import sys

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


def main(argv=None):
    """Console script ``neony_container``: host the named nodes until Ctrl-C."""
    from neony_ros.ros.process import end_process, run_nodes

    argv = sys.argv[1:] if argv is None else list(argv)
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
