"""The node processes of one graph: start, watch and stop them; the launcher's stop signals."""

import ctypes
from importlib import metadata
import os
from pathlib import Path
import signal
import subprocess
import sys
import time
from typing import Dict, Optional, Sequence

import psutil

from neony_ros.config.registry import node_of
from neony_ros.launch.spec import unfinished_bags
from neony_ros.ros.env import apply_ros_defaults
from neony_ros.ros.gate import gate_env, go_line

GRACE_S = 10.0          # normal end: how long a node may take to stop after Ctrl-C
INTERRUPT_GRACE_S = 4.0  # Ctrl-C of the launcher: everything gone within 5 s
EXIT_INTERRUPTED = 130
CONTAINER = 'neony_container'  # the executable hosting several nodes (neony_launch --compose)
CONTAINER_LOG = 'container'    # its log file (logs/container.log) and its name in cpu_s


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
    lib = Path(__file__).resolve().parents[4] / 'neony_ros' / name  # colcon: lib/neony_ros
    if lib.exists():
        return str(lib)
    return name


def die_with_parent() -> None:  # pragma: no cover - runs in the child between fork and exec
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
    """Prepare a node's process: :func:`die_with_parent`, and Ctrl-C and SIGTERM delivered.

    A Ray worker blocks SIGINT, and a blocked signal stays blocked across exec: a node started
    from it would never see the launcher's Ctrl-C and would have to be killed.
    """
    die_with_parent()
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})


def node_env(domain_id: Optional[int]) -> dict:
    """Return the environment of a node process: the run's domain, DDS on loopback by default."""
    env = dict(os.environ, PYTHONUNBUFFERED='1')
    if domain_id is not None:
        env['ROS_DOMAIN_ID'] = str(domain_id)
    apply_ros_defaults(env)
    return env


def stop_and_read(proc: subprocess.Popen, sig=signal.SIGINT, timeout_s: float = 10.0) -> str:
    """Signal a child process (Ctrl-C by default), wait for it and return its output.

    Killed when it has not ended within ``timeout_s``.
    """
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        out, _ = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
    return out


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
        # A container's executables (start_container): every one maps to its one process.
        self._hosted: list = []              # the container's executables, in start order
        self._log_of: Dict[str, str] = {}    # executable -> the log (and CPU) name
        self._unreleased: set = set()        # those of them a gated container still holds

    def start(self, exe: str, node: str, seeded: bool = False, gated: bool = False) -> None:
        """Start one node from its executable with the params file (and the seed).

        ``gated``: the process imports, then waits for :meth:`release` before it joins the
        graph (:mod:`neony_ros.ros.gate`); a stop before that ends it without DDS.
        """
        self.procs[exe] = self._popen([executable_path(exe)], [(node, seeded)], node, gated)
        self._log_of[exe] = node

    def start_container(self, nodes: Sequence[tuple], gated: bool = False) -> None:
        """Start one process hosting the nodes ``(exe, node, seeded)`` (``neony_container``).

        Each executable is then watched, released and stopped by name as if it had a process
        of its own (they share this one: its log is ``container.log``); ``gated``: nothing is
        built before :meth:`release` names it.
        """
        if self._hosted:
            raise ValueError('this launcher already started its container: one per graph.')
        exes = [exe for exe, _, _ in nodes]
        proc = self._popen([executable_path(CONTAINER), *exes],
                           [(node, seeded) for _, node, seeded in nodes], CONTAINER_LOG, gated)
        for exe in exes:
            self.procs[exe] = proc
            self._log_of[exe] = CONTAINER_LOG
        self._hosted = exes
        if gated:
            self._unreleased = set(exes)

    def _popen(self, command: list, nodes: Sequence[tuple], log: str,
               gated: bool) -> subprocess.Popen:
        argv = command + ['--ros-args', '--params-file', str(self.params_file)]
        for node, seeded in nodes:
            if seeded and self.seed is not None:
                argv += ['-p', f'{node}:seed:={self.seed}']
        argv += self.extra_args
        out = None
        if self.log_dir is not None:
            self.log_dir.mkdir(parents=True, exist_ok=True)
            out = open(self.log_dir / f'{log}.log', 'w')
            self._logs.append(out)
        env = gate_env(self.env) if gated else self.env
        return subprocess.Popen(argv, env=env, stdout=out,
                                stderr=subprocess.STDOUT if out else None,
                                stdin=subprocess.PIPE if gated else None,
                                preexec_fn=_node_preexec)

    def release(self, exes: Sequence[str]) -> None:
        """Let gated processes join the graph (each reads its go line).

        A container gets one line naming those of ``exes`` it hosts, and its input ends once
        every node it hosts was released.
        """
        for exe in exes:
            if exe not in self._hosted:
                self._close_gate(exe, go_line())
            elif exe in self._unreleased:
                now = [e for e in exes if e in self._unreleased]
                self._unreleased.difference_update(now)
                self._close_gate(exe, go_line(now),
                                 end=not self._unreleased)

    def _close_gate(self, exe: str, line: str = '', end: bool = True) -> None:
        proc = self.procs[exe]
        if proc.stdin is None or proc.stdin.closed:
            return
        try:
            if line:
                proc.stdin.write(line.encode())
                proc.stdin.flush()
            if end:
                proc.stdin.close()
        except (BrokenPipeError, OSError):  # it has exited already: failed() says why
            pass

    def failed(self) -> Optional[str]:
        """Return a sentence for the first node that has exited, if any."""
        for exe, proc in self.procs.items():
            if proc.poll() is not None:
                return f'{self.label(exe)} {how_it_ended(proc.returncode)}'
        return None

    def label(self, exe: str) -> str:
        """How a sentence names the process of ``exe``: the node's, or the container's."""
        if exe in self._hosted:
            return f'{CONTAINER} (nodes {", ".join(node_of(e) for e in self._hosted)})'
        return f'{exe} (node {node_of(exe, exe)})'

    def log_tail(self, exe: str, lines: int = 5) -> str:
        """Return the last lines a node printed (when its output goes to a log file)."""
        if self.log_dir is None:
            return ''
        path = self.log_dir / f'{self._log_of.get(exe, node_of(exe, exe))}.log'
        try:
            return '\n'.join(path.read_text(errors='replace').splitlines()[-lines:])
        except OSError:
            return ''

    def cpu_seconds(self) -> Dict[str, float]:
        """CPU time (user + system, s) each running node process has used so far."""
        used = {}
        for exe, proc in self.procs.items():
            name = self._log_of.get(exe, node_of(exe, exe))
            if name in used:
                continue  # a container's other nodes
            try:
                times = psutil.Process(proc.pid).cpu_times()
            except psutil.Error:
                continue  # exited (or not ours to read)
            used[name] = round(times.user + times.system, 2)
        return used

    def stop(self, first: Sequence[str] = (), grace_s: float = GRACE_S,
             together: bool = False) -> int:
        """Stop the nodes: those in ``first``, then the rest in reverse start order.

        Each gets SIGINT (a node's clean Ctrl-C) and is awaited before the next one gets its
        signal: a node deleting its DDS participant while other participants leave is what
        can livelock Fast DDS 2.14 (docs/known-issues.md; each node's teardown is bounded in
        :mod:`neony_ros.ros.process`). ``together`` signals them all at once instead,
        ``first`` included (a Ctrl-C or a failed run, where being gone soon matters more: the
        recorder finishing its bag took 1 s of the 2.7 s a Ctrl-C of two graphs took before
        the others were signalled). A node still
        running at the end of the grace period gets SIGKILL. Returns the worst exit code (a
        node that ended on Ctrl-C counts as clean). The CPU time each node used is kept in
        ``cpu_s`` (the run's summary.json reports it).
        """
        self.cpu_s = self.cpu_seconds()
        for exe in self.procs:  # never released: end of input, and they end without DDS
            self._close_gate(exe)
        deadline = time.monotonic() + grace_s
        worst = 0
        ordered = [exe for exe in first if exe in self.procs]
        rest = [exe for exe in reversed(list(self.procs)) if exe not in ordered]
        groups = [ordered + rest] if together else [[exe] for exe in ordered + rest]
        signalled = set()  # a container gets one signal (a second would cut its stop short)
        for group in groups:
            for exe in group:
                proc = self.procs[exe]
                if proc.poll() is None and proc.pid not in signalled:
                    proc.send_signal(signal.SIGINT)
                    signalled.add(proc.pid)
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


def how_it_ended(code: int) -> str:
    if code < 0:
        try:
            return f'was killed by {signal.Signals(-code).name}'
        except ValueError:
            return f'was killed by signal {-code}'
    return f'exited with code {code}'
#: The stop signals (Ctrl-C, SIGTERM) this launcher received.
STOP_SIGNALS: list = []


def say_interrupted(specs) -> int:
    bags = unfinished_bags(specs)
    print('neony_launch: interrupted (Ctrl-C): every node stopped'
          + (f'; bag(s) finalised at {", ".join(bags)}' if bags else '') + '.',
          file=sys.stderr, flush=True)
    return EXIT_INTERRUPTED


def on_stop_signal(signum, frame):
    STOP_SIGNALS.append(signum)
    raise KeyboardInterrupt(signal.Signals(signum).name)


def interrupted_inside_rclpy() -> bool:
    """Whether an exception being handled is a stop signal that surfaced as another one.

    The KeyboardInterrupt of a signal can be raised while pybind11 converts an argument of an
    rclpy call, which turns it into "RuntimeError: Unable to convert call argument"
    (docs/known-issues.md). After a stop signal, any exception is the
    stop.
    """
    return bool(STOP_SIGNALS)
