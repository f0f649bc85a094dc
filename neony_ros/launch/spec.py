"""What one run is: its RunSpec (plain data), its effective params and the launcher's errors."""

from dataclasses import dataclass, field
import json
from pathlib import Path
from typing import Optional, Sequence

import yaml

from neony_ros.names import GRAPH, GRAPH_NAMES, VIEWER

# A decision trial needs the object's distance (sim) and the modules it calls.
TRIAL_NEEDS = ('sim_node', 'reaching_node', 'walking_node', 'affect_node', 'decision_node')
ENGINES = ('local', 'ray')  # what runs a run set: the process pool here, or Ray tasks
DISCOVERY_S = 1.0       # how long to look for a graph already on the domain (loopback: <= 0.6 s)


class RunFailed(RuntimeError):
    """A run that could not finish: a node died or never came up; the message says which."""


class DomainBusy(RuntimeError):
    """The chosen ROS domain already has nodes of the graph: joining them would mix runs."""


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
    def name(self) -> str:
        """The run's folder name: ``<protocol>-<condition>[-<grid point>]-seed<k>``.

        The infant protocol names its group instead of the condition; a sweep's grid point
        reads like ``tau_min=0.5,tau_gain=10`` (see :func:`neony_ros.sweep.point_label`).
        """
        middle = self.group if self.protocol == 'infant' and self.group else self.condition
        if self.grid:
            from neony_ros.sweep import point_label
            middle = f'{middle}-{point_label(self.grid)}'
        return f'{self.protocol}-{middle}-seed{self.seed}'


def read_params_file(path) -> dict:
    """Return a ROS 2 params file as a dict; ValueError with one sentence when it is not one.

    The form every node reads (``ros2 run ... --params-file``): a mapping of node names (or
    ``/**``) to a mapping holding ``ros__parameters``, itself a mapping of names to values.
    """
    try:
        base = yaml.safe_load(Path(path).read_text())
    except OSError as exc:
        raise ValueError(f'params file {path} cannot be read ({exc.strerror or exc}).') from None
    except yaml.YAMLError as exc:
        where = getattr(exc, 'problem_mark', None)
        at = f' at line {where.line + 1}' if where is not None else ''
        raise ValueError(f'params file {path} is not YAML{at}.') from None
    if base is None:
        return {}
    if not isinstance(base, dict):
        raise ValueError(f'params file {path} must map node names to their sections, not be '
                         f'a {type(base).__name__}.')
    for node, section in base.items():
        if not isinstance(section, dict) or not isinstance(
                section.get('ros__parameters', {}), dict):
            raise ValueError(f"params file {path}: the section of '{node}' must be a mapping "
                             "with a 'ros__parameters' mapping of parameter names to values.")
    return base


def effective_params(spec: RunSpec, bag_dir: Path) -> dict:
    """Return the run's params: the base file, its seed and protocol, sim time, the bag.

    Every node but the sim takes ``use_sim_time`` (the sim is the clock's source and holds it
    while idle; its own timers must not follow it).
    """
    base = read_params_file(spec.params_file)

    def section(node):
        return base.setdefault(node, {}).setdefault('ros__parameters', {})

    for exe, node, seeded, _ in GRAPH:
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
        from neony_ros.sweep import point_overrides
        for node, values in point_overrides(spec.grid).items():
            section(node).update(values)
    if spec.view:  # the viewer's log times and clients follow sim time like every node
        section('viewer')['use_sim_time'] = True
        if spec.viewer_port is not None:
            section('viewer')['port'] = spec.viewer_port
    return base


def viewer_endpoint(params: dict) -> tuple:
    """Return the viewer's (address, port) in a run's params (the defaults where unset)."""
    from neony_ros.live import ViewerConfig
    own = (params.get('viewer') or {}).get('ros__parameters') or {}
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
    from neony_ros.sweep import point_label
    return (f'# neony_launch --sweep grid point: {point_label(spec.grid)} '
            f'({", ".join(f"{k}={v!r}" for k, v in spec.grid.items())})\n')



def busy_sentence(domain: int, seen: Sequence[str]) -> str:
    """Say that ``domain`` already shows the graph's nodes ``seen`` (a run will not join)."""
    return (f'ROS_DOMAIN_ID={domain} already has a running graph (node(s) '
            f'{", ".join(seen)} visible): refusing to join it; stop it or choose '
            'another ROS_DOMAIN_ID.')


def _graph_nodes(node) -> list:
    """Names of the graph's nodes visible on the node's domain (in any namespace)."""
    return sorted({name for name, _ns in node.get_node_names_and_namespaces()
                   if name in GRAPH_NAMES})


def nodes_up(node) -> set:
    """Names of the graph's nodes and of the viewer visible on the node's domain."""
    return {name for name, _ns in node.get_node_names_and_namespaces()
            if name in GRAPH_NAMES or name == VIEWER[1]}


def _unfinished_bags(specs) -> list:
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
