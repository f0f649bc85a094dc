"""``--trials`` and supervision mode: start the graph without an experiment, drive trials."""

from dataclasses import dataclass
from pathlib import Path
import shutil
import signal
import sys
import tempfile
import time
from typing import Optional, Sequence

import psutil
import yaml

from neony_ros import names
from neony_ros.config.files import given, node_section, read_params_file
from neony_ros.config.registry import GRAPH, node_of, TRIAL_NEEDS, VIEWER
from neony_ros.launch.domains import domain_check
from neony_ros.launch.probe import probe
from neony_ros.launch.processes import (
    EXIT_INTERRUPTED,
    GRACE_S,
    installed_executables,
    INTERRUPT_GRACE_S,
    interrupted_inside_rclpy,
    Launcher,
)
from neony_ros.launch.run import recorder_listens
from neony_ros.launch.spec import nodes_up, viewer_line
from neony_ros.names import RECORDED_EVENTS
from neony_ros.params import UsageError
from neony_ros.paths import default_params_file
from neony_ros.ros.env import caller_domain, dds_scope


def quick_look_schedule(n: int, params: dict, seed: Optional[int]) -> tuple:
    """Return the first ``n`` trials of a young robot's protocol and the object's height.

    The object close or far, jittered, as the robot protocol places it before the onset
    (``experimenter`` parameters from the session's params: distances, switch probability,
    jitter, height), seeded by ``seed`` (default 0).
    """
    from neony_ros.model import protocol as proto
    from neony_ros.params import build

    own = {k: v for k, v in given(params, 'experimenter').items()
           if k in ('close_distance_m', 'far_distance_m', 'switch_probability', 'jitter_m',
                    'trials_per_epoch', 'object_height_m')}
    per = int(own.get('trials_per_epoch', 10))
    epochs = max(1, -(-n // per))
    config = build(proto.ExperimenterConfig, {**own, 'protocol': 'robot',
                                              'condition': 'no_elation', 'epochs': epochs,
                                              'onset_epoch': epochs, 'seed': seed or 0})
    return proto.robot_schedule(config)[:n], config.object_height_m


class Placer:
    """Puts the object where a trial wants it: ``/sim/reset``, then ``/object/place``.

    A placement is done once the decision node's ``/decision/inputs`` reports the placed
    distance (what the experimenter awaits too).
    """

    def __init__(self, node, spin_until, timeout_s: float, height_m: float):
        from std_srvs.srv import Trigger

        from neony_ros.physics.robot import Robot
        from neony_ros.ros import topics as ifc

        self.node, self.spin_until, self.timeout_s, self.height_m = node, spin_until, \
            timeout_s, height_m
        self.torso_xy = tuple(float(v) for v in Robot().torso_position()[:2])  # after a reset
        self.reset = node.create_client(Trigger, ifc.SIM_RESET.name)
        self.place_pub = ifc.advertise(node, ifc.OBJECT_PLACE)
        self.inputs = []
        ifc.subscribe(node, ifc.DECISION_INPUTS, lambda m: self.inputs.append(tuple(m.data)))

    def place(self, trial) -> Optional[str]:
        """Place the object for ``trial``; None when done, else why not (one sentence)."""
        from std_srvs.srv import Trigger

        from neony_ros.model.protocol import PLACED_MATCH_M
        from neony_ros.ros.messages import place_message

        if not self.spin_until(self.reset.service_is_ready, self.timeout_s):
            return f'/sim/reset did not appear within {self.timeout_s:g} s.'
        future = self.reset.call_async(Trigger.Request())
        if not self.spin_until(future.done, self.timeout_s) or not future.result().success:
            return f'/sim/reset failed before trial {trial.index}.'
        x0, y0 = self.torso_xy
        msg = place_message(x0 + trial.dx_m, y0 + trial.dy_m, self.height_m)
        target, seen = trial.placed_distance_m, len(self.inputs)
        deadline = time.monotonic() + self.timeout_s
        while time.monotonic() < deadline:
            if self.place_pub.get_subscription_count() > 0:
                self.place_pub.publish(msg)
            if self.spin_until(lambda: any(abs(i[0] - target) <= PLACED_MATCH_M
                                           for i in self.inputs[seen:]), 1.0):
                return None
        return (f'the decision node did not report the object at {target:.3f} m within '
                f'{self.timeout_s:g} s.')


def run_trials(n: int, timeout_s: float, launcher: Launcher, recorded: bool = False,
               params: Optional[dict] = None, seed: Optional[int] = None,
               place: bool = True) -> int:
    """Run n decision trials (``/decision/act``); print each and a summary; an exit code.

    ``place``: before each trial the object is placed as the young robot's protocol places it
    (:func:`quick_look_schedule`: close or far, so successes and failures both show); without
    it the object stays where the sim put it.
    """
    with probe('neony_launch') as p:
        return _trials(n, timeout_s, launcher, recorded, p, params or {}, seed, place)


def _trials(n: int, timeout_s: float, launcher: Launcher, recorded: bool, p, params: dict,
            seed: Optional[int], place: bool) -> int:
    from std_srvs.srv import Trigger

    from neony_ros.ros import topics as ifc

    node = p.node
    states = []  # /affect/state, as {field: value}
    ifc.subscribe_in_order(node, ifc.AFFECT_STATE,
                           lambda m: states.append(dict(zip(names.AFFECT_STATE_FIELDS, m.data))),
                           depth=1000)
    client = node.create_client(Trigger, ifc.DECISION_ACT.name)

    def spin_until(done, limit_s):
        return p.spin_until(done, limit_s, stop=launcher.failed)

    schedule, height = quick_look_schedule(n, params, seed) if place else ([], 0.0)
    placer = Placer(node, spin_until, timeout_s, height) if place else None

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
        why = placer.place(schedule[k - 1]) if placer is not None else None
        if why is not None:
            if not launcher.failed():
                print(f'neony_launch: {why}', file=sys.stderr)
            return 1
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
        where = f'{schedule[k - 1].label:<5s} ' if placer is not None else ''
        print(f'trial {k:3d}: {where}{r.message:<6s} -> {result:<11s}  frustration {f:.3f}'
              f'{"  elated" if elated else ""}', flush=True)
    print(f'{n} trials: {successes} successes; choices {counts}')
    return 0


def wait_for_nodes(names: Sequence[str], timeout_s: float, launcher: Launcher,
                   quiet: bool = False) -> int:
    """Wait until the started nodes are visible on the graph; return an exit code."""
    with probe('neony_launch') as p:
        if p.spin_until(lambda: not launcher.failed() and set(names) <= nodes_up(p.node),
                        timeout_s, period_s=0.1, stop=launcher.failed):
            if not quiet:
                print(f'neony_launch: up: {", ".join(sorted(names))}', flush=True)
            return 0
        if not launcher.failed():
            print(f'neony_launch: not up within {timeout_s:g} s: '
                  f'{", ".join(sorted(set(names) - nodes_up(p.node)))}',
                  file=sys.stderr)
        return 1


def listening(proc, timeout_s: float, period_s: float = 0.05) -> bool:
    """Wait until the process ``proc`` listens on a TCP port; False if it exits first.

    The viewer is on the graph a moment before it binds its port: a port in use makes it
    exit 2 only then, so being on the graph does not mean it serves (or the quick look goes
    on and a port in use ends it with exit 1, not 2).
    """
    deadline = time.monotonic() + timeout_s
    while proc.poll() is None and time.monotonic() < deadline:
        try:
            if any(c.status == psutil.CONN_LISTEN
                   for c in psutil.Process(proc.pid).net_connections('tcp')):
                return True
        except psutil.Error:
            pass  # gone meanwhile: poll() says so
        time.sleep(period_s)  # another process's sockets: nothing to await
    return False


def say_failed(launcher: Launcher, what: str = '') -> None:
    """Print why the graph stopped: the first node that exited, then what each exited one said.

    In ``--trials`` mode a node's output goes to its log; its last lines are what the user
    needs (its one sentence).
    """
    print(f'neony_launch: {launcher.failed() or what}', file=sys.stderr)
    for exe, proc in launcher.procs.items():
        tail = launcher.log_tail(exe) if proc.poll() is not None else ''
        if tail:
            print(tail, file=sys.stderr)


@dataclass
class Session:
    """What a quick look runs: its nodes, its params file and where it records and logs."""

    wanted: list
    installed: set
    params: dict
    run_params: Path
    domain: int
    bag_dir: Optional[Path] = None
    log_dir: Optional[Path] = None
    scratch: object = None  # a TemporaryDirectory kept for the session's life
    temporary_logs: bool = False  # log_dir is a temporary folder: removed unless the look fails

    def clean_up(self, failed: bool) -> None:
        """Remove the session's temporary folders; keep its logs if it failed, and say where."""
        if self.scratch is not None:
            self.scratch.cleanup()
        if self.temporary_logs and self.log_dir is not None:
            if failed:
                print(f"neony_launch: the nodes' logs are kept in {self.log_dir}",
                      file=sys.stderr)
            else:
                shutil.rmtree(self.log_dir, ignore_errors=True)


def _wanted_nodes(args, installed: set) -> list:
    """Return the executables the quick look starts; UsageError for a name not a node."""
    known = [n.executable for n in GRAPH]
    default = [exe for exe in known if exe != 'experimenter_node' or not args.trials]
    wanted = default if args.nodes is None else [n.strip() for n in args.nodes.split(',')]
    unknown = [n for n in wanted if n not in known]
    if unknown:
        raise UsageError(f'unknown node executable(s) {", ".join(unknown)}; known: '
                         f'{", ".join(known)}.')
    if args.no_record or args.out is None:  # a quick look records only when asked where to
        wanted = [exe for exe in wanted if exe != 'recorder_node']
    return wanted


def plan_session(args, overrides=None) -> Session:
    """Decide the session's nodes and write its params file; UsageError on a bad request.

    ``overrides`` (``--set``, checked): ``{node: {param: value}}`` written into the session's
    params file over the base one.
    """
    params_file = args.params_file or default_params_file()
    installed = installed_executables()
    wanted = _wanted_nodes(args, installed)
    missing = [exe for exe in wanted if exe not in installed]
    if missing:
        print('neony_launch: not there yet (not part of this build): '
              + ', '.join(missing), flush=True)
    params = read_params_file(params_file)
    for node, values in (overrides or {}).items():
        node_section(params, node).update(values)
    if args.view:  # the viewer follows sim time as the other nodes do
        node_section(params, 'viewer')['use_sim_time'] = True
    session = Session(wanted, installed, params, Path(params_file),
                      caller_domain())
    folder = None
    if 'recorder_node' in wanted and 'recorder_node' in installed:
        folder = Path(args.out) / f'trials-seed{args.seed if args.seed is not None else 0}'
        if folder.exists() and not args.force:
            raise UsageError(f'{folder} already exists; remove it or pass --force.')
        shutil.rmtree(folder, ignore_errors=True)
        folder.mkdir(parents=True)
        session.bag_dir = folder / 'bag'
        node_section(params, 'recorder')['output'] = str(session.bag_dir)
        session.run_params = folder / 'params.yaml'
    elif overrides or args.view:  # the session's own params file, gone with the session
        session.scratch = tempfile.TemporaryDirectory(prefix='neony_launch-')
        session.run_params = Path(session.scratch.name) / 'params.yaml'
    if session.run_params != Path(params_file):
        session.run_params.write_text(yaml.safe_dump(params, sort_keys=False))
    if args.trials:  # the nodes' own lines (their counts among them) go to logs, not the terminal
        session.temporary_logs = folder is None
        session.log_dir = (folder / 'logs' if folder is not None else
                           Path(tempfile.mkdtemp(prefix='neony-trials-logs-')))
    return session


def _start(session: Session, launcher: Launcher, args) -> Optional[int]:
    """Start the recorder, the viewer, then the graph's nodes; an exit status if one failed."""
    if session.bag_dir is not None:  # first, and up, so that it hears the whole session
        launcher.start('recorder_node', 'recorder')
        if wait_for_nodes(['recorder'], args.timeout, launcher, quiet=True):
            say_failed(launcher, 'recorder_node not up in time.')
            return 1
    if args.view:  # next, so that a client sees the graph come up
        launcher.start(VIEWER.executable, VIEWER.name)
        if wait_for_nodes([VIEWER.name], args.timeout, launcher, quiet=True) or \
                not listening(launcher.procs[VIEWER.executable], args.timeout):
            say_failed(launcher, 'viewer_node not up in time.')
            return 2 if launcher.procs[VIEWER.executable].returncode == 2 else 1
        print(f'neony_launch: {viewer_line(session.params)}', flush=True)
    for n in GRAPH:
        if n.executable in session.wanted and n.executable in session.installed and \
                n.executable not in launcher.procs:
            launcher.start(n.executable, n.name, n.seeded)
    print(f'neony_launch: started {", ".join(launcher.procs) or "nothing"} '
          f'(ROS_DOMAIN_ID={session.domain}, {dds_scope()})', flush=True)
    if session.bag_dir is not None:
        print(f'neony_launch: recording to {session.bag_dir}', flush=True)
    if session.log_dir is not None:
        gone = ' (removed at the end unless the quick look fails)' if session.temporary_logs \
            else ''
        print(f'neony_launch: node logs in {session.log_dir}{gone}', flush=True)
    return None


def _supervise(launcher: Launcher, args, session_params: dict) -> int:
    """Run the trials (or supervise until the nodes exit); the session's exit status."""
    code = 0
    needed = [exe for exe in TRIAL_NEEDS if exe not in launcher.procs]
    if args.trials and needed:
        print(f'neony_launch: trials need {", ".join(needed)}, not there yet: checking '
              'that the started nodes come up, then stopping.', flush=True)
        code = wait_for_nodes([node_of(exe) for exe in launcher.procs], args.timeout, launcher)
    elif args.trials:
        code = run_trials(args.trials, args.timeout, launcher,
                          recorded='recorder_node' in launcher.procs, params=session_params,
                          seed=args.seed)
    else:
        while launcher.procs and not launcher.failed():
            time.sleep(0.2)  # idle supervision loop: nothing to await but child exits
    if launcher.failed():
        say_failed(launcher)
        code = code or 1
    return code


def run_graph(args, extra, overrides=None) -> int:
    """``--trials`` or supervision mode: start the installed nodes of the graph, no experiment.

    UsageError (one sentence) for a node that is not one or a folder that exists; the exit
    status otherwise. ``overrides`` as :func:`plan_session`.
    """
    busy = domain_check(caller_domain())
    if busy:
        print(f'neony_launch: {busy}', file=sys.stderr)
        return 2
    session = plan_session(args, overrides)
    code = None
    try:
        code = _run_session(session, args, extra)
        return code
    finally:  # a quick look without --out leaves nothing behind, but the logs of a failure
        session.clean_up(failed=code not in (0, EXIT_INTERRUPTED))


def _run_session(session: Session, args, extra) -> int:
    """Start the session's nodes, run its trials (or supervise), stop; the exit status."""
    launcher = Launcher(session.run_params, args.seed, extra, log_dir=session.log_dir)
    code, interrupted = 0, False
    try:
        code = _start(session, launcher, args)
        if code is not None:
            return code
        code = _supervise(launcher, args, session.params)
    except KeyboardInterrupt:
        interrupted = True
    except Exception:
        if not interrupted_inside_rclpy():
            raise
        interrupted = True
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        stop_code = launcher.stop(first=['recorder_node', VIEWER.executable], together=interrupted,
                                  grace_s=INTERRUPT_GRACE_S if interrupted else GRACE_S)
        code = code or stop_code
    if session.bag_dir is not None:
        print(f'neony_launch: the bag is at {session.bag_dir}', flush=True)
    if interrupted:
        print('neony_launch: interrupted (Ctrl-C): every node stopped.', file=sys.stderr)
        return EXIT_INTERRUPTED
    return code
