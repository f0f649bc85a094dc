"""What one run is: its RunSpec (plain data), its effective params and the launcher's errors."""

from dataclasses import dataclass, field
import json
from pathlib import Path
from typing import Optional, Sequence

from neony_ros.config.files import given, node_section, read_params_file
from neony_ros.config.registry import GRAPH, GRAPH_NAMES, VIEWER
from neony_ros.ros.env import caller_domain

ENGINES = ('local', 'ray')  # what runs a run set: the process pool here, or Ray tasks
DISCOVERY_S = 1.0       # how long to look for a graph already on the domain (loopback: <= 0.6 s)


class RunFailed(RuntimeError):
    """A run that could not finish: a node died or never came up; the message says which."""


@dataclass(frozen=True)
class Failure:
    """A run of a set that failed: its name and the sentence that says why.

    A run's failure is that run's: the set goes on, and its last line lists them
    (:func:`set_end_line`).
    """

    run: str
    sentence: str

    @property
    def line(self) -> str:
        """The sentence, naming the run first (a start-up failure's own sentence may not)."""
        text = self.sentence.strip() or 'it failed.'
        return text if text.startswith(f'{self.run}: ') else f'{self.run}: {text}'

    @property
    def reason(self) -> str:
        """The sentence's first line without the run's name and the node's last output."""
        first = self.line.splitlines()[0][len(self.run) + 2:]
        cut = first.find('; its last output:')
        return (first[:cut] if cut >= 0 else first).rstrip('.: ')


def set_end_line(failures: Sequence[Failure], total: int, not_started: int = 0) -> str:
    """Return a run set's last line when runs failed: each with its reason, and what to do."""
    listed = '; '.join(f'{f.run} ({f.reason})' for f in failures)
    rest = (f'; {not_started} other run(s) stopped or never started (--fail-fast)'
            if not_started else '')
    return (f'neony_launch: {len(failures)} of {total} run(s) failed: {listed}{rest}; the same '
            'command with --resume runs them again and keeps the finished ones.')


class DomainBusy(RuntimeError):
    """The chosen ROS domain already has nodes of the graph: joining them would mix runs."""

    def __init__(self, message: str, seen: Sequence[str] = ()):
        super().__init__(message)
        self.seen = list(seen)  # the graph's node names visible there


@dataclass(frozen=True)
class RunSpec:
    """Everything one run needs: plain data, so a process pool or Ray can ship it anywhere."""

    protocol: str
    condition: str
    seed: int
    epochs: int
    out: str
    params_file: str
    domain_id: Optional[int] = None      # None: the caller's ROS_DOMAIN_ID
    record: bool = True
    experimenter: dict = field(default_factory=dict)  # further experimenter parameters
    overrides: dict = field(default_factory=dict)     # {node: {param: value}}
    group: Optional[str] = None          # infant protocol: the simulated group
    timeout_s: float = 60.0              # a node coming up; no progress for this long
    force: bool = False                  # replace an existing run folder
    grid: dict = field(default_factory=dict)  # --sweep: {'node.param': value} of this run
    view: bool = False                   # --view: start viewer_node beside the graph
    viewer_port: Optional[int] = None    # the port the launcher chose for it (--jobs > 1)
    compose: bool = False                # --compose: every node in one process

    @property
    def domain(self) -> int:
        """The ROS domain the run uses: ``domain_id``, else the caller's ``ROS_DOMAIN_ID``."""
        return self.domain_id if self.domain_id is not None else caller_domain()

    @property
    def name(self) -> str:
        """The run's folder name: ``<protocol>-<condition>[-<grid point>]-seed<k>``.

        The infant protocol names its group instead of the condition; a sweep's grid point
        reads like ``tau_min=0.5,tau_gain=10`` (:func:`neony_ros.config.overrides.point_label`).
        """
        middle = self.group if self.protocol == 'infant' and self.group else self.condition
        if self.grid:
            from neony_ros.config.overrides import point_label
            middle = f'{middle}-{point_label(self.grid)}'
        return f'{self.protocol}-{middle}-seed{self.seed}'


def effective_params(spec: RunSpec, bag_dir: Path) -> dict:
    """Return the run's params: the base file, its seed and protocol, sim time, the bag.

    Every node but the sim takes ``use_sim_time`` (the sim is the clock's source and holds it
    while idle; its own timers must not follow it).
    """
    base = read_params_file(spec.params_file)

    def section(node):
        return node_section(base, node)

    for node, seeded in ((n.name, n.seeded) for n in GRAPH):
        if node != 'sim':
            section(node)['use_sim_time'] = True
        if seeded:
            section(node)['seed'] = spec.seed
    exp = section('experimenter')
    exp['protocol'] = spec.protocol
    if spec.protocol == 'robot':
        exp.update(condition=spec.condition, epochs=spec.epochs)
    else:  # the infant protocol's "epochs" are its repetitions (times 1-3); the group decides
        exp['infant_repetitions'] = spec.epochs
        if spec.group:
            exp['group'] = spec.group
    exp.update(spec.experimenter)
    # This launcher's reader of /experiment/trial (and the recorder's) must hear the first trial
    # live: the run's timing starts at it.
    exp['trial_subscribers'] = max(int(exp.get('trial_subscribers', 0)), 1 + bool(spec.record))
    if spec.record:
        section('recorder')['output'] = str(bag_dir)
        # The sim and the recorder must both hear the first placement (none missing in the bag).
        exp['place_subscribers'] = max(int(exp.get('place_subscribers', 1)), 2)
    for node, values in spec.overrides.items():
        section(node).update(values)
    if spec.grid:
        from neony_ros.config.overrides import point_overrides
        for node, values in point_overrides(spec.grid).items():
            section(node).update(values)
    if spec.view:  # the viewer's log times and clients follow sim time like every node
        section('viewer')['use_sim_time'] = True
        if spec.viewer_port is not None:
            section('viewer')['port'] = spec.viewer_port
    return base


def viewer_endpoint(params: dict) -> tuple:
    """Return the viewer's (address, port) in a run's params (the defaults where unset)."""
    from neony_ros.bag.config import ViewerConfig
    own = given(params, 'viewer')
    return (str(own.get('address', ViewerConfig.address)),
            int(own.get('port', ViewerConfig.port)))


def viewer_line(params: dict) -> str:
    """Return the line that says where a run's viewer is: ``viewer: ws://ADDRESS:PORT``."""
    address, port = viewer_endpoint(params)
    host = f'[{address}]' if ':' in address else address
    return f'viewer: ws://{host}:{port}' + (' (any free port: see the viewer log)'
                                            if port == 0 else '')


def params_header(spec: RunSpec) -> str:
    """Return the comment that heads a run's params.yaml: the sweep's grid point, if any."""
    if not spec.grid:
        return ''
    from neony_ros.config.overrides import point_label
    return (f'# neony_launch --sweep grid point: {point_label(spec.grid)} '
            f'({", ".join(f"{k}={v!r}" for k, v in spec.grid.items())})\n')



def busy_sentence(domain: int, seen: Sequence[str]) -> str:
    """Say that ``domain`` already shows the graph's nodes ``seen`` (a run will not join)."""
    return (f'ROS_DOMAIN_ID={domain} already has a running graph (node(s) '
            f'{", ".join(seen)} visible): refusing to join it; stop it or choose '
            'another ROS_DOMAIN_ID.')


def graph_nodes(node) -> list:
    """Names of the graph's nodes visible on the node's domain (in any namespace)."""
    return sorted({name for name, _ns in node.get_node_names_and_namespaces()
                   if name in GRAPH_NAMES})


def nodes_up(node) -> set:
    """Names of the graph's nodes and of the viewer visible on the node's domain."""
    return {name for name, _ns in node.get_node_names_and_namespaces()
            if name in GRAPH_NAMES or name == VIEWER.name}


def unfinished_bags(specs) -> list:
    """Bags of runs that started but did not finish (after Ctrl-C)."""
    bags = []
    for spec in specs:
        folder = Path(spec.out) / spec.name
        try:
            finished = json.loads((folder / 'summary.json').read_text()).get('finished')
        except (OSError, ValueError):
            continue
        if not finished and (folder / 'bag').exists():
            bags.append(str(folder / 'bag'))
    return bags
