"""neony_launch --engine ray: run_one as Ray tasks on a local instance, and per-host domains."""

import json
import os
import signal
import time

from test_launch import alive, bag_run, children, run_launcher, SHORT, stop

from harness import executable, start_process
from neony_ros.bag import BagReader
from neony_ros.config.registry import GRAPH_EXECUTABLES
from neony_ros.launch import claim_domain


def test_two_runs_as_ray_tasks_write_their_folders_and_neony_report_reads_them(tmp_path):
    code, out = run_launcher(*SHORT, '--condition', 'no_elation', '--seeds', '2',
                             '--engine', 'ray', '--jobs', '2', '--no-report',
                             '--out', str(tmp_path), timeout_s=120)
    assert code == 0, out
    assert 'as Ray tasks on a local Ray instance (127.0.0.1, 2 CPUs)' in out
    done = [line for line in out.splitlines() if ' done on ' in line]
    assert len(done) == 2 and done[0].startswith('neony_launch: [1/2] ')
    assert done[1].startswith('neony_launch: [2/2] ')
    folders = [tmp_path / f'robot-no_elation-seed{k}' for k in (0, 1)]
    domains = set()
    for folder in folders:
        summary = json.loads((folder / 'summary.json').read_text())
        assert summary['finished'] and summary['done'] and summary['bag_complete']
        assert summary['trials'] == 4
        domains.add(summary['domain_id'])
        data = bag_run(folder)
        assert data.trial_tags == [[1, 1], [1, 2], [2, 1], [2, 2]]  # no message of the other
    assert len(domains) == 2 and int(os.environ['ROS_DOMAIN_ID']) not in domains
    report = start_process([executable('neony_report'), *map(str, folders),
                            '--out', str(tmp_path / 'again')])
    text, _ = report.communicate(timeout=120)
    assert report.returncode == 0, text
    groups = json.loads((tmp_path / 'again' / 'summary.json').read_text())['groups']
    assert groups['no_elation']['seeds'] == 2
    assert (tmp_path / 'again' / 'choices_no_elation.png').exists()
    assert 'Traceback' not in out and 'ignored Ctrl-C' not in out


def test_two_runs_on_one_host_never_claim_the_same_domain_until_one_ends():
    first, first_lock = claim_domain()
    second, second_lock = claim_domain()
    try:
        assert first != second
        first_lock.close()  # the first run ended
        again, again_lock = claim_domain(avoid={second})
        again_lock.close()
        assert again == first
    finally:
        second_lock.close()


def test_ctrl_c_cancels_the_ray_tasks_stops_their_graphs_and_finalises_the_bag(tmp_path):
    proc = start_process([executable('neony_launch'), '--protocol', 'robot', '--condition',
                          'elation', '--epochs', '50', '--engine', 'ray', '--jobs', '1',
                          '--out', str(tmp_path)])
    log = tmp_path / 'robot-elation-seed0' / 'logs' / 'experimenter.log'
    try:
        deadline = time.monotonic() + 120
        # The run prints nothing to the launcher; its experimenter's log says it is under way
        # (a file in another process tree: nothing to await but its content).
        while time.monotonic() < deadline and 'epoch 1/50' not in (
                log.read_text() if log.exists() else ''):
            assert proc.poll() is None, proc.stdout.read()
            time.sleep(0.2)
        graph = {exe[:15] for exe in GRAPH_EXECUTABLES}  # /proc's command names are cut at 15
        nodes = [pid for pid, name in _descendants(proc.pid).items() if name in graph]
        assert len(nodes) == 7, nodes
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=60)
        assert proc.returncode == 130, out
        said = [line for line in out.splitlines() if 'interrupted' in line]
        assert len(said) == 1 and said[0].startswith('neony_launch: interrupted'), out
        assert not [pid for pid in nodes if alive(pid)]
        summary = json.loads((tmp_path / 'robot-elation-seed0' / 'summary.json').read_text())
        assert summary['finished'] is False and summary['bag_complete']
        with BagReader(tmp_path / 'robot-elation-seed0' / 'bag') as reader:
            assert reader.complete, reader.notice
    finally:
        stop(proc)


def _descendants(pid: int) -> dict:
    """{pid: command name} of every process below ``pid`` (Ray's workers start the nodes)."""
    found, todo = {}, [pid]
    while todo:
        for child, name in children(todo.pop()).items():
            found[child] = name
            todo.append(child)
    return found


class _FakeRay:
    """Ray's driver calls as run_ray makes them, each task's end given in advance (no Ray)."""

    class exceptions:  # noqa: N801 - ray.exceptions
        RayError = RuntimeError

    def __init__(self, ends):
        self.ends, self.cancelled = ends, []

    def init(self, **_):
        pass

    def shutdown(self):
        pass

    def remote(self, **_):
        fake = self

        class Task:
            @staticmethod
            def remote(spec):
                return spec.name
        fake.task = Task
        return lambda function: Task

    def wait(self, pending, num_returns, timeout):
        return pending[:num_returns], pending[num_returns:]

    def get(self, ref):
        return self.ends[ref]

    def cancel(self, ref):
        self.cancelled.append(ref)


def test_a_failed_ray_task_is_said_and_the_other_tasks_go_on_unless_fail_fast(
        monkeypatch, tmp_path, capsys):
    from neony_ros.launch import ray_engine
    from neony_ros.launch.spec import RunSpec
    from neony_ros.paths import default_params_file

    specs = [RunSpec(protocol='robot', condition='elation', seed=k, epochs=2, out=str(tmp_path),
                     params_file=str(default_params_file())) for k in range(3)]
    done = {'end': 'done', 'host': 'vm', 'domain': 30, 'summary': {'wall_time_s': 1.0}}
    ends = {s.name: dict(done, run=s.name, folder=str(tmp_path / s.name)) for s in specs}
    ends['robot-elation-seed0'] = {'end': 'failed', 'host': 'vm', 'why': 'robot-elation-seed0: '
                                   'node(s) sim not up within 60 s.'}
    fake = _FakeRay(ends)
    monkeypatch.setattr(ray_engine, 'import_ray', lambda local=True: fake)
    failures = []
    assert ray_engine.run_ray(specs, 2, '127.0.0.1:6379', failures=failures) == 1
    out, err = capsys.readouterr()
    assert [f.run for f in failures] == ['robot-elation-seed0'] and not fake.cancelled
    assert 'neony_launch: [1/3] robot-elation-seed0: node(s) sim not up within 60 s.' in err
    assert out.count(' done on vm ') == 2, out
    failures.clear()
    assert ray_engine.run_ray(specs, 2, '127.0.0.1:6379', fail_fast=True,
                              failures=failures) == 1
    assert fake.cancelled == ['robot-elation-seed1', 'robot-elation-seed2']  # the rest stopped
