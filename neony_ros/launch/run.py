"""One run of the whole graph: start it, watch the experiment, summarise it (:func:`run_one`)."""

from dataclasses import asdict, dataclass, field
import json
from pathlib import Path
import shutil
import signal
import socket
import sys
import time
from typing import Callable, Optional, Sequence

import yaml

from neony_ros.config.files import given
from neony_ros.config.registry import GRAPH, GRAPH_NAMES, node_of, TRIAL_NEEDS, VIEWER
from neony_ros.launch.probe import probe
from neony_ros.launch.processes import (
    GRACE_S,
    how_it_ended,
    installed_executables,
    INTERRUPT_GRACE_S,
    interrupted_inside_rclpy,
    Launcher,
    on_stop_signal,
)
from neony_ros.launch.resume import bag_files
from neony_ros.launch.spec import (
    busy_sentence,
    DISCOVERY_S,
    DomainBusy,
    effective_params,
    graph_nodes,
    nodes_up,
    params_header,
    RunFailed,
    RunSpec,
    viewer_line,
)
from neony_ros.names import EXPERIMENT_TOPICS, RECORDED_EVENTS
from neony_ros.ros.env import apply_ros_defaults

RECORDER_SETTLE_S = 0.5  # after the last message, before the recorder is stopped
#: How long a kept probe waits for the run before it in the domain to leave the graph (s). A
#: stopped node deletes its participant, which the probe hears within milliseconds; a graph
#: still there after this is another program's.
LEAVE_S = 3.0


def run_one(spec: RunSpec, progress: Optional[Callable[[dict], None]] = None,
            watch=None, stopping: Optional[Callable[[], None]] = None) -> Path:
    """Run one (protocol, condition, seed) as a whole graph; return its folder.

    No state is shared with the caller: everything comes from ``spec`` and goes to the folder
    (and the optional ``progress`` callback, which gets a plain dict at each epoch's start;
    ``stopping()`` is called once the experiment is over and only the stop is left). Raises
    :class:`DomainBusy` when the domain already has nodes of the graph, :class:`RunFailed`
    naming the node when one dies, and lets KeyboardInterrupt through after the same ordered
    stop (the bag is finalised either way).

    ``watch``: a :class:`neony_ros.launch.probe.Probe` on the run's domain that the caller
    keeps for a run set (it is not closed). It has been discovering the domain since it was
    made, so a run it watched before needs no look at the domain of its own (1 s): the next
    waits only until the run before has left the graph.
    """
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
    # Until the run ends its summary says it has not: a run whose launcher is killed leaves
    # this one, which the report and --resume read as unfinished.
    write_summary(folder, {'run': spec.name, 'finished': False, 'ended': False,
                           'spec': asdict(spec)})
    domain = spec.domain
    installed = installed_executables()
    wanted = [n.executable for n in GRAPH if spec.record or n.executable != 'recorder_node'] + (
        [VIEWER.executable] if spec.view else [])
    missing = [exe for exe in wanted if exe not in installed]
    if missing:
        raise RunFailed(f'{", ".join(missing)} not installed (not part of this build): a run '
                        'needs the whole graph.')

    apply_ros_defaults()

    def session_on(p, kept):
        return RunSession(spec=spec, probe=p, folder=folder, params=params, domain=domain,
                          progress=progress, stopping=stopping, kept=kept,
                          launcher=Launcher(params_path, domain_id=domain,
                                            log_dir=folder / 'logs'))

    if watch is not None:
        if watch.domain_id != domain:
            raise RunFailed(f'{spec.name}: its watch is on ROS_DOMAIN_ID={watch.domain_id}, '
                            f'the run on {domain}.')
        _run(session_on(watch, kept=True))
        return folder
    with probe('neony_launch', domain) as p:
        _run(session_on(p, kept=False))
        return folder


@dataclass
class RunSession:
    """One run while it lasts: what it is, where it goes, its live record and its timings."""

    spec: RunSpec
    probe: object            # the launcher's own node (neony_ros.launch.probe.Probe)
    folder: Path
    params: dict             # the effective params the nodes read
    domain: int
    launcher: Launcher
    progress: Optional[Callable[[dict], None]] = None
    stopping: Optional[Callable[[], None]] = None  # called once the experiment is over
    kept: bool = False       # the probe is the caller's (a run set's): not closed at the end
    data: object = None      # RunData, the run's trials as this launcher hears them
    readers: dict = field(default_factory=dict)
    t0: float = field(default_factory=time.monotonic)
    t_experiment: Optional[float] = None  # the first trial (monotonic)
    t_done: Optional[float] = None        # /experiment/done (monotonic)
    last_event: float = field(default_factory=time.monotonic)
    first_trial: list = field(default_factory=list)
    ok: bool = False
    interrupted: bool = False

    @property
    def bag_dir(self) -> Path:
        """The run's bag folder."""
        return self.folder / 'bag'


def _watch(session: RunSession) -> None:
    """Subscribe the probe to the experiment's topics, feeding the session's RunData."""
    from neony_ros.analysis.runs import RunData
    from neony_ros.ros import topics as ifc

    spec = session.spec
    session.data = data = RunData(name=spec.name, seed=spec.seed)
    topics = (ifc.EXPERIMENT_EPOCH, ifc.EXPERIMENT_TRIAL, ifc.EXPERIMENT_DONE,
              ifc.EXPERIMENT_PROTOCOL, ifc.EXPERIMENT_CONDITION, ifc.CHOICE, ifc.OUTCOME,
              ifc.AFFECT_STATE, ifc.Q_VALUES, ifc.EXPERIMENT_REACH_RATES)

    def on(topic):
        def callback(msg):
            data.add(topic.name, msg, 0)
            session.last_event = time.monotonic()
            if topic is ifc.EXPERIMENT_TRIAL and not session.first_trial:
                session.first_trial.append(session.last_event)
            if topic is ifc.EXPERIMENT_EPOCH and session.progress is not None:
                session.progress({'run': spec.name, 'epoch': int(msg.data),
                                  'epochs': spec.epochs, 'domain': session.domain})
        return callback

    session.readers = {topic.name: ifc.subscribe_in_order(session.probe.node, topic, on(topic),
                                                          depth=10000) for topic in topics}


def _run(session: RunSession) -> None:
    """:func:`run_one` on the session's probe: start the graph, watch the experiment, summarise.

    The experiment's own wall time runs from its first trial (/experiment/trial) to
    /experiment/done. Before it is start-up (the processes, DDS discovery, the experimenter
    waiting for its services: summary.json's startup_s); the recorder's settling and the
    stops after it are not the experiment's either.
    """
    _watch(session)
    try:
        _start(session)
        session.last_event = time.monotonic()
        _await_done(session)
        session.ok = True
    except KeyboardInterrupt:
        session.interrupted = True
        raise
    except Exception:
        if not interrupted_inside_rclpy():
            raise
        session.interrupted = True
        raise KeyboardInterrupt from None
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C must not cut the stop
        try:
            _finish(session)
        finally:
            signal.signal(signal.SIGINT, on_stop_signal)


def _await_done(session: RunSession) -> None:
    """Spin until /experiment/done; RunFailed when a node dies or the experiment stalls."""
    spec, data, launcher = session.spec, session.data, session.launcher
    p, node, spin_until = session.probe, session.probe.node, session.probe.spin_until
    stall_s = max(spec.timeout_s, 300.0)
    while data.done_value is None:
        p.spin_once(timeout_sec=0.1)
        if session.t_experiment is None and data.trial_tags:
            session.t_experiment = time.monotonic()
        why = launcher.failed()
        if why:
            spin_until(lambda: data.done, 0.5)  # the experimenter may end just as it says
            if not data.done:
                dead = next(exe for exe, proc in launcher.procs.items()
                            if proc.poll() is not None)
                if spec.record and dead != 'recorder_node':  # its bag should say how far
                    spin_until(lambda: recorder_listens(node, EXPERIMENT_TOPICS), 2.0)
                tail = launcher.log_tail(dead)
                raise RunFailed(f'{spec.name}: {why} during epoch {data.epoch or 0} of '
                                f'{spec.epochs}' + (f'; its last output:\n{tail}'
                                                    if tail else '.'))
        if time.monotonic() - session.last_event > stall_s:
            raise RunFailed(f'{spec.name}: no experiment progress for {stall_s:g} s '
                            f'(epoch {data.epoch}).')
    session.t_done = time.monotonic()
    if session.stopping is not None:  # only the stop is left: a run set may start the next
        session.stopping()
    # /experiment/done can overtake the last trial's messages in the executor's queue:
    # take what is still pending until every topic agrees (bounded).
    spin_until(data.consistent, 2.0)
    if session.t_experiment is None and session.first_trial:  # its only trial came after done
        session.t_experiment = min(session.first_trial[0], session.t_done)
    if spec.record:  # a recorder starved by a busy machine may not have found them yet
        spin_until(lambda: recorder_listens(node, EXPERIMENT_TOPICS), 5.0)
    # The recorder is another reader of the same messages and has no acknowledgement to
    # await: it gets RECORDER_SETTLE_S to take the last ones (stopped at once, it can miss
    # the last /affect/state).
    spin_until(lambda: False, RECORDER_SETTLE_S)
    if not data.done:
        tail = launcher.log_tail('experimenter_node')
        raise RunFailed(f'{spec.name}: the experimenter stopped the run during epoch '
                        f'{data.epoch}' + (f'; its last output:\n{tail}' if tail else '.'))


def _finish(session: RunSession) -> None:
    """Stop the nodes, write summary.json; RunFailed when the recorder's bag is not final.

    A finished run stops node by node (its clean end: see Launcher.stop); an interrupted or
    failed one, after the recorder, all at once: being gone soon matters more then (node by
    node takes seconds, and over 5 s on a loaded machine).
    """
    spec, launcher, folder = session.spec, session.launcher, session.folder
    grace = INTERRUPT_GRACE_S if session.interrupted else GRACE_S
    code = launcher.stop(first=['recorder_node', VIEWER.executable], grace_s=grace,
                         together=session.interrupted or not session.ok)
    if session.kept:  # the probe stays for the set's next run in this domain
        for reader in session.readers.values():
            session.probe.node.destroy_subscription(reader)
        session.readers = {}
        session.probe.runs += 1
    else:
        session.probe.close()
    recorder = launcher.procs.get('recorder_node')
    unfinalised = session.ok and recorder is not None and recorder.returncode not in (
        0, -signal.SIGINT, -signal.SIGTERM) and not _bag_is_final(session.bag_dir)
    if unfinalised:  # the summary must not say finished (--resume keeps finished runs)
        session.ok = False
    _write_summary(session)
    if unfinalised:
        raise RunFailed(f'{spec.name}: the recorder did not stop cleanly ('
                        f'{how_it_ended(recorder.returncode)}): its bag is not finalised.')
    if session.ok and code:  # the data is complete: say so, do not fail the run
        print(f'neony_launch: {spec.name}: a node did not stop cleanly (exit code '
              f'{code}; its log in {folder / "logs"} says why); the run and its bag '
              'are complete.', file=sys.stderr)


def _start(session: RunSession) -> None:
    """Start the graph, check it is ready, then release the experimenter.

    Every process, the experimenter's too, starts at once behind a gate
    (``Launcher.start(gated=True)``): it imports while this looks whether the domain is taken
    (most of a node's start-up CPU, overlapped with that second), and joins the graph only
    when released. The recorder, the viewer and the five nodes a trial needs are released
    together (their start-up is CPU-bound: in a fixed order each waited for the one before);
    what they publish before the recorder subscribes is latched or a trace (transient-local:
    a late reader still gets it) or a stream (``/clock``, ``/joint_states``), never an event
    of the experiment. The experimenter is released once the recorder has subscribed to
    every topic the graph publishes and this launcher's readers are matched: its own start-up
    is the time the publishers need to match the recorder's new readers (a publisher
    delivers only to readers it has matched: released together with the rest, the
    experimenter's first trials can reach no recorder). Its first trial waits for this
    launcher's and the recorder's readers of ``/experiment/trial`` (``trial_subscribers``).
    RunFailed (DomainBusy) when the domain is taken, a node dies or does not come up.
    """
    from neony_ros.ros import topics as ifc

    spec, launcher, readers = session.spec, session.launcher, session.readers
    params, domain = session.params, session.domain
    node, spin_until = session.probe.node, session.probe.spin_until
    everything = ((['recorder_node'] if spec.record else [])
                  + ([VIEWER.executable] if spec.view else []) + list(TRIAL_NEEDS))
    # Every process starts now, behind a gate: it imports (most of its start-up CPU) while
    # this looks whether the domain is taken, and joins the graph only when released.
    _start_gated(launcher, everything + ['experimenter_node'], spec.compose)
    seen = _nodes_already_there(session.probe)
    if seen:
        raise DomainBusy(busy_sentence(domain, seen), seen)
    launcher.release(everything)
    _wait_up(launcher, everything, node, spin_until, spec.timeout_s)
    if spec.view:
        print(f'neony_launch: {spec.name}: {viewer_line(params)}', flush=True)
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
    # not at all (the run's first choice would be counted in a later epoch, or not at all).
    running = (ifc.CHOICE, ifc.OUTCOME, ifc.AFFECT_STATE, ifc.Q_VALUES)
    if not spin_until(lambda: launcher.failed() or all(
            readers[t.name].get_publisher_count() > 0 for t in running), spec.timeout_s):
        _raise_if_a_node_died(launcher, 'at start-up')
        late = [t.name for t in running if not readers[t.name].get_publisher_count()]
        raise RunFailed(f'neony_launch did not match the publishers of {", ".join(late)} '
                        f'within {spec.timeout_s:g} s.')
    launcher.release(['experimenter_node'])
    _wait_up(launcher, ['experimenter_node'], node, spin_until, spec.timeout_s)


def _nodes_already_there(p) -> list:
    """Return the graph's nodes on the probe's domain before this run's join it ([]: free).

    Discovery has no "done" event: a probe looks for :data:`DISCOVERY_S` from when it was made
    (the gated processes import meanwhile). A probe that watched a run before has looked
    already; that run's nodes may still be leaving, for at most :data:`LEAVE_S`.
    """
    look = DISCOVERY_S - p.looked_s()
    seen = p.spin_until(lambda: graph_nodes(p.node), look) if look > 0 else graph_nodes(p.node)
    if seen and p.runs:
        if p.spin_until(lambda: not graph_nodes(p.node), LEAVE_S):
            return []
        seen = graph_nodes(p.node)
    return seen


def _write_summary(session: RunSession) -> None:
    """Write the run's summary.json: its identity, timings, CPU per node and the bag's facts."""
    spec, bag_dir = session.spec, session.bag_dir
    wall_s = time.monotonic() - session.t0
    t_experiment = session.t_experiment
    experiment_s = (None if t_experiment is None else
                    (session.t_done or time.monotonic()) - t_experiment)
    summary = session.data.summary()
    summary.update(run=spec.name, protocol=spec.protocol, condition=spec.condition,
                   group=spec.group, seed=spec.seed, domain_id=session.domain,
                   grid=spec.grid, host=socket.gethostname(),
                   wall_time_s=round(wall_s, 3), finished=session.ok, ended=True,
                   experiment_wall_time_s=experiment_s and round(experiment_s, 3),
                   startup_s=t_experiment and round(t_experiment - session.t0, 3),
                   bag=str(bag_dir) if spec.record else None, spec=asdict(spec),
                   cpu_s=session.launcher.cpu_s)
    if spec.record and bag_dir.exists():
        summary.update(_bag_facts(bag_dir))
        # What --resume checks the bag against: a finished run is kept only with this bag.
        summary['bag_files'] = bag_files(bag_dir)
    if summary.get('sim_time_s') and experiment_s:  # sim time per wall second
        summary['real_time_factor'] = round(summary['sim_time_s'] / experiment_s, 3)
    write_summary(session.folder, summary)


def write_summary(folder: Path, summary: dict) -> None:
    """Write a run's summary.json whole or not at all.

    A launcher killed meanwhile leaves none, never half of one.
    """
    path = folder / 'summary.json'
    part = path.with_name(path.name + '.part')
    part.write_text(json.dumps(summary, indent=1) + '\n')
    part.replace(path)


def to_record(node, params: dict) -> list:
    """Return the topics the recorder must have subscribed to before the experiment starts.

    Every topic the running nodes of the graph publish and the run's recorder is set to
    record (its ``topics`` and ``exclude``), and the trial events. A subscription on the graph
    shows the recorder has discovered the publishers' endpoints; before that, what a volatile
    publisher sends is lost to the bag (on a loaded machine, every trajectory, reward and
    transition of a short run's walking node).
    """
    import re

    from neony_ros.ros.bag_qos import selects

    rec = given(params, 'recorder')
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
    time (a timeout sentence would name the wrong cause and a time limit not reached).
    """
    why = launcher.failed()
    if why:
        dead = next(exe for exe, proc in launcher.procs.items()
                                if proc.poll() is not None)
        tail = launcher.log_tail(dead)
        raise RunFailed(f'{why} {when}' + (f'; its last output:\n{tail}' if tail else '.'))


def _start_gated(launcher, exes, compose: bool = False) -> None:
    """Start the node processes behind their gate (``Launcher.start(gated=True)``).

    ``compose``: one process hosts them all (``Launcher.start_container``), released by the
    same steps.
    """
    nodes = [(n.executable, n.name, n.seeded) for n in GRAPH + (VIEWER,) if n.executable in exes]
    if compose:
        launcher.start_container(nodes, gated=True)
        return
    for exe, name, seeded in nodes:
        launcher.start(exe, name, gated=True)


def _wait_up(launcher, exes, node, spin_until, timeout_s) -> None:
    """Wait until each released node is visible on the graph; RunFailed if one is not."""
    names = {node_of(exe) for exe in exes}
    up = spin_until(lambda: launcher.failed() or names <= nodes_up(node), timeout_s)
    _raise_if_a_node_died(launcher, 'at start-up')
    if not up:
        raise RunFailed(f'node(s) {", ".join(sorted(names - nodes_up(node)))} not up '
                        f'within {timeout_s:g} s.')



def _bag_facts(bag_dir: Path) -> dict:
    """Read the run's bag once: write its run.json beside it; return its facts (summary.json).

    Sim time and completeness; the record lets the report skip the bag
    (:func:`neony_ros.analysis.runs.write_run_record`).
    """
    try:
        from neony_ros.analysis.runs import write_run_record
        return write_run_record(bag_dir.parent)
    except Exception as exc:  # a bag that cannot be read is reported, not fatal for the run
        return {'bag_error': str(exc)}


def _bag_is_final(bag_dir: Path) -> bool:
    """Whether the bag was finished (every file summarised, metadata.yaml written).

    A recorder process can exit 1 after finishing its bag: its DDS teardown, bounded by
    ``TEARDOWN_S``, ran out on a loaded machine (docs/known-issues.md). Such a run and its
    bag are complete; only an unfinished bag fails the run.
    """
    from neony_ros.bag.reader import BagError, BagReader
    try:
        return bool(BagReader(bag_dir).complete)
    except (BagError, OSError, ValueError):
        return False


def say_bag(spec: RunSpec) -> None:
    bag = Path(spec.out) / spec.name / 'bag'
    if spec.record and bag.exists():
        print(f'neony_launch: the bag of {spec.name} is at {bag}', file=sys.stderr, flush=True)


def exit_status(failures) -> int:
    """Return the exit code of a run set: 1 when a run failed."""
    return 1 if failures else 0
