"""The one table of the package's nodes: what each is, where it lives, what it declares.

Every list of nodes is read from :data:`NODES`: the console scripts (``setup.py``, which reads
this file without importing the package), the launcher's graph and start order, what a
container may host, which nodes a decision trial needs, the parameter tables of
``docs/nodes.md``, ``--set``/``--sweep`` checks and the report's parameter look-ups.

Node ``n`` is the executable ``n_node`` (``ros2 run neony_ros n_node``), the module
``neony_ros.nodes.n`` (its ``main`` and its one Node class), and its parameters are the fields
of one config dataclass (``module:Class``), plus the few a node declares itself and ROS's own
``use_sim_time``. The table is plain data at import time: the config classes are imported only
when :func:`config_class` or :func:`node_parameters` asks for them.
"""

from dataclasses import dataclass
import functools
import importlib
from typing import Dict, Optional, Tuple


@dataclass(frozen=True)
class NodeEntry:
    """One node of the package."""

    name: str                 # the ROS node name; the executable is ``<name>_node``
    what: str                 # one line: what the node is
    config: str               # 'module:Class' of the config dataclass its parameters are
    seeded: bool = False      # takes the run's seed
    in_graph: bool = True     # started by every run of the launcher
    hostable: bool = True     # may run inside neony_container
    trial_need: bool = False  # a decision trial needs it (the quick look starts these first)
    # Parameters the node declares itself, beside its config: name -> (default, description,
    # words of what is allowed). Read-only file paths today.
    own: Tuple[Tuple[str, object, str, str], ...] = ()

    @property
    def executable(self) -> str:
        """The console script, ``<name>_node``."""
        return f'{self.name}_node'

    @property
    def module(self) -> str:
        """The module of the node's ``main`` and Node class."""
        return f'neony_ros.nodes.{self.name}'


#: Every node, in the launcher's start order (the graph's, then the viewer and the player).
NODES = (
    NodeEntry('sim', 'MuJoCo physics, sim time, the object',
              'neony_ros.physics.config:SimConfig', seeded=True, trial_need=True,
              own=(('model', '', 'MJCF model file; empty = the package default '
                    'models/neony.xml.', 'a file path or empty'),)),
    NodeEntry('reaching', 'the predefined arm reach', 'neony_ros.model.reaching:ReachingConfig',
              trial_need=True),
    NodeEntry('walking', 'the walking Q-module', 'neony_ros.model.walking:WalkingConfig',
              seeded=True, trial_need=True,
              own=(('q_table_file', '', 'JSON file of the Q-table: loaded at start-up when it '
                    'exists, saved after every episode; empty = no file.',
                    'a file path or empty'),)),
    NodeEntry('affect', 'frustration, elation, sense of control',
              'neony_ros.model.affect:AffectConfig', trial_need=True),
    NodeEntry('decision', 'the decision Q-module', 'neony_ros.model.decision:DecisionConfig',
              seeded=True, trial_need=True),
    NodeEntry('experimenter', "the paper's protocols",
              'neony_ros.model.protocol:ExperimenterConfig', seeded=True),
    NodeEntry('recorder', 'the MCAP bag of the run', 'neony_ros.bag.config:RecorderConfig'),
    NodeEntry('viewer', 'the Foxglove WebSocket live view (on request: neony_launch --view)',
              'neony_ros.bag.config:ViewerConfig', in_graph=False),
    NodeEntry('player', 'replays a bag (neony_bag play)', 'neony_ros.bag.config:PlayerConfig',
              in_graph=False, hostable=False),
)

#: Node name -> entry.
BY_NAME: Dict[str, NodeEntry] = {n.name: n for n in NODES}
#: Executable -> entry.
BY_EXECUTABLE: Dict[str, NodeEntry] = {n.executable: n for n in NODES}
#: The entries of a run's graph, in start order.
GRAPH = tuple(n for n in NODES if n.in_graph)
#: The node names of a run's graph, in start order.
GRAPH_NAMES = tuple(n.name for n in NODES if n.in_graph)
#: The executables of a run's graph, in start order.
GRAPH_EXECUTABLES = tuple(n.executable for n in NODES if n.in_graph)
#: What a container may host (the player replays a bag on its own: ``neony_bag play``).
HOSTABLE = tuple(n.executable for n in NODES if n.hostable)
#: The executables a decision trial needs, in start order.
TRIAL_NEEDS = tuple(n.executable for n in NODES if n.trial_need)
#: The live view.
VIEWER = BY_NAME['viewer']


def entry(name: str) -> NodeEntry:
    """Return the entry of node ``name`` or executable ``<name>_node``; KeyError if neither."""
    found = BY_NAME.get(name) or BY_EXECUTABLE.get(name)
    if found is None:
        raise KeyError(f"'{name}' is not a node of the package; nodes: "
                       f"{', '.join(BY_NAME)}.")
    return found


def node_of(executable: str, default: Optional[str] = None) -> Optional[str]:
    """Return the node name an executable runs (``default`` for one not in the table)."""
    found = BY_EXECUTABLE.get(executable)
    return found.name if found is not None else default


def config_class(name: str):
    """Return the config dataclass of node ``name`` (imported on first use)."""
    module, _, cls = entry(name).config.partition(':')
    return getattr(importlib.import_module(module), cls)


def own_specs(name: str) -> dict:
    """Return ``{param: (default, Spec)}`` of the parameters node ``name`` declares itself."""
    from neony_ros.params import Spec

    return {param: (default, Spec(description, words=words, read_only=True))
            for param, default, description, words in entry(name).own}


def node_parameters(graph_only: bool = True) -> Dict[str, dict]:
    """Return ``{node: {param: (default, Spec)}}``: the config's, the node's own, use_sim_time.

    ``graph_only``: the nodes a run of the launcher configures (the graph and the viewer), the
    ones ``--set`` and ``--sweep`` may address; otherwise every node (the player too).
    """
    return {node: dict(table) for node, table in _parameters(graph_only).items()}


@functools.lru_cache(maxsize=2)
def _parameters(graph_only: bool) -> Dict[str, dict]:
    from neony_ros.params import Spec, specs

    sim_time = Spec('follow /clock (ROS)')
    return {n.name: {**specs(config_class(n.name)), **own_specs(n.name),
                     'use_sim_time': (False, sim_time)}
            for n in NODES if n.hostable or not graph_only}


def parameter_default(node: str, name: str):
    """Return the code default of node ``node``'s parameter ``name``; KeyError if it has none."""
    return _parameters(False)[entry(node).name][name][0]
