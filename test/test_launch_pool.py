"""The local pool (``--jobs`` > 1): how many runs go at once, overlapping starts, busy domains."""

from contextlib import contextmanager
import json
from pathlib import Path

import rclpy
from rclpy.signals import SignalHandlerOptions

from neony_ros.launch.pool import _start_next, run_all, Slot
from neony_ros.launch.spec import RunSpec
from neony_ros.paths import default_params_file
from neony_ros.ros.env import DOMAIN_RANGE, lock_domain


class _Alive:
    def is_alive(self):
        return True


def _spec(seed, out='.', **kw):
    return RunSpec(protocol='robot', condition='no_elation', seed=seed, epochs=2, out=str(out),
                   params_file=str(default_params_file()),
                   experimenter={'trials_per_epoch': 2, 'onset_epoch': 1}, **kw)


# _start_next's tasks are any object with put(): a list's append stands in for a queue.
class _Tasks(list):
    put = list.append


def test_at_most_jobs_runs_start_or_experiment_at_once_and_a_stopping_run_frees_its_place():
    workers = [Slot(_Alive(), _Tasks(), domain) for domain in (30, 31, 32, 33)]
    pending, running = [_spec(k) for k in range(4)], {}
    _start_next(pending, workers, 2, running, failures=[])
    assert sorted(running) == ['robot-no_elation-seed0', 'robot-no_elation-seed1']
    _start_next(pending, workers, 2, running, failures=[])  # nothing freed: nothing more starts
    assert len(running) == 2
    running['robot-no_elation-seed0'].stopping = True  # its experiment is over, its stop is left
    _start_next(pending, workers, 2, running, failures=[])
    assert len(running) == 3 and 'robot-no_elation-seed2' in running
    given = {w.domain: [s.name for s in w.tasks] for w in workers}
    assert sum(len(v) for v in given.values()) == 3 and all(len(v) <= 1 for v in given.values())
    assert running['robot-no_elation-seed2'].spec.domain_id == running[
        'robot-no_elation-seed2'].domain  # a run goes to its worker's domain


def test_a_failed_run_stops_the_hand_out_only_with_fail_fast():
    failed = ['robot-x: it failed.']
    workers = [Slot(_Alive(), _Tasks(), domain) for domain in (30, 31)]
    pending, running = [_spec(0)], {}
    _start_next(pending, workers, 2, running, failures=failed, fail_fast=True)
    assert not running and len(pending) == 1
    _start_next(pending, workers, 2, running, failures=failed)  # a run's failure is its own
    assert list(running) == ['robot-no_elation-seed0'] and not pending


def test_the_worker_idle_longest_gets_the_next_run():
    workers = [Slot(_Alive(), _Tasks(), domain, free_since=t) for domain, t in
               ((30, 5.0), (31, 1.0), (32, 3.0))]
    running = {}
    _start_next([_spec(0)], workers, 1, running, failures=[])
    assert running['robot-no_elation-seed0'].domain == 31


@contextmanager
def _free_domains(n):
    """Yield ``n`` domains locked for the test; release them at the end.

    The pool is handed them, and nobody else takes them meanwhile.
    """
    locks = {}
    try:
        for domain in DOMAIN_RANGE:
            if len(locks) == n:
                break
            lock = lock_domain(domain)
            if lock is not None:
                locks[domain] = lock
        yield list(locks)
    finally:
        for lock in locks.values():
            lock.close()


def test_a_domain_another_graph_holds_is_left_and_the_run_finishes_in_another(tmp_path, capsys):
    with _free_domains(2) as (busy, free):
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=busy,
                   signal_handler_options=SignalHandlerOptions.NO)
        squatter = rclpy.create_node('decision', context=context)
        try:
            code = run_all([_spec(0, tmp_path), _spec(1, tmp_path)], jobs=2,
                           domains=[busy, free])
        finally:
            squatter.destroy_node()
            rclpy.try_shutdown(context=context)
    out = capsys.readouterr().out
    assert code == 0, out
    moved = [line for line in out.splitlines() if 'moves to' in line]
    assert len(moved) == 1, out
    assert moved[0].startswith(f'neony_launch: ROS_DOMAIN_ID={busy} shows another graph (node(s) '
                               'decision visible): robot-no_elation-seed'), moved
    domains = [json.loads((tmp_path / f'robot-no_elation-seed{k}' / 'summary.json')
                          .read_text())['domain_id'] for k in (0, 1)]
    assert busy not in domains and free in domains, domains
    for k in (0, 1):
        summary = json.loads((tmp_path / f'robot-no_elation-seed{k}' / 'summary.json')
                             .read_text())
        assert summary['finished'] and Path(summary['bag']).exists()


def test_the_next_run_starts_while_the_run_before_stops_and_a_domain_takes_one_after_another(
        tmp_path, capsys):
    with _free_domains(3) as held:
        code = run_all([_spec(k, tmp_path) for k in range(4)], jobs=2, domains=held)
    out = capsys.readouterr().out
    lines = out.splitlines()
    assert code == 0, lines
    third = lines.index(next(x for x in lines if x.startswith(
        'neony_launch: starting robot-no_elation-seed2')))
    first_done = lines.index(next(x for x in lines if ' done in domain ' in x))
    # The third run was handed out when a run's experiment ended, before that run had stopped.
    assert third < first_done, lines
    assert 'moves to' not in out and 'already has a running graph' not in out, out
    domains = [json.loads((tmp_path / f'robot-no_elation-seed{k}' / 'summary.json')
                          .read_text())['domain_id'] for k in range(4)]
    # Four runs in three domains: a domain held a run after another, watched by the same probe
    # (which did not take that run's leaving nodes for another graph).
    assert set(domains) <= set(held) and len(set(domains)) < 4, domains


def test_run_one_tells_progress_only_epochs_and_stopping_once_when_the_experiment_is_over(
        tmp_path):
    from neony_ros.launch.run import run_one

    events, stops = [], []
    with _free_domains(1) as (domain,):
        run_one(_spec(0, tmp_path, domain_id=domain), progress=events.append,
                stopping=lambda: stops.append(len(events)))
    assert [e['epoch'] for e in events] == [1, 2]
    assert all(set(e) == {'run', 'epoch', 'epochs', 'domain'} for e in events), events
    assert stops == [2]  # once, after the last epoch had started


def test_with_jobs_1_a_failed_run_is_said_and_the_next_runs_still_run(monkeypatch, tmp_path,
                                                                      capsys):
    from neony_ros.launch import pool
    from neony_ros.launch.spec import RunFailed

    class Watch:  # no DDS: the runs below are stand-ins
        def __init__(self, name, domain):
            self.domain_id = domain

        def close(self):
            pass

    ran = []

    def run_one(spec, **_):
        ran.append(spec.name)
        if spec.seed == 1:
            raise RunFailed(f'{spec.name}: walking_node (node walking) was killed by SIGKILL '
                            'during epoch 1 of 2.')
        return tmp_path / spec.name

    monkeypatch.setattr(pool, 'Probe', Watch)
    monkeypatch.setattr(pool, 'run_one', run_one)
    specs = [_spec(k, tmp_path, domain_id=30) for k in range(3)]
    failures = []
    assert run_all(specs, jobs=1, failures=failures) == 1
    assert ran == [s.name for s in specs]
    assert [f.run for f in failures] == ['robot-no_elation-seed1']
    assert ('neony_launch: robot-no_elation-seed1: walking_node (node walking) was killed by '
            'SIGKILL during epoch 1 of 2.') in capsys.readouterr().err
    ran.clear()
    failures.clear()
    assert run_all(specs, jobs=1, failures=failures, fail_fast=True) == 1
    assert ran == ['robot-no_elation-seed0', 'robot-no_elation-seed1']  # --fail-fast stops there
