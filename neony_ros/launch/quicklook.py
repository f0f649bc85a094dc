"""``--trials`` and supervision mode: start the graph without an experiment, drive trials."""

import os
from pathlib import Path
import shutil
import signal
import sys
import tempfile
import time
from typing import Sequence

import psutil
import yaml

from neony_ros.launch.domains import domain_check
from neony_ros.launch.probe import probe
from neony_ros.launch.processes import (
    _interrupted_inside_rclpy,
    EXIT_INTERRUPTED,
    GRACE_S,
    installed_executables,
    INTERRUPT_GRACE_S,
    Launcher,
)
from neony_ros.launch.run import recorder_listens
from neony_ros.launch.spec import nodes_up, read_params_file, TRIAL_NEEDS, viewer_line
from neony_ros.names import EXE_NODES, GRAPH, RECORDED_EVENTS, VIEWER
from neony_ros.paths import default_params_file
from neony_ros.rosenv import dds_scope


def run_trials(n: int, timeout_s: float, launcher: Launcher, recorded: bool = False) -> int:
    """Call ``/decision/act`` n times; print each trial and a summary. Return an exit code."""
    with probe('neony_launch') as p:
        return _trials(n, timeout_s, launcher, recorded, p)


def _trials(n: int, timeout_s: float, launcher: Launcher, recorded: bool, p) -> int:
    from std_srvs.srv import Trigger

    from neony_ros import interfaces as ifc

    node = p.node
    states = []  # /affect/state, as {field: value}
    ifc.subscribe_in_order(node, ifc.AFFECT_STATE,
                           lambda m: states.append(dict(zip(ifc.AFFECT_STATE_FIELDS, m.data))),
                           depth=1000)
    client = node.create_client(Trigger, ifc.DECISION_ACT.name)

    def spin_until(done, limit_s):
        return p.spin_until(done, limit_s, stop=launcher.failed)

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
    exit 2 only then (seen under load: the quick look went on and ended with exit 1).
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


def run_graph(args, extra, parser, overrides=None) -> int:
    """``--trials`` or supervision mode: start the installed nodes of the graph, no experiment.

    ``overrides`` (``--set``, checked): ``{node: {param: value}}`` written into the session's
    params file over the base one.
    """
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
    params = read_params_file(params_file)
    for node, values in (overrides or {}).items():
        params.setdefault(node, {}).setdefault('ros__parameters', {}).update(values)
    if args.view:  # the viewer follows sim time as the other nodes do
        params.setdefault('viewer', {}).setdefault('ros__parameters', {})['use_sim_time'] = True
    if 'recorder_node' in wanted and 'recorder_node' in installed:
        folder = Path(args.out) / f'trials-seed{args.seed if args.seed is not None else 0}'
        if folder.exists() and not args.force:
            parser.error(f'{folder} already exists; remove it or pass --force.')
        shutil.rmtree(folder, ignore_errors=True)
        folder.mkdir(parents=True)
        bag_dir = folder / 'bag'
        params.setdefault('recorder', {}).setdefault('ros__parameters', {})['output'] = \
            str(bag_dir)
        run_params = folder / 'params.yaml'
        run_params.write_text(yaml.safe_dump(params, sort_keys=False))
    elif overrides or args.view:  # the session's own params file, gone with the session
        scratch = tempfile.TemporaryDirectory(prefix='neony_launch-')
        run_params = Path(scratch.name) / 'params.yaml'
        run_params.write_text(yaml.safe_dump(params, sort_keys=False))
    log_dir = None
    if args.trials:  # the nodes' own lines (their counts among them) go to logs, not the terminal
        log_dir = (folder / 'logs' if bag_dir is not None else
                   Path(tempfile.mkdtemp(prefix='neony-trials-logs-')))
    launcher = Launcher(run_params, args.seed, extra, log_dir=log_dir)
    code = 0
    interrupted = False
    try:
        if bag_dir is not None:  # first, and up, so that it hears the whole session
            launcher.start('recorder_node', 'recorder')
            if wait_for_nodes(['recorder'], args.timeout, launcher, quiet=True):
                say_failed(launcher, 'recorder_node not up in time.')
                return 1
        if args.view:  # next, so that a client sees the graph come up
            launcher.start(VIEWER[0], VIEWER[1])
            if wait_for_nodes([VIEWER[1]], args.timeout, launcher, quiet=True) or \
                    not listening(launcher.procs[VIEWER[0]], args.timeout):
                say_failed(launcher, 'viewer_node not up in time.')
                return 2 if launcher.procs[VIEWER[0]].returncode == 2 else 1
            print(f'neony_launch: {viewer_line(params)}', flush=True)
        for exe, node, seeded, _ in GRAPH:
            if exe in wanted and exe in installed and exe not in launcher.procs:
                launcher.start(exe, node, seeded)
        print(f'neony_launch: started {", ".join(launcher.procs) or "nothing"} '
              f'(ROS_DOMAIN_ID={domain}, '
              f'{dds_scope()})', flush=True)
        if bag_dir is not None:
            print(f'neony_launch: recording to {bag_dir}', flush=True)
        if log_dir is not None:
            print(f'neony_launch: node logs in {log_dir}', flush=True)
        needed = [exe for exe in TRIAL_NEEDS if exe not in launcher.procs]
        if args.trials and needed:
            print(f'neony_launch: trials need {", ".join(needed)}, not there yet: checking '
                  'that the started nodes come up, then stopping.', flush=True)
            code = wait_for_nodes([EXE_NODES[exe] for exe in launcher.procs], args.timeout,
                                  launcher)
        elif args.trials:
            code = run_trials(args.trials, args.timeout, launcher,
                              recorded='recorder_node' in launcher.procs)
        else:
            while launcher.procs and not launcher.failed():
                time.sleep(0.2)  # idle supervision loop: nothing to await but child exits
        if launcher.failed():
            say_failed(launcher)
            code = code or 1
    except KeyboardInterrupt:
        interrupted = True
    except Exception:
        if not _interrupted_inside_rclpy():
            raise
        interrupted = True
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        stop_code = launcher.stop(first=['recorder_node', VIEWER[0]], together=interrupted,
                                  grace_s=INTERRUPT_GRACE_S if interrupted else GRACE_S)
        code = code or stop_code
    if bag_dir is not None:
        print(f'neony_launch: the bag is at {bag_dir}', flush=True)
    if interrupted:
        print('neony_launch: interrupted (Ctrl-C): every node stopped.', file=sys.stderr)
        return EXIT_INTERRUPTED
    return code
