"""The local engine: runs one after another, or ``--jobs`` at a time in spawned processes."""

from dataclasses import dataclass, field, replace
import multiprocessing
import os
from pathlib import Path
import queue as queue_module
import signal
import sys
import time
from typing import Optional, Sequence

from tqdm import tqdm

from neony_ros.launch.domains import claim_domain
from neony_ros.launch.probe import Probe
from neony_ros.launch.processes import die_with_parent, INTERRUPT_GRACE_S
from neony_ros.launch.run import exit_status, run_one, say_bag
from neony_ros.launch.spec import (
    DomainBusy,
    effective_params,
    Failure,
    RunFailed,
    RunSpec,
    viewer_endpoint,
)
from neony_ros.ros.env import apply_ros_defaults


def _worker(tasks, events, domain: int) -> None:  # pragma: no cover - a child process
    """Run the specs a pool process is given, one after another, until None; report each end.

    A worker lives for the whole run set (its imports, rclpy's among them, are paid once, not
    once per run) and ends after a Ctrl-C, which stops the run it is in. It watches its domain
    from its start (:class:`Watch`): that is the set's one look at the domain, and a domain
    found taken by another program is left for another one, the run retried there.
    """
    die_with_parent()  # the launcher alone hears Ctrl-C and forwards it exactly once
    watch = Watch(domain)
    try:
        while True:
            try:
                spec = tasks.get()
            except KeyboardInterrupt:
                return
            if spec is None:
                return
            try:
                folder = watch.run(spec, events.put)
                events.put({'run': spec.name, 'end': 'done', 'folder': str(folder)})
            except KeyboardInterrupt:
                events.put({'run': spec.name, 'end': 'interrupted'})
                return
            except (RunFailed, DomainBusy) as exc:
                events.put({'run': spec.name, 'end': 'failed', 'why': str(exc)})
            except Exception as exc:
                events.put({'run': spec.name, 'end': 'failed',
                            'why': f'{type(exc).__name__}: {exc}'})
    finally:
        watch.close()


class Watch:
    """A worker's domain and the probe that watches it for all the worker's runs.

    The probe is made at once, so discovery on the domain runs while the worker waits for its
    first spec; each run after the first starts without a look of its own. When the domain
    turns out to hold another program's graph, the watch claims another free domain on this
    host (:func:`claim_domain`, which looks at it) and the run is retried there, once.
    """

    def __init__(self, domain: int):
        apply_ros_defaults()  # before the probe starts DDS
        self.domain = domain
        self.probe = Probe('neony_launch', domain)
        self.taken = {domain}  # domains this watch held or found busy: not tried again
        self.lock = None       # the lock of a domain claimed here (the first is the pool's)

    def run(self, spec: RunSpec, say) -> Path:
        """:func:`run_one` in this watch's domain; moved and retried once when it is busy."""
        def stopping():
            say({'run': spec.name, 'experiment_done': True})

        try:
            return run_one(replace(spec, domain_id=self.domain), progress=say, watch=self.probe,
                           stopping=stopping)
        except DomainBusy as exc:
            busy = (f'ROS_DOMAIN_ID={self.domain} shows another graph (node(s) '
                    f'{", ".join(exc.seen)} visible)')
        self.probe.close()
        domain, lock = claim_domain(avoid=self.taken)
        if self.lock is not None:
            self.lock.close()
        self.domain, self.lock = domain, lock
        self.taken.add(domain)
        self.probe = Probe('neony_launch', domain)
        say({'run': spec.name, 'moved': domain, 'why': busy})
        return run_one(replace(spec, domain_id=domain, force=True), progress=say,
                       watch=self.probe, stopping=stopping)

    def close(self) -> None:
        """Close the probe and give up a domain claimed here."""
        self.probe.close()
        if self.lock is not None:
            self.lock.close()


class Progress:
    """Runs done, the current epochs and an ETA: a tqdm bar on a terminal, else a line per run.

    Into a log (not a terminal) it writes one line when a run starts, with the set's ETA; the
    line when the run ends is the launcher's (``... done in domain ...``).
    """

    def __init__(self, specs: Sequence[RunSpec], stream=sys.stdout):
        self.total = sum(s.epochs for s in specs)
        self.runs = len(specs)
        self.done_runs = 0
        self.epochs = {s.name: 0 for s in specs}
        self.stream = stream
        self.t0 = time.monotonic()
        self.started = set()  # the runs whose start line a log has had
        self.bar = None
        if stream.isatty():
            self.bar = tqdm(total=self.total, unit='epoch', file=stream, dynamic_ncols=True,
                            bar_format='{bar:24} {n_fmt}/{total_fmt} epochs | {desc} | '
                                       'ETA {remaining}')

    def event(self, ev: dict) -> None:
        """Take an event of a run (an epoch started, or a run ended) and show it."""
        if ev.get('end'):
            self.done_runs += 1
            spec_epochs = self.epochs.get(ev['run'], 0)
            self.epochs[ev['run']] = max(spec_epochs, ev.get('epochs', spec_epochs))
            if self.bar is not None:  # the launcher's line about the run comes next
                self.bar.n = sum(self.epochs.values())
                if self.done_runs == self.runs:
                    self.bar.close()
                else:
                    self.bar.clear()
            return
        self.epochs[ev['run']] = max(ev['epoch'] - 1, 0)  # the epoch has just started
        text = (f'runs {self.done_runs}/{self.runs} | {ev["run"]} epoch '
                f'{ev["epoch"]}/{ev["epochs"]}')
        if self.bar is not None:
            self._show(text)
            return
        if ev['run'] in self.started:
            return
        self.started.add(ev['run'])
        done = sum(self.epochs.values())
        elapsed = time.monotonic() - self.t0
        eta = (self.total - done) * elapsed / done if done else float('nan')
        self.stream.write(f'neony_launch: {text} | ETA {_duration(eta)}\n')
        self.stream.flush()

    def _show(self, text: str) -> None:
        self.bar.n = sum(self.epochs.values())
        self.bar.set_description_str(text, refresh=False)
        self.bar.refresh()

    def finish_run(self, name: str, epochs: int) -> None:
        """Count a run as done (all its epochs)."""
        self.epochs[name] = epochs
        self.event({'run': name, 'end': True, 'epochs': epochs})


def _duration(seconds: float) -> str:
    if seconds != seconds:  # NaN: no rate yet
        return '--'
    seconds = int(round(seconds))
    return f'{seconds // 60}m{seconds % 60:02d}s' if seconds >= 60 else f'{seconds}s'


def with_viewer_port(spec: RunSpec, taken: Sequence[int]) -> RunSpec:
    """Give a ``--view`` run's viewer the first free port from its ``viewer.port`` on.

    Ports in ``taken`` (the other running runs' viewers) are skipped, as are ports another
    program listens on; port 0 (any free port) is left to the viewer. RunFailed (one
    sentence) when no port is free.
    """
    if not spec.view:
        return spec
    address, start = viewer_endpoint(effective_params(spec, Path(spec.out) / spec.name / 'bag'))
    if start == 0:
        return spec
    from neony_ros.nodes.viewer import free_port
    try:
        return replace(spec, viewer_port=free_port(address, start, taken))
    except ValueError as exc:
        raise RunFailed(f'{spec.name}: {exc}') from None


def run_all(specs: Sequence[RunSpec], jobs: int, domains: Sequence[int] = (),
            fail_fast: bool = False, failures: Optional[list] = None) -> int:
    """Run every spec, ``jobs`` at a time; print where each bag is; return an exit code.

    A run that fails is said in one sentence and the set goes on with the rest (``fail_fast``:
    the set stops at its first failure, the runs not started stay so); each failure is
    appended to ``failures`` (a :class:`Failure`), for the set's last line.

    With ``jobs`` > 1 a worker process per domain of ``domains`` runs the specs it is handed,
    one after another, in its domain: two runs never share a domain at the same time. At most
    ``jobs`` runs are starting or in their experiment at once; a run whose experiment is over
    (its recorder settling, its nodes stopping, its summary being written) does not count, so
    with more domains than ``jobs`` (the launcher gives 2 x ``jobs``) the next run starts
    while the one before stops.
    """
    progress = Progress(specs)
    failures = [] if failures is None else failures

    def finished(spec, folder):
        progress.finish_run(spec.name, spec.epochs)
        bag = ' (bag ' + str(folder / 'bag') + ')' if spec.record else ''
        print(f'neony_launch: {spec.name} done in domain {spec.domain_id}: {folder}{bag}',
              flush=True)

    if jobs == 1:
        return _run_in_turn(specs, progress, finished, failures, fail_fast)
    ctx = multiprocessing.get_context('spawn')
    events = ctx.Queue()
    # One worker process per domain, for the whole set: it runs the specs it is handed one
    # after another in its domain (a fresh process per run paid its imports every time).
    workers = []
    for domain in list(domains)[:max(1, len(specs))]:
        tasks = ctx.Queue()
        proc = ctx.Process(target=_worker, args=(tasks, events, domain), daemon=False)
        proc.start()
        workers.append(Slot(proc, tasks, domain))
    try:
        _hand_out(list(specs), workers, jobs, events, progress, finished, failures, fail_fast)
    except KeyboardInterrupt:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        procs = [w.proc for w in workers]
        for proc in procs:
            if proc.is_alive():
                os.kill(proc.pid, signal.SIGINT)
        deadline = time.monotonic() + INTERRUPT_GRACE_S + 0.5
        for proc in procs:
            proc.join(max(deadline - time.monotonic(), 0.1))
            if proc.is_alive():
                proc.kill()
        raise
    for w in workers:  # the set is over: each worker ends
        if w.proc.is_alive():
            w.tasks.put(None)
    for w in workers:
        w.proc.join(10.0)
        if w.proc.is_alive():
            w.proc.kill()
            w.proc.join()
    return exit_status(failures)


@dataclass
class Slot:
    """A worker process of the pool: its task queue, its domain and the run it has."""

    proc: object
    tasks: object
    domain: int
    spec: Optional[RunSpec] = None
    stopping: bool = False  # its run's experiment is over: only the stop is left
    free_since: float = field(default_factory=time.monotonic)


def _run_in_turn(specs, progress, finished, failures, fail_fast=False) -> int:
    """``--jobs 1``: run the specs one after another in this process; the exit code.

    One probe watches the domain for the whole set: only the first run looks at it for
    discovery's second. A failed run is said and the next one starts (``fail_fast``: the set
    ends there); a domain that holds another graph ends the set (exit 2: every run would
    meet it).
    """
    apply_ros_defaults()  # before the probe starts DDS
    watch = None
    try:
        for spec in specs:
            domain = spec.domain
            if watch is None or watch.domain_id != domain:
                if watch is not None:
                    watch.close()
                watch = Probe('neony_launch', domain)
            try:
                finished(spec, run_one(replace(spec, domain_id=domain),
                                       progress=progress.event, watch=watch))
            except DomainBusy as exc:
                print(f'neony_launch: {exc}', file=sys.stderr)
                return 2
            except RunFailed as exc:
                progress.finish_run(spec.name, spec.epochs)
                failures.append(Failure(spec.name, str(exc)))
                print(f'neony_launch: {failures[-1].line}', file=sys.stderr, flush=True)
                say_bag(spec)
                if fail_fast:
                    return exit_status(failures)
    finally:
        if watch is not None:
            watch.close()
    return exit_status(failures)


def _hand_out(pending, workers, jobs, events, progress, finished, failures,
              fail_fast=False) -> None:
    """Hand idle workers the next specs and follow their events until the set is over.

    A spec goes out while fewer than ``jobs`` runs are starting or in their experiment, to the
    worker idle longest (its domain's last graph has had the most time to leave). A failed run
    is said and ``failures`` gets it (a :class:`Failure`); the set goes on with the rest
    (``fail_fast``: none is started after it).
    """
    running = {}  # name -> the worker running it
    while pending or running:
        _start_next(pending, workers, jobs, running, failures, fail_fast)
        if not running:  # --fail-fast stopped the set, or no worker is left to run it
            if not (fail_fast and failures):
                failures.extend(Failure(s.name, 'not run: no worker process of the pool was '
                                        'left to run it.') for s in pending)
            return
        try:
            ev = events.get(timeout=0.2)
        except queue_module.Empty:
            for name, worker in list(running.items()):
                if not worker.proc.is_alive() and events.empty():
                    progress.finish_run(name, worker.spec.epochs)
                    failures.append(Failure(name, 'its worker process exited with code '
                                            f'{worker.proc.exitcode}.'))
                    print(f'neony_launch: {failures[-1].line}', file=sys.stderr, flush=True)
                    running.pop(name)
                    worker.spec = None
            continue
        if ev.get('experiment_done'):
            running[ev['run']].stopping = True
            continue
        if 'moved' in ev:
            worker = running[ev['run']]
            print(f'neony_launch: {ev["why"]}: {ev["run"]} moves to ROS_DOMAIN_ID='
                  f'{ev["moved"]}.', flush=True)
            worker.domain = ev['moved']
            worker.spec = replace(worker.spec, domain_id=ev['moved'])
            continue
        if 'end' not in ev:
            progress.event(ev)
            continue
        worker = running.pop(ev['run'])
        spec, worker.spec, worker.stopping = worker.spec, None, False
        worker.free_since = time.monotonic()
        if ev['end'] == 'done':
            finished(spec, Path(ev['folder']))
        else:
            progress.finish_run(spec.name, spec.epochs)
            failures.append(Failure(spec.name, ev.get('why', 'it was interrupted.')))
            print(f'neony_launch: {failures[-1].line}', file=sys.stderr, flush=True)
            say_bag(spec)


def _start_next(pending, workers, jobs, running, failures, fail_fast=False) -> None:
    """Give specs to idle workers while fewer than ``jobs`` runs start or experiment.

    ``fail_fast``: nothing more once a run has failed.
    """
    while pending and not (fail_fast and failures):
        busy = sum(1 for w in workers if w.spec is not None and not w.stopping)
        idle = [w for w in workers if w.spec is None and w.proc.is_alive()]
        if busy >= jobs or not idle:
            return
        worker = min(idle, key=lambda w: w.free_since)
        spec = with_viewer_port(
            replace(pending.pop(0), domain_id=worker.domain),
            [w.spec.viewer_port for w in workers if w.spec and w.spec.viewer_port])
        print(f'neony_launch: starting {spec.name} in ROS_DOMAIN_ID={spec.domain_id}',
              flush=True)
        worker.tasks.put(spec)
        worker.spec = spec
        running[spec.name] = worker
