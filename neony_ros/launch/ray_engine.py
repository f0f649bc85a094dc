"""``--engine ray``: each run a Ray task calling :func:`run_one` (local instance or cluster)."""

from dataclasses import replace
import json
import os
from pathlib import Path
import signal
import socket
import sys
import time
from typing import Optional, Sequence

from neony_ros.launch.domains import claim_domain
from neony_ros.launch.processes import on_stop_signal
from neony_ros.launch.run import exit_status, run_one, say_bag, write_summary
from neony_ros.launch.spec import DomainBusy, Failure, RunFailed, RunSpec

RAY_INSTALL = "pip install '.[ray]' in the source tree (Ray 2.61.0)"
# A local Ray instance stays on this machine: loopback only, no usage reports, no dashboard.
RAY_LOCAL_ENV = {'RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER': '0', 'RAY_USAGE_STATS_ENABLED': '0'}
# After cancelling, how long the runs get for their ordered stops and summaries.
CANCEL_GRACE_S = 15.0


def on_loopback(address: Optional[str]) -> bool:
    """Whether ``--ray-address`` is a cluster on this machine's loopback (or None: local)."""
    return address is None or address.rsplit(':', 1)[0].strip('[]') in (
        '127.0.0.1', 'localhost', '::1')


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
                folder = run_one(replace(spec, force=spec.force or attempt > 0, domain_id=domain))
                break
            except DomainBusy:  # a program without locks took it since the probe
                avoid.add(domain)
                lock.close()
                lock = None
                if attempt == 2:
                    raise
        summary = json.loads((folder / 'summary.json').read_text())
        summary['ray_node_id'] = _ray_node_id()  # which raylet ran it (several on one host)
        write_summary(folder, summary)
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


def _ray_node_id() -> Optional[str]:
    """Return the id of the Ray node this task runs on (None outside a Ray worker)."""
    try:
        import ray
        return ray.get_runtime_context().get_node_id()
    except Exception:  # not in a Ray worker: nothing to say
        return None


def run_ray(specs: Sequence[RunSpec], jobs: int, address: Optional[str] = None,
            fail_fast: bool = False, failures: Optional[list] = None) -> int:
    """Run every spec as a Ray task; print one line per finished run; return an exit code.

    Without ``address`` a local instance is started with ``jobs`` CPUs (one run per CPU),
    on loopback only (:data:`RAY_LOCAL_ENV`, no dashboard); an address is used as given. A
    failed run is said in one line and the other tasks go on, as with the local pool; each
    failure is appended to ``failures`` (a :class:`Failure`). ``fail_fast``: a failed run
    cancels the runs not finished. Ctrl-C cancels every task, waits for their ordered stops,
    and re-raises.
    """
    # On loopback (a local instance, or a cluster at 127.0.0.1) Ray must keep 127.0.0.1: its
    # cluster mode would resolve it to the machine's first interface and connect there.
    ray = import_ray(local=on_loopback(address))
    if address is None:
        from ray._private import ray_constants
        if ray_constants.ENABLE_RAY_CLUSTER:  # imported before the environment was set
            raise RunFailed('Ray was imported before RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0 was '
                            'set: a local instance would listen beyond loopback; not started.')
        options = dict(num_cpus=jobs, include_dashboard=False, _node_ip_address='127.0.0.1')
    else:
        options = dict(address=address)
        if on_loopback(address):  # the driver's own node address too
            options['_node_ip_address'] = '127.0.0.1'
    try:
        ray.init(**options, logging_level='warning')
    except Exception as exc:
        raise RunFailed(f'Ray did not start ({address or "local instance"}): '
                        f'{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}')
    task = ray.remote(num_cpus=1, max_retries=0)(ray_run)
    failures = [] if failures is None else failures
    refs, done, finished = {}, set(), 0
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
                    ev = {'end': 'failed', 'why': 'its Ray task failed: '
                                                  f'{str(exc).strip().splitlines()[0]}'}
                if ev['end'] == 'done':
                    bag = f' (bag {Path(ev["folder"]) / "bag"})' if spec.record else ''
                    print(f'neony_launch: [{finished}/{len(specs)}] {spec.name} done on '
                          f'{ev["host"]} in domain {ev["domain"]} in '
                          f'{ev["summary"].get("wall_time_s", 0):.1f} s: {ev["folder"]}{bag}',
                          flush=True)
                    continue
                failures.append(Failure(spec.name, ev['why']))
                print(f'neony_launch: [{finished}/{len(specs)}] {failures[-1].line}',
                      file=sys.stderr, flush=True)
                say_bag(spec)
                if pending and fail_fast:  # --fail-fast: stop the rest in order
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
        signal.signal(signal.SIGINT, on_stop_signal)
    return exit_status(failures)


def _cancel(ray, refs, specs) -> None:
    """Cancel Ray tasks (KeyboardInterrupt in each) and wait for their runs' ordered stops.

    A cancelled task's result is "cancelled" at once, while its run is still stopping: the
    sign that a run has ended is its summary.json saying ``ended`` (written last, on shared
    storage), so wait for every started run's (bounded) before Ray is shut down, which kills
    workers.
    """
    for ref in refs:
        ray.cancel(ref)
    folders = [Path(spec.out) / spec.name for spec in specs]
    deadline = time.monotonic() + CANCEL_GRACE_S
    while time.monotonic() < deadline and any(
            f.exists() and not _ended(f) for f in folders):
        time.sleep(0.2)  # the runs end in other processes, maybe on other machines


def _ended(folder: Path) -> bool:
    """Whether the run in ``folder`` has ended: its summary.json says so."""
    try:
        return bool(json.loads((folder / 'summary.json').read_text()).get('ended'))
    except (OSError, ValueError):
        return False
