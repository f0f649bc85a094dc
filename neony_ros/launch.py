"""neony_launch: run the paper's experiments as whole node graphs (no ``launch``/``ros2`` CLI).

``neony_launch --protocol robot --condition no_elation --condition elation --seeds 3
--epochs 20 --out runs`` runs every (condition, seed) as one run of the whole graph: each node
its own process, ``use_sim_time``, the recorder on, in a DDS domain of its own. Each run writes
``OUT/<protocol>-<condition>-seed<k>/`` with its bag (``bag/``), the effective params file
(``params.yaml``), the nodes' output (``logs/``) and ``summary.json``; at the end the launcher
writes the report (``OUT/report/``, see ``neony_report``).

``--sweep NODE.PARAM=V1,V2,...`` (repeatable) runs every condition and seed at every point of
the grid (the product of the sweeps); a run's folder names its point
(``robot-elation-tau_min=0.5,tau_gain=10-seed0``). ``--engine ray`` runs each run as a Ray task
calling the same :func:`run_one` (a local instance on loopback, or ``--ray-address``).

With ``--trials N`` it starts the graph without the experimenter instead and drives N decision
trials itself (a quick look). With neither it starts every node and supervises them until
Ctrl-C.

A run ends in order: the recorder first (its bag is finalised), then every other node. A node
that dies stops the run the same way and is named; Ctrl-C stops everything within 5 s, says so
in one line and exits with 130.
"""

import argparse
import ctypes
from dataclasses import asdict, dataclass, field, replace
from importlib import metadata
import itertools
import json
import multiprocessing
import os
from pathlib import Path
import queue as queue_module
import shutil
import signal
import socket
import subprocess
import sys
import time
from typing import Callable, Dict, Optional, Sequence

import yaml

from neony_ros.names import (
    CONDITIONS,
    EXPERIMENT_TOPICS,
    GRAPH,
    GRAPH_NAMES,
    NODE_OF,
    PROTOCOLS,
    RECORDED_EVENTS,
    SEED_MAX,
)
from neony_ros.paths import default_params_file
from neony_ros.rosenv import apply_ros_defaults, DOMAIN_RANGE, lock_domain

# A decision trial needs the object's distance (sim) and the modules it calls.
TRIAL_NEEDS = ('sim_node', 'reaching_node', 'walking_node', 'affect_node', 'decision_node')
ENGINES = ('local', 'ray')  # what runs a run set: the process pool here, or Ray tasks
GRACE_S = 10.0          # normal end: how long a node may take to stop after Ctrl-C
INTERRUPT_GRACE_S = 4.0  # Ctrl-C of the launcher: everything gone within 5 s
DISCOVERY_S = 1.5       # how long to look for a graph already on the domain
EXIT_INTERRUPTED = 130
RECORDER_SETTLE_S = 0.5  # after the last message, before the recorder is stopped


class RunFailed(RuntimeError):
    """A run that could not finish: a node died or never came up; the message says which."""


class DomainBusy(RuntimeError):
    """The chosen ROS domain already has nodes of the graph: joining them would mix runs."""


# ---------------------------------------------------------------------------- the executables

def installed_executables() -> set:
    """Names of this package's console scripts that are installed."""
    names = set()
    for ep in metadata.entry_points(group='console_scripts'):
        dist = getattr(ep, 'dist', None)
        if dist is not None and dist.metadata['Name'].replace('-', '_') == 'neony_ros':
            names.add(ep.name)
    return names


def executable_path(name: str) -> str:
    """Where the executable ``name`` is: next to this interpreter, or on PATH."""
    beside = Path(sys.executable).parent / name
    if beside.exists():
        return str(beside)
    lib = Path(__file__).resolve().parents[3] / 'neony_ros' / name  # colcon: lib/neony_ros
    if lib.exists():
        return str(lib)
    return name


def _die_with_parent() -> None:  # pragma: no cover - runs in the child between fork and exec
    """Put the child in its own process group and have it get SIGTERM when the launcher dies.

    Ctrl-C then reaches only the launcher, which stops the nodes in order, and no node
    outlives a launcher that was killed.
    """
    os.setpgid(0, 0)
    try:
        ctypes.CDLL('libc.so.6', use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass


def _node_preexec() -> None:  # pragma: no cover - runs in the child between fork and exec
    """Prepare a node's process: :func:`_die_with_parent`, and Ctrl-C and SIGTERM delivered.

    A Ray worker blocks SIGINT, and a blocked signal stays blocked across exec: a node started
    from it would never see the launcher's Ctrl-C and would have to be killed.
    """
    _die_with_parent()
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})


def node_env(domain_id: Optional[int]) -> dict:
    """Return the environment of a node process: the run's domain, DDS on loopback by default."""
    env = dict(os.environ, PYTHONUNBUFFERED='1')
    if domain_id is not None:
        env['ROS_DOMAIN_ID'] = str(domain_id)
    apply_ros_defaults(env)
    return env


class Launcher:
    """Start, watch and stop the node processes of one graph."""

    def __init__(self, params_file: Path, seed: Optional[int] = None,
                 extra_args: Sequence[str] = (), domain_id: Optional[int] = None,
                 log_dir: Optional[Path] = None):
        self.params_file = params_file
        self.seed = seed
        self.extra_args = list(extra_args)
        self.env = node_env(domain_id)
        self.log_dir = log_dir
        self.procs: Dict[str, subprocess.Popen] = {}
        self.cpu_s: Dict[str, float] = {}
        self._logs = []

    def start(self, exe: str, node: str, seeded: bool = False) -> None:
        """Start one node from its executable with the params file (and the seed)."""
        argv = [executable_path(exe), '--ros-args', '--params-file', str(self.params_file)]
        if seeded and self.seed is not None:
            argv += ['-p', f'{node}:seed:={self.seed}']
        argv += self.extra_args
        out = None
        if self.log_dir is not None:
            self.log_dir.mkdir(parents=True, exist_ok=True)
            out = open(self.log_dir / f'{node}.log', 'w')
            self._logs.append(out)
        self.procs[exe] = subprocess.Popen(argv, env=self.env, stdout=out,
                                           stderr=subprocess.STDOUT if out else None,
                                           preexec_fn=_node_preexec)

    def failed(self) -> Optional[str]:
        """Return a sentence for the first node that has exited, if any."""
        for exe, proc in self.procs.items():
            if proc.poll() is not None:
                return f'{exe} (node {NODE_OF.get(exe, exe)}) {_how_it_ended(proc.returncode)}'
        return None

    def log_tail(self, exe: str, lines: int = 5) -> str:
        """Return the last lines a node printed (when its output goes to a log file)."""
        if self.log_dir is None:
            return ''
        path = self.log_dir / f'{NODE_OF.get(exe, exe)}.log'
        try:
            return '\n'.join(path.read_text(errors='replace').splitlines()[-lines:])
        except OSError:
            return ''

    def cpu_seconds(self) -> Dict[str, float]:
        """CPU time (user + system, s) each running node process has used so far (Linux)."""
        tick = os.sysconf('SC_CLK_TCK') if hasattr(os, 'sysconf') else 100
        used = {}
        for exe, proc in self.procs.items():
            try:
                fields = Path(f'/proc/{proc.pid}/stat').read_text().rsplit(')', 1)[1].split()
            except (OSError, IndexError):
                continue  # exited, or no /proc on this system
            used[NODE_OF.get(exe, exe)] = round((int(fields[11]) + int(fields[12])) / tick, 2)
        return used

    def stop(self, first: Sequence[str] = (), grace_s: float = GRACE_S,
             together: bool = False) -> int:
        """Stop the nodes: those in ``first``, then the rest in reverse start order.

        Each gets SIGINT (a node's clean Ctrl-C) and is awaited before the next one gets its
        signal: a node deleting its DDS participant while other participants leave is what
        can livelock Fast DDS 2.14 (``neony_ros.nodes.process._bounded_teardown``; 2 of 25
        runs stopped all at once hung a node). ``together`` signals the rest at once instead
        (the launcher's own Ctrl-C, where being gone quickly matters more). A node still
        running at the end of the grace period gets SIGKILL. Returns the worst exit code (a
        node that ended on Ctrl-C counts as clean). The CPU time each node used is kept in
        ``cpu_s`` (the run's summary.json reports it).
        """
        self.cpu_s = self.cpu_seconds()
        deadline = time.monotonic() + grace_s
        worst = 0
        ordered = [exe for exe in first if exe in self.procs]
        rest = [exe for exe in reversed(list(self.procs)) if exe not in ordered]
        groups = [[exe] for exe in ordered] + ([rest] if together else [[exe] for exe in rest])
        for group in groups:
            for exe in group:
                if self.procs[exe].poll() is None:
                    self.procs[exe].send_signal(signal.SIGINT)
            for exe in group:
                worst = self._reap(exe, deadline) or worst
        for log in self._logs:
            log.close()
        self._logs.clear()
        return worst

    def _reap(self, exe: str, deadline: float) -> int:
        proc = self.procs[exe]
        try:
            proc.wait(timeout=max(deadline - time.monotonic(), 0.1))
        except subprocess.TimeoutExpired:
            print(f'neony_launch: {exe} ignored Ctrl-C; killing it.', file=sys.stderr)
            proc.kill()
            proc.wait()
        code = proc.returncode
        return 0 if code in (0, -signal.SIGINT, -signal.SIGTERM) else code


def _how_it_ended(code: int) -> str:
    if code < 0:
        try:
            return f'was killed by {signal.Signals(-code).name}'
        except ValueError:
            return f'was killed by signal {-code}'
    return f'exited with code {code}'


# ---------------------------------------------------------------------------- one run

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


def effective_params(spec: RunSpec, bag_dir: Path) -> dict:
    """Return the run's params: the base file, its seed and protocol, sim time, the bag.

    Every node but the sim takes ``use_sim_time`` (the sim is the clock's source and holds it
    while idle; its own timers must not follow it).
    """
    base = yaml.safe_load(Path(spec.params_file).read_text()) or {}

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
    return base


def params_header(spec: RunSpec) -> str:
    """Return the comment that heads a run's params.yaml: the sweep's grid point, if any."""
    if not spec.grid:
        return ''
    from neony_ros.sweep import point_label
    return (f'# neony_launch --sweep grid point: {point_label(spec.grid)} '
            f'({", ".join(f"{k}={v!r}" for k, v in spec.grid.items())})\n')


def run_one(spec: RunSpec, progress: Optional[Callable[[dict], None]] = None) -> Path:
    """Run one (protocol, condition, seed) as a whole graph; return its folder.

    No state is shared with the caller: everything comes from ``spec`` and goes to the folder
    (and the optional ``progress`` callback, which gets plain dicts). Raises
    :class:`DomainBusy` when the domain already has nodes of the graph, :class:`RunFailed`
    naming the node when one dies, and lets KeyboardInterrupt through after the same ordered
    stop (the bag is finalised either way).
    """
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from neony_ros import interfaces as ifc
    from neony_ros.report import RunData

    folder = Path(spec.out) / spec.name
    if folder.exists():
        if not spec.force:
            raise RunFailed(f'{folder} already exists; remove it, choose another --out, or '
                            'pass --force to replace it.')
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    bag_dir = folder / 'bag'
    params_path = folder / 'params.yaml'
    params = effective_params(spec, bag_dir)
    params_path.write_text(params_header(spec) + yaml.safe_dump(params, sort_keys=False))
    domain = spec.domain_id if spec.domain_id is not None else int(
        os.environ.get('ROS_DOMAIN_ID', '0') or 0)
    installed = installed_executables()
    wanted = [exe for exe, *_ in GRAPH if spec.record or exe != 'recorder_node']
    missing = [exe for exe in wanted if exe not in installed]
    if missing:
        raise RunFailed(f'{", ".join(missing)} not installed (not part of this build): a run '
                        'needs the whole graph.')

    apply_ros_defaults()
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain,
               signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('neony_launch', context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    data = RunData(name=spec.name, seed=spec.seed)
    t0 = time.monotonic()
    topics = (ifc.EXPERIMENT_EPOCH, ifc.EXPERIMENT_TRIAL, ifc.EXPERIMENT_DONE,
              ifc.EXPERIMENT_PROTOCOL, ifc.EXPERIMENT_CONDITION, ifc.CHOICE, ifc.OUTCOME,
              ifc.AFFECT_STATE, ifc.Q_VALUES, ifc.EXPERIMENT_REACH_RATES)
    last_event = [time.monotonic()]

    def on(topic):
        def callback(msg):
            data.add(topic.name, msg, 0)
            last_event[0] = time.monotonic()
            if topic is ifc.EXPERIMENT_EPOCH and progress is not None:
                progress({'run': spec.name, 'epoch': int(msg.data), 'epochs': spec.epochs,
                          'domain': domain})
        return callback

    readers = {topic.name: ifc.subscribe_in_order(node, topic, on(topic), depth=10000)
               for topic in topics}

    def spin_until(predicate, timeout_s):
        # The value that ended the wait, not a second evaluation: a predicate over the graph
        # can flip back (a topic that appeared meanwhile is not yet recorded), and a wait that
        # was met said 'the recorder did not subscribe ... within 60 s' 5 s into a loaded run.
        deadline = time.monotonic() + timeout_s
        while True:
            value = predicate()
            if value or time.monotonic() >= deadline:
                return value
            executor.spin_once(timeout_sec=0.05)

    launcher = Launcher(params_path, domain_id=domain, log_dir=folder / 'logs')
    status = {'ok': False}
    # The experiment's own wall time: from its first trial (/experiment/trial) to
    # /experiment/done. Before it is start-up (the processes, DDS discovery, the experimenter
    # waiting for its services: summary.json's startup_s); the recorder's settling and the
    # stops after it are not the experiment's either.
    t_experiment = t_done = None
    try:
        seen = spin_until(lambda: _graph_nodes(node), DISCOVERY_S)
        if seen:
            raise DomainBusy(
                f'ROS_DOMAIN_ID={domain} already has a running graph (node(s) '
                f'{", ".join(seen)} visible): refusing to join it; stop it or choose another '
                'ROS_DOMAIN_ID.')
        if spec.record:  # first, so that it hears the whole run
            _start_and_wait(launcher, ['recorder_node'], node, spin_until, spec.timeout_s)
        _start_and_wait(launcher, [e for e in TRIAL_NEEDS], node, spin_until, spec.timeout_s)
        if not spin_until(lambda: launcher.failed() or _has_service(node, ifc.DECISION_ACT.name),
                          spec.timeout_s):
            _raise_if_a_node_died(launcher, 'at start-up')
            raise RunFailed(f'{ifc.DECISION_ACT.name} did not appear within '
                            f'{spec.timeout_s:g} s.')
        if spec.record and not spin_until(
                lambda: launcher.failed() or recorder_listens(node, to_record(node, params)),
                spec.timeout_s):
            _raise_if_a_node_died(launcher, 'at start-up')
            missing = [t for t in to_record(node, params) if not recorder_listens(node, [t])]
            raise RunFailed(f'the recorder did not subscribe to {", ".join(missing)} within '
                            f'{spec.timeout_s:g} s.')
        # This node's readers of what the running nodes publish are matched before the first
        # trial: a reader that matches a writer late gets the writer's first samples late or
        # not at all (seen under --jobs 2: a run's first choice was counted in its second
        # epoch). The experimenter's first trial waits for the readers of its /experiment/trial
        # itself (trial_subscribers).
        running = (ifc.CHOICE, ifc.OUTCOME, ifc.AFFECT_STATE, ifc.Q_VALUES)
        if not spin_until(lambda: launcher.failed() or all(
                readers[t.name].get_publisher_count() > 0 for t in running), spec.timeout_s):
            _raise_if_a_node_died(launcher, 'at start-up')
            late = [t.name for t in running if not readers[t.name].get_publisher_count()]
            raise RunFailed(f'neony_launch did not match the publishers of {", ".join(late)} '
                            f'within {spec.timeout_s:g} s.')
        _start_and_wait(launcher, ['experimenter_node'], node, spin_until, spec.timeout_s)
        last_event[0] = time.monotonic()
        while data.done_value is None:
            executor.spin_once(timeout_sec=0.1)
            if t_experiment is None and data.trial_tags:
                t_experiment = time.monotonic()
            why = launcher.failed()
            if why:
                spin_until(lambda: data.done, 0.5)  # the experimenter may end just as it says
                if not data.done:
                    dead = next(exe for exe, p in launcher.procs.items() if p.poll() is not None)
                    if spec.record and dead != 'recorder_node':  # its bag should say how far
                        spin_until(lambda: recorder_listens(node, EXPERIMENT_TOPICS), 2.0)
                    tail = launcher.log_tail(dead)
                    raise RunFailed(f'{spec.name}: {why} during epoch {data.epoch or 0} of '
                                    f'{spec.epochs}' + (f'; its last output:\n{tail}'
                                                        if tail else '.'))
            if time.monotonic() - last_event[0] > max(spec.timeout_s, 300.0):
                raise RunFailed(f'{spec.name}: no experiment progress for '
                                f'{max(spec.timeout_s, 300.0):g} s (epoch {data.epoch}).')
        t_done = time.monotonic()
        # /experiment/done can overtake the last trial's messages in the executor's queue:
        # take what is still pending until every topic agrees (bounded).
        spin_until(data.consistent, 2.0)
        if spec.record:  # a recorder starved by a busy machine may not have found them yet
            spin_until(lambda: recorder_listens(node, EXPERIMENT_TOPICS), 5.0)
        # The recorder is another reader of the same messages and has no acknowledgement to
        # await: give it a moment to take the last ones before it is stopped (measured: the
        # last /affect/state was missing from 1 bag in 3 when it was stopped at once).
        spin_until(lambda: False, RECORDER_SETTLE_S)
        if not data.done:
            tail = launcher.log_tail('experimenter_node')
            raise RunFailed(f'{spec.name}: the experimenter stopped the run during epoch '
                            f'{data.epoch}' + (f'; its last output:\n{tail}' if tail else '.'))
        status['ok'] = True
    except KeyboardInterrupt:
        status['interrupted'] = True
        raise
    except Exception:
        if not _interrupted_inside_rclpy():
            raise
        status['interrupted'] = True
        raise KeyboardInterrupt from None
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C must not cut the stop
        try:
            grace = INTERRUPT_GRACE_S if status.get('interrupted') else GRACE_S
            code = launcher.stop(first=['recorder_node'], grace_s=grace,
                                 together=bool(status.get('interrupted')))
            executor.shutdown()
            node.destroy_node()
            rclpy.try_shutdown(context=context)
            wall_s = time.monotonic() - t0
            experiment_s = (None if t_experiment is None else
                            (t_done or time.monotonic()) - t_experiment)
            summary = data.summary()
            summary.update(run=spec.name, protocol=spec.protocol, condition=spec.condition,
                           group=spec.group, seed=spec.seed, domain_id=domain,
                           grid=spec.grid, host=socket.gethostname(),
                           wall_time_s=round(wall_s, 3), finished=status['ok'],
                           experiment_wall_time_s=experiment_s and round(experiment_s, 3),
                           startup_s=t_experiment and round(t_experiment - t0, 3),
                           bag=str(bag_dir) if spec.record else None, spec=asdict(spec),
                           cpu_s=launcher.cpu_s)
            if spec.record and bag_dir.exists():
                summary.update(_bag_facts(bag_dir))
            if summary.get('sim_time_s') and experiment_s:  # sim time per wall second
                summary['real_time_factor'] = round(summary['sim_time_s'] / experiment_s, 3)
            (folder / 'summary.json').write_text(json.dumps(summary, indent=1) + '\n')
            recorder = launcher.procs.get('recorder_node')
            if status['ok'] and recorder is not None and recorder.returncode not in (
                    0, -signal.SIGINT, -signal.SIGTERM):
                raise RunFailed(f'{spec.name}: the recorder did not stop cleanly ('
                                f'{_how_it_ended(recorder.returncode)}): its bag is not '
                                'finalised.')
            if status['ok'] and code:  # the data is complete: say so, do not fail the run
                print(f'neony_launch: {spec.name}: a node did not stop cleanly (exit code '
                      f'{code}; its log in {folder / "logs"} says why); the run and its bag '
                      'are complete.', file=sys.stderr)
        finally:
            signal.signal(signal.SIGINT, _interrupt)
    return folder


def _graph_nodes(node) -> list:
    """Names of the graph's nodes visible on the node's domain (in any namespace)."""
    return sorted({name for name, _ns in node.get_node_names_and_namespaces()
                   if name in GRAPH_NAMES})


def to_record(node, params: dict) -> list:
    """Return the topics the recorder must have subscribed to before the experiment starts.

    Every topic the running nodes of the graph publish and the run's recorder is set to
    record (its ``topics`` and ``exclude``), and the trial events. A subscription on the graph
    shows the recorder has discovered the publishers' endpoints; before that, what a volatile
    publisher sends is lost to the bag (measured in the suite on a loaded machine: the walking
    node's 12 trajectories, rewards and transitions of a short run were all missing).
    """
    import re

    from neony_ros.nodes.bag_ros import selects

    rec = (params.get('recorder') or {}).get('ros__parameters') or {}
    topics = list(rec.get('topics') or [])
    exclude = [re.compile(p) for p in rec.get('exclude') or []]
    names = set(RECORDED_EVENTS)
    for name, namespace in node.get_node_names_and_namespaces():
        if name in GRAPH_NAMES and name != 'recorder':
            try:
                names |= {t for t, _ in node.get_publisher_names_and_types_by_node(name,
                                                                                   namespace)}
            except Exception:  # the node went away meanwhile: launcher.failed() says so
                continue
    return sorted(t for t in names if selects(t, topics, exclude))


def recorder_listens(node, topics: Sequence[str] = RECORDED_EVENTS) -> bool:
    """Whether the recorder node has subscribed to every one of ``topics``."""
    return all(any(info.node_name == 'recorder' for info in
                   node.get_subscriptions_info_by_topic(topic)) for topic in topics)


def _has_service(node, name: str) -> bool:
    return any(n == name for n, _ in node.get_service_names_and_types())


def _raise_if_a_node_died(launcher, when: str) -> None:
    """RunFailed naming the first node that exited and its last output, if one did.

    A wait that ends because a node died must say so, not that something did not appear in
    time (a start-up once said 'the recorder did not subscribe ... within 60 s' after 8 s).
    """
    why = launcher.failed()
    if why:
        dead = next(exe for exe, p in launcher.procs.items() if p.poll() is not None)
        tail = launcher.log_tail(dead)
        raise RunFailed(f'{why} {when}' + (f'; its last output:\n{tail}' if tail else '.'))


def _start_and_wait(launcher, exes, node, spin_until, timeout_s) -> None:
    """Start nodes and wait until each is visible on the graph; RunFailed if one is not."""
    for exe, name, seeded, _ in GRAPH:
        if exe in exes:
            launcher.start(exe, name)
    names = {NODE_OF[exe] for exe in exes}
    up = spin_until(lambda: launcher.failed() or names <= set(_graph_nodes(node)), timeout_s)
    _raise_if_a_node_died(launcher, 'at start-up')
    if not up:
        raise RunFailed(f'node(s) {", ".join(sorted(names - set(_graph_nodes(node))))} not up '
                        f'within {timeout_s:g} s.')


def _bag_facts(bag_dir: Path) -> dict:
    """Sim time and completeness of a run's bag (read with the project's reader)."""
    try:
        from neony_ros.report import read_bag_facts
        return read_bag_facts(bag_dir)
    except Exception as exc:  # a bag that cannot be read is reported, not fatal for the run
        return {'bag_error': str(exc)}


# ---------------------------------------------------------------------------- many runs

def probe_domains(candidates: Sequence[int], wait_s: float = DISCOVERY_S) -> Dict[int, list]:
    """Look at several domains at once; return the node names visible on each."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    apply_ros_defaults()
    probes = []
    for domain in candidates:
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=domain,
                   signal_handler_options=SignalHandlerOptions.NO)
        # One name per domain: equal names in one process make rcl warn about /rosout.
        probes.append((domain, context, rclpy.create_node(f'neony_launch_probe_{domain}',
                                                          context=context)))
    time.sleep(wait_s)  # discovery has no "done" event: absence can only be waited out
    seen = {}
    for domain, context, probe in probes:
        seen[domain] = sorted({n for n, _ in probe.get_node_names_and_namespaces()}
                              - {probe.get_name()})
        probe.destroy_node()
        rclpy.try_shutdown(context=context)
    return seen


def pick_domains(n: int, avoid: int) -> list:
    """``n`` domains with no node visible, starting at a place that depends on the pid.

    Each is also claimed on this host (:func:`lock_domain`) for as long as this process
    lives, so that Ray tasks or another launcher on the host do not take it meanwhile.
    """
    start = os.getpid() % len(DOMAIN_RANGE)
    order = [DOMAIN_RANGE[(start + i) % len(DOMAIN_RANGE)] for i in range(len(DOMAIN_RANGE))]
    order = [d for d in order if d != avoid]
    chosen = []
    for i in range(0, len(order), n + 2):
        locks = {d: lock for d in order[i:i + n + 2] if (lock := lock_domain(d))}
        seen = probe_domains(list(locks)) if locks else {}
        for d, lock in locks.items():
            if seen[d] or len(chosen) >= n:
                lock.close()
            else:
                chosen.append(d)
                _HELD_DOMAINS.append(lock)
        if len(chosen) >= n:
            return chosen[:n]
    raise RunFailed(f'no {n} free ROS domains found in {DOMAIN_RANGE.start}-'
                    f'{DOMAIN_RANGE.stop - 1}.')


_HELD_DOMAINS: list = []  # the local pool's claims, held until the launcher exits


def claim_domain(avoid=()) -> tuple:
    """Claim a ROS domain for one run on this host: ``(domain, the lock that holds it)``.

    Two runs on one host never share a domain: each holds its domain's lock while it runs,
    and a locked domain must still show no node (another program may use it without locks).
    """
    start = os.getpid() % len(DOMAIN_RANGE)
    order = [DOMAIN_RANGE[(start + i) % len(DOMAIN_RANGE)] for i in range(len(DOMAIN_RANGE))]
    for domain in order:
        if domain in avoid:
            continue
        lock = lock_domain(domain)
        if lock is None:
            continue
        if not probe_domains([domain])[domain]:
            return domain, lock
        lock.close()
    raise RunFailed(f'no free ROS domain on {socket.gethostname()} in {DOMAIN_RANGE.start}-'
                    f'{DOMAIN_RANGE.stop - 1}: every one is claimed or shows nodes.')


def _worker(spec: RunSpec, events) -> None:  # pragma: no cover - runs in a child process
    """Run one spec in a pool process, report its end on the queue."""
    _die_with_parent()  # the launcher alone hears Ctrl-C and forwards it exactly once
    try:
        folder = run_one(spec, progress=events.put)
        events.put({'run': spec.name, 'end': 'done', 'folder': str(folder)})
    except KeyboardInterrupt:
        events.put({'run': spec.name, 'end': 'interrupted'})
    except (RunFailed, DomainBusy) as exc:
        events.put({'run': spec.name, 'end': 'failed', 'why': str(exc)})
    except Exception as exc:
        events.put({'run': spec.name, 'end': 'failed', 'why': f'{type(exc).__name__}: {exc}'})


class Progress:
    """Runs done, the current epochs and an ETA: a bar on a terminal, else a line per epoch."""

    def __init__(self, specs: Sequence[RunSpec], stream=sys.stdout):
        self.total = sum(s.epochs for s in specs)
        self.runs = len(specs)
        self.done_runs = 0
        self.epochs = {s.name: 0 for s in specs}
        self.stream = stream
        self.tty = stream.isatty()
        self.t0 = time.monotonic()

    def event(self, ev: dict) -> None:
        """Take an event of a run (an epoch started, or a run ended) and show it."""
        if ev.get('end'):
            self.done_runs += 1
            spec_epochs = self.epochs.get(ev['run'], 0)
            self.epochs[ev['run']] = max(spec_epochs, ev.get('epochs', spec_epochs))
            if self.tty:
                self.stream.write('\r\033[K')
            return
        self.epochs[ev['run']] = max(ev['epoch'] - 1, 0)  # the epoch has just started
        done = sum(self.epochs.values())
        elapsed = time.monotonic() - self.t0
        eta = (self.total - done) * elapsed / done if done else float('nan')
        text = (f'runs {self.done_runs}/{self.runs} | {ev["run"]} epoch {ev["epoch"]}/'
                f'{ev["epochs"]} | ETA {_duration(eta)}')
        if self.tty:
            width = 24
            fill = int(width * done / max(self.total, 1))
            self.stream.write(f'\r\033[K[{"#" * fill}{"." * (width - fill)}] {text}')
        else:
            self.stream.write(f'neony_launch: {text}\n')
        self.stream.flush()

    def finish_run(self, name: str, epochs: int) -> None:
        """Count a run as done (all its epochs)."""
        self.epochs[name] = epochs
        self.event({'run': name, 'end': True, 'epochs': epochs})


def _duration(seconds: float) -> str:
    if seconds != seconds:  # NaN: no rate yet
        return '--'
    seconds = int(round(seconds))
    return f'{seconds // 60}m{seconds % 60:02d}s' if seconds >= 60 else f'{seconds}s'


def run_all(specs: Sequence[RunSpec], jobs: int, domains: Sequence[int] = ()) -> int:
    """Run every spec, ``jobs`` at a time; print where each bag is; return an exit code.

    With ``jobs`` > 1 each run takes one of ``domains`` while it runs and gives it back at its
    end: two runs never share a domain at the same time.
    """
    progress = Progress(specs)
    failures, folders = [], []

    def finished(spec, folder):
        progress.finish_run(spec.name, spec.epochs)
        folders.append(folder)
        bag = ' (bag ' + str(folder / 'bag') + ')' if spec.record else ''
        print(f'neony_launch: {spec.name} done in domain {spec.domain_id}: {folder}{bag}',
              flush=True)

    if jobs == 1:
        for spec in specs:
            try:
                finished(spec, run_one(spec, progress=progress.event))
            except DomainBusy as exc:
                print(f'neony_launch: {exc}', file=sys.stderr)
                return 2
            except RunFailed as exc:
                progress.finish_run(spec.name, spec.epochs)
                failures.append(str(exc))
                print(f'neony_launch: {exc}', file=sys.stderr, flush=True)
                _say_bag(spec)
                return _end(failures, folders, specs)
        return _end(failures, folders, specs)
    ctx = multiprocessing.get_context('spawn')
    events = ctx.Queue()
    pending = list(specs)
    free = list(domains)
    running = {}  # name -> (worker process, its spec with the domain it holds)
    try:
        while pending or running:
            while pending and len(running) < jobs and free and not failures:
                spec = _with_domain(pending.pop(0), free.pop(0))
                print(f'neony_launch: starting {spec.name} in ROS_DOMAIN_ID={spec.domain_id}',
                      flush=True)
                proc = ctx.Process(target=_worker, args=(spec, events), daemon=False)
                proc.start()
                running[spec.name] = (proc, spec)
            try:
                ev = events.get(timeout=0.2)
            except queue_module.Empty:
                for name, (proc, spec) in list(running.items()):
                    if not proc.is_alive() and events.empty():
                        failures.append(f'{name}: its worker process exited with code '
                                        f'{proc.exitcode}.')
                        running.pop(name)
                        free.append(spec.domain_id)
                continue
            if 'end' not in ev:
                progress.event(ev)
                continue
            proc, spec = running.pop(ev['run'])
            proc.join()
            free.append(spec.domain_id)
            if ev['end'] == 'done':
                finished(spec, Path(ev['folder']))
            else:
                progress.finish_run(spec.name, spec.epochs)
                failures.append(ev.get('why', f'{spec.name} was interrupted.'))
                print(f'neony_launch: {failures[-1]}', file=sys.stderr, flush=True)
                _say_bag(spec)
                pending.clear()  # a failure stops the set: the rest would be incomplete
    except KeyboardInterrupt:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        procs = [proc for proc, _ in running.values()]
        for proc in procs:
            if proc.is_alive():
                os.kill(proc.pid, signal.SIGINT)
        deadline = time.monotonic() + INTERRUPT_GRACE_S + 0.5
        for proc in procs:
            proc.join(max(deadline - time.monotonic(), 0.1))
            if proc.is_alive():
                proc.kill()
        raise
    return _end(failures, folders, specs)


def _say_bag(spec: RunSpec) -> None:
    bag = Path(spec.out) / spec.name / 'bag'
    if spec.record and bag.exists():
        print(f'neony_launch: the bag of {spec.name} is at {bag}', file=sys.stderr, flush=True)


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


def _end(failures, folders, specs) -> int:
    if failures:
        return 1
    return 0


# ---------------------------------------------------------------------------- Ray

RAY_INSTALL = "pip install '.[ray]' in the source tree (Ray 2.61.0)"
# A local Ray instance stays on this machine: loopback only, no usage reports, no dashboard.
RAY_LOCAL_ENV = {'RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER': '0', 'RAY_USAGE_STATS_ENABLED': '0'}
# After cancelling, how long the runs get for their ordered stops and summaries.
CANCEL_GRACE_S = 15.0


def import_ray(local: bool = True):
    """Return the ``ray`` module, or None when the optional extra is not installed.

    For a local instance :data:`RAY_LOCAL_ENV` is set first: Ray reads it when imported.
    """
    if local:
        os.environ.update(RAY_LOCAL_ENV)
    try:
        import ray
    except ImportError:
        return None
    return ray


def ray_run(spec: RunSpec) -> dict:
    """One run as a Ray task: :func:`run_one` in a ROS domain free on the worker's host.

    The run folder goes to ``spec.out`` (shared storage on a cluster); the task returns the
    end event the driver prints: ``end`` done (with the folder, host, domain and summary) or
    failed (with the sentence). A cancelled task (Ctrl-C) gets KeyboardInterrupt, which
    :func:`run_one` answers with the ordered stop (the bag is finalised).
    """
    host = socket.gethostname()
    caller = os.environ.get('ROS_DOMAIN_ID', '')
    avoid = {int(caller)} if caller.isdigit() else set()
    lock = None
    try:
        if not Path(spec.params_file).is_file():
            raise RunFailed(f'{spec.name}: the params file {spec.params_file} is not on host '
                            f'{host}; put it where every machine reads it (e.g. the shared '
                            'output location) and pass --params-file.')
        for attempt in range(3):
            domain, lock = claim_domain(avoid)
            try:  # a retry replaces the folder the refused attempt made
                folder = run_one(_with_domain(replace(spec, force=spec.force or attempt > 0),
                                              domain))
                break
            except DomainBusy:  # a program without locks took it since the probe
                avoid.add(domain)
                lock.close()
                lock = None
                if attempt == 2:
                    raise
        summary = json.loads((folder / 'summary.json').read_text())
        return {'run': spec.name, 'end': 'done', 'folder': str(folder), 'host': host,
                'domain': domain, 'summary': summary}
    except (RunFailed, DomainBusy) as exc:
        return {'run': spec.name, 'end': 'failed', 'why': str(exc), 'host': host}
    except Exception as exc:
        return {'run': spec.name, 'end': 'failed', 'host': host,
                'why': f'{spec.name}: {type(exc).__name__}: {exc}'}
    finally:
        if lock is not None:
            lock.close()


def run_ray(specs: Sequence[RunSpec], jobs: int, address: Optional[str] = None) -> int:
    """Run every spec as a Ray task; print one line per finished run; return an exit code.

    Without ``address`` a local instance is started with ``jobs`` CPUs (one run per CPU),
    on loopback only (:data:`RAY_LOCAL_ENV`, no dashboard); an address is used as given. A
    failed run cancels the runs not finished (a set stops at its first failure, as with the
    local pool); Ctrl-C cancels every task, waits for their ordered stops, and re-raises.
    """
    ray = import_ray(local=address is None)
    if address is None:
        from ray._private import ray_constants
        if ray_constants.ENABLE_RAY_CLUSTER:  # imported before the environment was set
            raise RunFailed('Ray was imported before RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0 was '
                            'set: a local instance would listen beyond loopback; not started.')
        options = dict(num_cpus=jobs, include_dashboard=False, _node_ip_address='127.0.0.1')
    else:
        options = dict(address=address)
    try:
        ray.init(**options, logging_level='warning')
    except Exception as exc:
        raise RunFailed(f'Ray did not start ({address or "local instance"}): '
                        f'{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}')
    task = ray.remote(num_cpus=1, max_retries=0)(ray_run)
    failures, refs, done, finished = [], {}, set(), 0
    try:
        for spec in specs:
            refs[task.remote(spec)] = spec
        pending = list(refs)
        while pending:
            ready, pending = ray.wait(pending, num_returns=1, timeout=1.0)
            for ref in ready:
                done.add(ref)
                spec, finished = refs[ref], finished + 1
                try:
                    ev = ray.get(ref)
                except ray.exceptions.RayError as exc:  # the worker died, or was cancelled
                    ev = {'end': 'failed', 'why': f'{spec.name}: its Ray task failed: '
                                                  f'{str(exc).strip().splitlines()[0]}'}
                if ev['end'] == 'done':
                    bag = f' (bag {Path(ev["folder"]) / "bag"})' if spec.record else ''
                    print(f'neony_launch: [{finished}/{len(specs)}] {spec.name} done on '
                          f'{ev["host"]} in domain {ev["domain"]} in '
                          f'{ev["summary"].get("wall_time_s", 0):.1f} s: {ev["folder"]}{bag}',
                          flush=True)
                    continue
                failures.append(ev['why'])
                print(f'neony_launch: [{finished}/{len(specs)}] {ev["why"]}', file=sys.stderr,
                      flush=True)
                _say_bag(spec)
                if pending:  # the rest would be incomplete: stop them in order
                    print(f'neony_launch: cancelling the {len(pending)} run(s) not finished.',
                          file=sys.stderr, flush=True)
                    _cancel(ray, pending, [refs[ref] for ref in pending])
                    pending = []
    except KeyboardInterrupt:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        left = [ref for ref in refs if ref not in done]
        _cancel(ray, left, [refs[ref] for ref in left])
        raise
    finally:
        ray.shutdown()
        signal.signal(signal.SIGINT, _interrupt)
    return _end(failures, [], specs)


def _cancel(ray, refs, specs) -> None:
    """Cancel Ray tasks (KeyboardInterrupt in each) and wait for their runs' ordered stops.

    A cancelled task's result is "cancelled" at once, while its run is still stopping: the
    sign that a run has ended is its summary.json (written last, on shared storage), so wait
    for every started run's summary (bounded) before Ray is shut down, which kills workers.
    """
    for ref in refs:
        ray.cancel(ref)
    folders = [Path(spec.out) / spec.name for spec in specs]
    deadline = time.monotonic() + CANCEL_GRACE_S
    while time.monotonic() < deadline and any(
            f.exists() and not (f / 'summary.json').exists() for f in folders):
        time.sleep(0.2)  # the runs end in other processes, maybe on other machines


# ---------------------------------------------------------------------------- --trials mode

def run_trials(n: int, timeout_s: float, launcher: Launcher, recorded: bool = False) -> int:
    """Call ``/decision/act`` n times; print each trial and a summary. Return an exit code."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions
    from std_srvs.srv import Trigger

    from neony_ros import interfaces as ifc

    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('neony_launch', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    states = []  # /affect/state, as {field: value}
    ifc.subscribe_in_order(node, ifc.AFFECT_STATE,
                           lambda m: states.append(dict(zip(ifc.AFFECT_STATE_FIELDS, m.data))),
                           depth=1000)
    client = node.create_client(Trigger, ifc.DECISION_ACT.name)

    def spin_until(done, limit_s):  # the value that ended the wait (see run_one's)
        deadline = time.monotonic() + limit_s
        while True:
            value = done()
            if value or time.monotonic() >= deadline or launcher.failed():
                return value
            executor.spin_once(timeout_sec=0.05)

    try:
        if not spin_until(client.service_is_ready, timeout_s):
            if not launcher.failed():
                print(f'neony_launch: {ifc.DECISION_ACT.name} did not appear within '
                      f'{timeout_s:g} s.', file=sys.stderr)
            return 1
        if recorded and not spin_until(lambda: recorder_listens(node), timeout_s):
            if not launcher.failed():
                print(f'neony_launch: the recorder did not subscribe to '
                      f'{", ".join(RECORDED_EVENTS)} within {timeout_s:g} s.', file=sys.stderr)
            return 1
        counts, successes = {}, 0
        for k in range(1, n + 1):
            future = client.call_async(Trigger.Request())
            if not spin_until(future.done, timeout_s):
                if not launcher.failed():
                    print(f'neony_launch: trial {k} did not finish within {timeout_s:g} s.',
                          file=sys.stderr)
                return 1
            r = future.result()
            counts[r.message] = counts.get(r.message, 0) + 1
            successes += r.success
            seen = len(states)
            spin_until(lambda: len(states) > seen, 1.0)  # the affect update of this trial
            last = states[-1] if states else {'frustration': float('nan'), 'elation': 0}
            f, elated = last['frustration'], last['elation'] > 0.5
            result = 'success' if r.success else 'no response' if r.message == 'none' \
                else 'failure'
            print(f'trial {k:3d}: {r.message:<6s} -> {result:<11s}  frustration {f:.3f}'
                  f'{"  elated" if elated else ""}', flush=True)
        print(f'{n} trials: {successes} successes; choices {counts}')
        return 0
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def wait_for_nodes(names: Sequence[str], timeout_s: float, launcher: Launcher,
                   quiet: bool = False) -> int:
    """Wait until the started nodes are visible on the graph; return an exit code."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('neony_launch', context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and not launcher.failed():
            if set(names) <= set(_graph_nodes(node)):
                if not quiet:
                    print(f'neony_launch: up: {", ".join(sorted(names))}', flush=True)
                return 0
            executor.spin_once(timeout_sec=0.1)
        if not launcher.failed():
            print(f'neony_launch: not up within {timeout_s:g} s: '
                  f'{", ".join(sorted(set(names) - set(_graph_nodes(node))))}',
                  file=sys.stderr)
        return 1
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def domain_check(domain: int) -> Optional[str]:
    """Return a sentence when the domain already shows nodes of the graph, else None."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain,
               signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('neony_launch', context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        deadline = time.monotonic() + DISCOVERY_S
        while time.monotonic() < deadline:
            seen = _graph_nodes(node)
            if seen:
                return (f'ROS_DOMAIN_ID={domain} already has a running graph (node(s) '
                        f'{", ".join(seen)} visible): refusing to join it; stop it or choose '
                        'another ROS_DOMAIN_ID.')
            executor.spin_once(timeout_sec=0.1)
        return None
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def run_graph(args, extra, parser) -> int:
    """``--trials`` or supervision mode: start the installed nodes of the graph, no experiment."""
    params_file = args.params_file or default_params_file()
    installed = installed_executables()
    known = [exe for exe, *_ in GRAPH]
    default = [exe for exe in known if exe != 'experimenter_node' or not args.trials]
    wanted = default if args.nodes is None else [n.strip() for n in args.nodes.split(',')]
    unknown = [n for n in wanted if n not in known]
    if unknown:
        parser.error(f'unknown node executable(s) {", ".join(unknown)}; known: '
                     f'{", ".join(known)}.')
    if args.no_record:
        wanted = [exe for exe in wanted if exe != 'recorder_node']
    missing = [exe for exe in wanted if exe not in installed]
    if missing:
        print('neony_launch: not there yet (not part of this build): '
              + ', '.join(missing), flush=True)
    domain = int(os.environ.get('ROS_DOMAIN_ID', '0') or 0)
    busy = domain_check(domain)
    if busy:
        print(f'neony_launch: {busy}', file=sys.stderr)
        return 2
    run_params = params_file
    bag_dir = None
    if args.out is None:  # a quick look records only when asked where to
        wanted = [exe for exe in wanted if exe != 'recorder_node']
    if 'recorder_node' in wanted and 'recorder_node' in installed:
        folder = Path(args.out) / f'trials-seed{args.seed if args.seed is not None else 0}'
        if folder.exists() and not args.force:
            parser.error(f'{folder} already exists; remove it or pass --force.')
        shutil.rmtree(folder, ignore_errors=True)
        folder.mkdir(parents=True)
        bag_dir = folder / 'bag'
        params = yaml.safe_load(Path(params_file).read_text()) or {}
        params.setdefault('recorder', {}).setdefault('ros__parameters', {})['output'] = \
            str(bag_dir)
        run_params = folder / 'params.yaml'
        run_params.write_text(yaml.safe_dump(params, sort_keys=False))
    launcher = Launcher(run_params, args.seed, extra)
    code = 0
    interrupted = False
    try:
        if bag_dir is not None:  # first, and up, so that it hears the whole session
            launcher.start('recorder_node', 'recorder')
            if wait_for_nodes(['recorder'], args.timeout, launcher, quiet=True):
                why = launcher.failed() or 'not up in time'
                print(f'neony_launch: recorder_node {why}.', file=sys.stderr)
                return 1
        for exe, node, seeded, _ in GRAPH:
            if exe in wanted and exe in installed and exe not in launcher.procs:
                launcher.start(exe, node, seeded)
        print(f'neony_launch: started {", ".join(launcher.procs) or "nothing"} '
              f'(ROS_DOMAIN_ID={domain}, '
              f'discovery {os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"]})', flush=True)
        if bag_dir is not None:
            print(f'neony_launch: recording to {bag_dir}', flush=True)
        needed = [exe for exe in TRIAL_NEEDS if exe not in launcher.procs]
        if args.trials and needed:
            print(f'neony_launch: trials need {", ".join(needed)}, not there yet: checking '
                  'that the started nodes come up, then stopping.', flush=True)
            code = wait_for_nodes([NODE_OF[exe] for exe in launcher.procs], args.timeout,
                                  launcher)
        elif args.trials:
            code = run_trials(args.trials, args.timeout, launcher,
                              recorded='recorder_node' in launcher.procs)
        else:
            while launcher.procs and not launcher.failed():
                time.sleep(0.2)  # idle supervision loop: nothing to await but child exits
        why = launcher.failed()
        if why:
            print(f'neony_launch: {why}', file=sys.stderr)
            code = code or 1
    except KeyboardInterrupt:
        interrupted = True
    except Exception:
        if not _interrupted_inside_rclpy():
            raise
        interrupted = True
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        stop_code = launcher.stop(first=['recorder_node'], together=interrupted,
                                  grace_s=INTERRUPT_GRACE_S if interrupted else GRACE_S)
        code = code or stop_code
    if bag_dir is not None:
        print(f'neony_launch: the bag is at {bag_dir}', flush=True)
    if interrupted:
        print('neony_launch: interrupted (Ctrl-C): every node stopped.', file=sys.stderr)
        return EXIT_INTERRUPTED
    return code


# ---------------------------------------------------------------------------- main

def _parse_set(values: Sequence[str], parser) -> dict:
    """``--set node.param=value`` (YAML value) into ``{node: {param: value}}``, each checked."""
    from neony_ros.sweep import parse_set
    try:
        return parse_set(values)
    except ValueError as exc:
        parser.error(str(exc))


def _parse_sweeps(values: Sequence[str], fixed: dict, parser) -> list:
    """``--sweep node.param=v1,v2`` into the grid points, in run order (none: ``[{}]``)."""
    from neony_ros.sweep import grid_points, parse_sweeps
    try:
        return grid_points(parse_sweeps(values, fixed)) or [{}]
    except ValueError as exc:
        parser.error(str(exc))


def _check_experimenter(values: dict, parser) -> None:
    """Refuse (parser error) an experimenter value from the options the node would refuse."""
    from neony_ros.sweep import check
    for name, value in values.items():
        try:
            check('experimenter', name, value, 'the experimenter would refuse',
                  f'{name}={value}')
        except ValueError as exc:
            parser.error(str(exc))


# Options of one mode only: given in the other they would be ignored, so they are refused.
TRIALS_ONLY = ('trials', 'seed', 'nodes')
PROTOCOL_ONLY = ('condition', 'group', 'epochs', 'trials_per_epoch', 'onset_epoch',
                 'elation_from_epoch', 'set')
ROBOT_ONLY = ('condition', 'trials_per_epoch', 'onset_epoch', 'elation_from_epoch')


def _belong(options) -> str:
    return f'{options[0]} belongs' if len(options) == 1 else f'{", ".join(options)} belong'


def _option(name: str) -> str:
    return '--' + name.replace('_', '-')


def _given(args, names) -> list:
    """Return the options among ``names`` that were given (not None, False or --trials 0)."""
    return [_option(n) for n in names
            if getattr(args, n, None) not in (None, False, [])
            and not (n == 'trials' and args.trials == 0)]


def build_specs(args, parser) -> list:
    """Return the run specs of the command line in run order (bad values: a parser error)."""
    if args.protocol not in PROTOCOLS:
        parser.error(f"--protocol is '{args.protocol}'; allowed: {', '.join(PROTOCOLS)}.")
    wrong = _given(args, TRIALS_ONLY)
    if wrong:
        parser.error(f'{_belong(wrong)} to the quick look without --protocol; '
                     'experiment runs take --seeds and --seed0.')
    wrong = _given(args, ROBOT_ONLY) if args.protocol == 'infant' else []
    if wrong:
        parser.error(f'{_belong(wrong)} to the robot protocol; the infant '
                     'protocol takes --group and --epochs (its repetitions).')
    conditions = args.condition or (['no_elation'] if args.protocol == 'robot' else ['elation'])
    bad = [c for c in conditions if c not in CONDITIONS]
    if bad:
        parser.error(f"--condition '{bad[0]}' is not a condition; allowed: "
                     f"{', '.join(CONDITIONS)}.")
    if args.seeds < 1 or args.epochs is not None and args.epochs < 1 or args.jobs < 1:
        parser.error('--seeds, --epochs and --jobs must be at least 1.')
    if args.seed0 < 0 or args.seed0 + args.seeds - 1 > SEED_MAX:
        parser.error(f'seeds {args.seed0}..{args.seed0 + args.seeds - 1} are outside '
                     f'[0, {SEED_MAX}] (--seed0 and --seeds).')
    if not args.timeout > 0:
        parser.error(f'--timeout must be a positive number of seconds, got {args.timeout:g}.')
    params_file = Path(args.params_file or default_params_file())
    if not params_file.is_file():
        parser.error(f'params file {params_file} does not exist.')
    experimenter = {}
    if args.trials_per_epoch is not None:
        experimenter['trials_per_epoch'] = args.trials_per_epoch
    for name in ('onset_epoch', 'elation_from_epoch'):
        if getattr(args, name) is not None:
            experimenter[name] = getattr(args, name)
    overrides = _parse_set(args.set or [], parser)
    grid = _parse_sweeps(args.sweep or [], overrides, parser)
    groups = args.group or [None]
    if args.protocol == 'robot' and args.group:
        parser.error('--group belongs to the infant protocol (--protocol infant).')
    epochs = args.epochs if args.epochs is not None else (3 if args.protocol == 'infant'
                                                          else 100)
    _check_experimenter({**experimenter, ('epochs' if args.protocol == 'robot'
                                          else 'infant_repetitions'): epochs}, parser)
    specs = []
    # In the order given: with --jobs, name the slowest condition first (e.g. elation, whose
    # robot keeps walking) so that the short runs fill the gaps at the end. A sweep's grid
    # points vary within each condition, before the seeds.
    for condition, group, point, k in itertools.product(
            conditions, groups, grid, range(args.seed0, args.seed0 + args.seeds)):
        specs.append(RunSpec(protocol=args.protocol, condition=condition, seed=k,
                             epochs=epochs, out=str(args.out), params_file=str(params_file),
                             record=not args.no_record, experimenter=experimenter,
                             overrides=overrides, group=group, timeout_s=args.timeout,
                             force=args.force, grid=point))
    names = [s.name for s in specs]
    if len(set(names)) != len(names):
        parser.error('two runs would share a folder; give each condition or group once.')
    taken = [str(Path(s.out) / s.name) for s in specs if (Path(s.out) / s.name).exists()]
    if taken and not args.force:  # before any run: a set must not stop half-way for this
        more = f' (and {len(taken) - 1} more)' if len(taken) > 1 else ''
        parser.error(f'{taken[0]} already exists{more}; remove it, choose another --out, or '
                     'pass --force to replace it.')
    return specs


def make_parser() -> argparse.ArgumentParser:
    """Return the command line of ``neony_launch`` (tests build run specs from it)."""
    parser = argparse.ArgumentParser(prog='neony_launch', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--protocol', default=None,
                        help='run experiments: robot (paper Sec. V) or infant (Sec. II)')
    parser.add_argument('--condition', action='append',
                        help='no_elation, elation or dynamic; repeat for several')
    parser.add_argument('--group', action='append',
                        help='infant protocol: the simulated group; repeat for several')
    parser.add_argument('--seeds', type=int, default=1, help='seeds per condition (default 1)')
    parser.add_argument('--seed0', type=int, default=0, help='first seed (default 0)')
    parser.add_argument('--epochs', type=int, default=None,
                        help='epochs per run (default: 100 robot, 3 infant)')
    parser.add_argument('--trials-per-epoch', type=int, default=None,
                        help="trials per epoch (default: the experimenter's)")
    parser.add_argument('--onset-epoch', type=int, default=None, help='walking onset epoch')
    parser.add_argument('--elation-from-epoch', type=int, default=None,
                        help='condition elation: ignore failures from this epoch on')
    parser.add_argument('--set', action='append', metavar='NODE.PARAM=VALUE',
                        help='override a parameter of one node in every run')
    parser.add_argument('--sweep', action='append', metavar='NODE.PARAM=V1,V2,...',
                        help='run every condition and seed at each of these values; repeat '
                             'for a grid (the product)')
    parser.add_argument('--jobs', type=int, default=1,
                        help="runs at once (default 1; --engine ray: the local instance's "
                             'CPUs)')
    parser.add_argument('--engine', default='local',
                        help="local (a process pool, default) or ray (Ray tasks; pip install "
                             "'.[ray]')")
    parser.add_argument('--ray-address', default=None, metavar='ADDR',
                        help='--engine ray: the Ray cluster to use (default: start a local '
                             'instance on loopback)')
    parser.add_argument('--out', type=Path, default=None,
                        help='folder of the run folders and the report (default runs); '
                             '--trials mode: record the trials into OUT/trials-seed<k>/bag')
    parser.add_argument('--force', action='store_true', help='replace existing run folders')
    parser.add_argument('--no-record', action='store_true', help='do not start the recorder')
    parser.add_argument('--no-report', action='store_true', help='do not write the report')
    parser.add_argument('--params-file', type=Path, default=None,
                        help='ROS params file for every node (default: the shipped '
                             'config/neony.yaml)')
    parser.add_argument('--seed', type=int, default=None,
                        help='--trials mode: seed for every seeded node')
    parser.add_argument('--nodes', default=None,
                        help='--trials mode: comma-separated executables to start')
    parser.add_argument('--trials', type=int, default=0,
                        help='start the graph without the experimenter, run this many '
                             '/decision/act trials, then stop')
    parser.add_argument('--timeout', type=float, default=60.0,
                        help='seconds to wait for a node, a service or a trial (default 60)')
    return parser


def main(argv=None) -> int:
    """Console script ``neony_launch``."""
    parser = make_parser()
    args, extra = parser.parse_known_args(argv)
    apply_ros_defaults()
    # Ctrl-C and SIGTERM both stop the runs in order (a shell's '&' starts us with SIGINT
    # ignored: take it back, the launcher must be stoppable).
    signal.signal(signal.SIGINT, _interrupt)
    signal.signal(signal.SIGTERM, _interrupt)
    if args.params_file is not None and not args.params_file.is_file():
        parser.error(f'params file {args.params_file} does not exist.')
    if args.trials < 0:
        parser.error(f'--trials must be >= 0, got {args.trials}.')
    if args.protocol is None:
        wrong = _given(args, PROTOCOL_ONLY + ('sweep', 'ray_address')) + (
            ['--engine'] if args.engine != 'local' else [])
        if wrong:
            parser.error(f'{_belong(wrong)} to experiment runs (--protocol robot or '
                         'infant); the quick look (--trials) takes --seed and --nodes.')
        if not args.timeout > 0:
            parser.error(f'--timeout must be a positive number of seconds, got '
                         f'{args.timeout:g}.')
        if args.seed is not None and not 0 <= args.seed <= SEED_MAX:
            parser.error(f'--seed must be in [0, {SEED_MAX}], got {args.seed}.')
        return run_graph(args, extra, parser)
    if args.engine not in ENGINES:
        parser.error(f"--engine is '{args.engine}'; allowed: {', '.join(ENGINES)}.")
    if args.ray_address and args.engine != 'ray':
        parser.error('--ray-address belongs to --engine ray.')
    if args.engine == 'ray' and import_ray(local=args.ray_address is None) is None:
        parser.error(f'--engine ray needs Ray, which is not installed: {RAY_INSTALL}.')
    if extra:
        parser.error(f'unknown argument(s) {" ".join(extra)}; use --set NODE.PARAM=VALUE for '
                     'node parameters.')
    args.out = args.out or Path('runs')
    specs = build_specs(args, parser)
    caller = int(os.environ.get('ROS_DOMAIN_ID', '0') or 0)
    try:
        if args.engine == 'ray':  # a worker elsewhere has another working directory
            specs = [replace(s, out=str(Path(s.out).resolve()),
                             params_file=str(Path(s.params_file).resolve())) for s in specs]
            where = args.ray_address or f'a local Ray instance (127.0.0.1, {args.jobs} CPUs)'
            print(f'neony_launch: {len(specs)} run(s) as Ray tasks on {where}, each in a ROS '
                  'domain free on its host', flush=True)
        elif args.jobs == 1:
            specs = [_with_domain(s, caller) for s in specs]
            print(f'neony_launch: {len(specs)} run(s) in ROS_DOMAIN_ID={caller}, one at a time',
                  flush=True)
        else:
            domains = pick_domains(min(args.jobs, len(specs)), avoid=caller)
            print(f'neony_launch: {len(specs)} run(s), {args.jobs} at a time, in ROS domains '
                  f'{", ".join(map(str, domains))} (one each while it runs)', flush=True)
        for s in specs:
            where = f' (ROS_DOMAIN_ID={s.domain_id})' if s.domain_id is not None else ''
            print(f'neony_launch: {s.name} -> {Path(s.out) / s.name}{where}', flush=True)
        if args.engine == 'ray':
            code = run_ray(specs, args.jobs, args.ray_address)
        else:
            code = run_all(specs, args.jobs, domains if args.jobs > 1 else ())
    except RunFailed as exc:
        if not _interrupted_inside_rclpy():
            print(f'neony_launch: {exc}', file=sys.stderr)
            return 1
        return _say_interrupted(specs)
    except Exception:
        if not _interrupted_inside_rclpy():
            raise
        return _say_interrupted(specs)
    except KeyboardInterrupt:
        return _say_interrupted(specs)
    done = [Path(s.out) / s.name for s in specs if (Path(s.out) / s.name / 'summary.json')
            .exists()]
    if not args.no_report and not args.no_record and done:
        from neony_ros.report import write_report
        report_dir = Path(args.out) / 'report'
        try:
            written = write_report(done, report_dir)
            print(f'neony_launch: report: {report_dir} ({len(written)} files)', flush=True)
        except Exception as exc:
            print(f'neony_launch: the report failed: {exc}', file=sys.stderr)
            code = code or 1
    return code


#: The stop signals (Ctrl-C, SIGTERM) this launcher received.
STOP_SIGNALS: list = []


def _say_interrupted(specs) -> int:
    bags = _unfinished_bags(specs)
    print('neony_launch: interrupted (Ctrl-C): every node stopped'
          + (f'; bag(s) finalised at {", ".join(bags)}' if bags else '') + '.',
          file=sys.stderr, flush=True)
    return EXIT_INTERRUPTED


def _interrupt(signum, frame):
    STOP_SIGNALS.append(signum)
    raise KeyboardInterrupt(signal.Signals(signum).name)


def _interrupted_inside_rclpy() -> bool:
    """Whether an exception being handled is a stop signal that surfaced as another one.

    The KeyboardInterrupt of a signal can be raised while pybind11 converts an argument of an
    rclpy call, which turns it into "RuntimeError: Unable to convert call argument" (seen
    once in about 60 Ctrl-Cs of the quick look). After a stop signal, any exception is the
    stop.
    """
    return bool(STOP_SIGNALS)


def _with_domain(spec: RunSpec, domain: int) -> RunSpec:
    return RunSpec(**{**asdict(spec), 'domain_id': domain})


if __name__ == '__main__':
    raise SystemExit(main())
