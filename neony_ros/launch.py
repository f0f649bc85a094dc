"""neony_launch: start the node graph from Python (no ``launch``/``ros2`` CLI needed).

Each node runs as its own process, from its executable, with the shared params file; the
launcher keeps DDS on loopback unless the caller chose otherwise, stops every node with Ctrl-C
(SIGINT, then SIGKILL after a grace period) and exits non-zero when a node fails. With
``--trials N`` it then drives N decision trials and prints what happened.
"""

import argparse
from importlib import metadata
import os
from pathlib import Path
import signal
import subprocess
import sys
import time
from typing import Optional, Sequence

from neony_ros.paths import default_params_file
from neony_ros.rosenv import apply_ros_defaults

# (executable, node name, seeded, what it is) in start order; the names are public.
GRAPH = (
    ('sim_node', 'sim', True, 'MuJoCo physics, sim time, the object'),
    ('reaching_node', 'reaching', False, 'the predefined arm reach'),
    ('walking_node', 'walking', True, 'the walking Q-module'),
    ('affect_node', 'affect', False, 'frustration, elation, sense of control'),
    ('decision_node', 'decision', True, 'the decision Q-module'),
    ('experimenter_node', 'experimenter', True, "the paper's protocols"),
    ('recorder_node', 'recorder', False, 'the MCAP bag of the run'),
)
GRACE_S = 10.0
# A decision trial needs the object's distance (sim) and the modules it calls.
TRIAL_NEEDS = ('sim_node', 'reaching_node', 'walking_node', 'affect_node', 'decision_node')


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


class Launcher:
    """Start, watch and stop the node processes."""

    def __init__(self, params_file: Path, seed: Optional[int], extra_args: Sequence[str] = ()):
        self.params_file = params_file
        self.seed = seed
        self.extra_args = list(extra_args)
        self.procs = {}

    def start(self, exe: str, node: str, seeded: bool) -> None:
        """Start one node from its executable with the params file (and the seed)."""
        argv = [executable_path(exe), '--ros-args', '--params-file', str(self.params_file)]
        if seeded and self.seed is not None:
            argv += ['-p', f'{node}:seed:={self.seed}']
        argv += self.extra_args
        self.procs[exe] = subprocess.Popen(argv)

    def failed(self) -> Optional[str]:
        """Return a sentence for the first node that has exited, if any."""
        for exe, proc in self.procs.items():
            if proc.poll() is not None:
                return f'{exe} exited with code {proc.returncode}.'
        return None

    def stop(self) -> int:
        """Ctrl-C every node (reverse start order); return the worst exit code."""
        worst = 0
        for proc in reversed(list(self.procs.values())):
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        deadline = time.monotonic() + GRACE_S
        for exe, proc in reversed(list(self.procs.items())):
            try:
                proc.wait(timeout=max(deadline - time.monotonic(), 0.1))
            except subprocess.TimeoutExpired:
                print(f'neony_launch: {exe} ignored Ctrl-C for {GRACE_S:g} s; killing it.',
                      file=sys.stderr)
                proc.kill()
                proc.wait()
            code = proc.returncode
            if code not in (0, -signal.SIGINT):
                worst = worst or code
        return worst


def wait_for_services(names: Sequence[str], timeout_s: float) -> int:
    """Wait until the started nodes' parameter services are visible; return an exit code."""
    import rclpy

    rclpy.init()
    node = rclpy.create_node('neony_launch')
    try:
        deadline = time.monotonic() + timeout_s
        wanted = {f'/{name}/get_parameters' for name in names}
        while time.monotonic() < deadline:
            up = {name for name, _ in node.get_service_names_and_types()}
            if wanted <= up:
                print(f'neony_launch: up: {", ".join(sorted(w.split("/")[1] for w in wanted))}',
                      flush=True)
                return 0
            rclpy.spin_once(node, timeout_sec=0.1)
        print(f'neony_launch: not up within {timeout_s:g} s: '
              f'{", ".join(sorted(wanted - up))}', file=sys.stderr)
        return 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def run_trials(n: int, timeout_s: float) -> int:
    """Call ``/decision/act`` n times; print each trial and a summary. Return an exit code."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_srvs.srv import Trigger

    from neony_ros import interfaces as ifc

    rclpy.init()
    node = rclpy.create_node('neony_launch')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    states = []  # /affect/state, as {field: value}
    ifc.subscribe(node, ifc.AFFECT_STATE,
                  lambda m: states.append(dict(zip(ifc.AFFECT_STATE_FIELDS, m.data))))
    client = node.create_client(Trigger, ifc.DECISION_ACT.name)

    def spin_until(done, limit_s):
        deadline = time.monotonic() + limit_s
        while not done() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        return done()

    try:
        if not spin_until(client.service_is_ready, timeout_s):
            print(f'neony_launch: {ifc.DECISION_ACT.name} did not appear within '
                  f'{timeout_s:g} s.', file=sys.stderr)
            return 1
        counts, successes = {}, 0
        for k in range(1, n + 1):
            future = client.call_async(Trigger.Request())
            if not spin_until(future.done, timeout_s):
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
        rclpy.try_shutdown()


def main(argv=None) -> int:
    """Console script ``neony_launch``."""
    parser = argparse.ArgumentParser(prog='neony_launch', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--params-file', type=Path, default=None,
                        help='ROS params file for every node (default: the shipped '
                             'config/neony.yaml)')
    parser.add_argument('--seed', type=int, default=None,
                        help='seed for every seeded node (overrides the params file)')
    parser.add_argument('--nodes', default=None,
                        help='comma-separated executables to start (default: all installed)')
    parser.add_argument('--trials', type=int, default=0,
                        help='after start-up, run this many /decision/act trials, then stop')
    parser.add_argument('--timeout', type=float, default=60.0,
                        help='seconds to wait for a service or a trial (default 60)')
    args, extra = parser.parse_known_args(argv)
    apply_ros_defaults()
    params_file = args.params_file or default_params_file()
    if not params_file.is_file():
        parser.error(f'params file {params_file} does not exist.')
    if args.trials < 0:
        parser.error(f'--trials must be >= 0, got {args.trials}.')
    installed = installed_executables()
    known = [exe for exe, *_ in GRAPH]
    wanted = known if args.nodes is None else [n.strip() for n in args.nodes.split(',')]
    unknown = [n for n in wanted if n not in known]
    if unknown:
        parser.error(f'unknown node executable(s) {", ".join(unknown)}; known: '
                     f'{", ".join(known)}.')
    missing = [exe for exe in wanted if exe not in installed]
    if missing:
        print('neony_launch: not there yet (not part of this build): '
              + ', '.join(missing), flush=True)
    launcher = Launcher(params_file, args.seed, extra)
    code = 0
    try:
        for exe, node, seeded, _ in GRAPH:
            if exe in wanted and exe in installed:
                launcher.start(exe, node, seeded)
        print(f'neony_launch: started {", ".join(launcher.procs) or "nothing"} '
              f'(ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID", "0")}, '
              f'discovery {os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"]})', flush=True)
        needed = [exe for exe in TRIAL_NEEDS if exe not in launcher.procs]
        if args.trials and needed:
            print(f'neony_launch: trials need {", ".join(needed)}, not there yet: checking '
                  'that the started nodes come up, then stopping.', flush=True)
            code = wait_for_services([node for exe, node, *_ in GRAPH if exe in launcher.procs],
                                     args.timeout)
        elif args.trials:
            code = run_trials(args.trials, args.timeout)
        else:
            while launcher.procs and not launcher.failed():
                time.sleep(0.2)  # idle supervision loop: nothing to await but child exits
        why = launcher.failed()
        if why:
            print(f'neony_launch: {why}', file=sys.stderr)
            code = code or 1
    except KeyboardInterrupt:
        pass
    finally:
        code = launcher.stop() or code
    return code


if __name__ == '__main__':
    raise SystemExit(main())
