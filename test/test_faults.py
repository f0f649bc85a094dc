"""Run sets that survive faults: a node killed in one run of a set, the launcher itself killed.

Each is a real ``neony_launch`` set (``--jobs 2``), then the same command with ``--resume``.
The fault's node and moment are drawn from a seeded generator (``NEONY_FAULT_SEED``, default
32) and printed, so a failure is repeated with the same seed.
"""

import json
import os
from pathlib import Path
import queue
import random
import signal
import threading
import time

import psutil

from harness import executable, start_process
from neony_ros.analysis.runs import RunData
from neony_ros.bag import BagReader
from neony_ros.config.registry import GRAPH_EXECUTABLES

SEED = int(os.environ.get('NEONY_FAULT_SEED', '32'))
EPOCHS, TRIALS = 6, 4
SET = ('--protocol', 'robot', '--condition', 'elation', '--seeds', '3', '--jobs', '2',
       '--epochs', str(EPOCHS), '--trials-per-epoch', str(TRIALS), '--onset-epoch', '1')


class Launch:
    """A ``neony_launch`` child whose output lines are read as they come (bounded waits)."""

    def __init__(self, *argv):
        self.proc = start_process([executable('neony_launch'), *map(str, argv)])
        self.lines, self._queue = [], queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        for line in self.proc.stdout:
            self._queue.put(line.rstrip('\n'))
        self._queue.put(None)

    def wait_for(self, text: str, timeout_s: float = 180.0) -> str:
        """Return the first line (from now on) that holds ``text``; fail after ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                line = self._queue.get(timeout=max(deadline - time.monotonic(), 0.01))
            except queue.Empty:
                raise AssertionError(f'no line with {text!r} within {timeout_s:g} s:\n'
                                     + '\n'.join(self.lines)) from None
            if line is None:
                raise AssertionError(f'the launcher ended before {text!r}:\n'
                                     + '\n'.join(self.lines))
            self.lines.append(line)
            if text in line:
                return line

    def wait_for_log(self, path: Path, text: str, timeout_s: float = 180.0) -> None:
        """Wait until the file ``path`` (a node's log) holds ``text``; fail after ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        while text not in (path.read_text(errors='replace') if path.exists() else ''):
            assert self.proc.poll() is None, f'the launcher ended before {path} said {text!r}'
            assert time.monotonic() < deadline, f'{path} did not say {text!r} in {timeout_s:g} s'
            time.sleep(0.02)  # a file another process writes: nothing to await but its content

    def end(self, timeout_s: float = 180.0) -> tuple:
        """Wait for the launcher to exit; return (exit code, every line it printed)."""
        self.proc.wait(timeout=timeout_s)
        while (line := self._queue.get(timeout=10.0)) is not None:
            self.lines.append(line)
        return self.proc.returncode, self.lines


def run_nodes(out: Path, run: str) -> dict:
    """Return ``{executable: process}`` of the run's node processes (they read its params)."""
    params = str(out / run / 'params.yaml')
    found = {}
    for proc in psutil.process_iter(['cmdline']):
        cmdline = proc.info['cmdline'] or []
        if params in cmdline and len(cmdline) > 1:
            found[Path(cmdline[1]).name] = proc
    return found


def processes_of(out: Path) -> list:
    """Every process still running whose command line names a folder under ``out``."""
    return [p for p in psutil.process_iter(['cmdline', 'status'])
            if any(str(out) in arg for arg in p.info['cmdline'] or [])
            and p.info['status'] != psutil.STATUS_ZOMBIE]


def gone(procs, timeout_s: float) -> list:
    """Wait until every process of ``procs`` has ended; return those still alive after it."""
    _, alive = psutil.wait_procs(procs, timeout=timeout_s)
    return [p for p in alive if p.status() != psutil.STATUS_ZOMBIE]


def bag_data(folder: Path) -> tuple:
    """Return the run's trials as its bag holds them, and whether the bag is finalised."""
    data = RunData()
    with BagReader(folder / 'bag') as reader:
        for topic, msg, t_ns in reader.deserialized():
            data.add(topic, msg, t_ns)
        return data, reader.complete


def untouched(folder: Path) -> dict:
    """Return what a kept run's folder holds: each file's size and modification time."""
    return {str(p.relative_to(folder)): (p.stat().st_size, p.stat().st_mtime_ns)
            for p in sorted(folder.rglob('*')) if p.is_file()}


def summary(folder: Path) -> dict:
    return json.loads((folder / 'summary.json').read_text())


def test_a_node_killed_in_one_run_fails_that_run_only_and_resume_redoes_only_it(tmp_path):
    rng = random.Random(SEED)
    victim = rng.choice(list(GRAPH_EXECUTABLES))
    # At least two epochs are left after the fault: it lands in the experiment, not after it.
    epoch, delay = rng.randint(2, EPOCHS - 2), rng.uniform(0.0, 0.2)
    print(f'fault: {victim} of robot-elation-seed0 at the end of epoch {epoch - 1} + '
          f'{delay:.2f} s (NEONY_FAULT_SEED={SEED})')
    out = tmp_path / 'set'
    launch = Launch(*SET, '--out', out)
    try:
        # The experimenter says each epoch's shares when the epoch ends: epoch - 1 is over.
        launch.wait_for_log(out / 'robot-elation-seed0' / 'logs' / 'experimenter.log',
                            f'epoch {epoch - 1}/{EPOCHS} ')
        time.sleep(delay)  # the fault's random moment, not a wait for something
        started = psutil.Process(launch.proc.pid).children(recursive=True)
        run_nodes(out, 'robot-elation-seed0')[victim].kill()
        code, lines = launch.end()
    finally:
        launch.proc.kill()
    text = '\n'.join(lines)
    assert code == 1, text
    # Every process the set started has ended, and nothing that names its folders runs on.
    assert not gone(started, 10.0) and not processes_of(out), text
    killed = out / 'robot-elation-seed0'
    label = victim.replace('_node', '')
    said = (f'neony_launch: robot-elation-seed0: {victim} (node {label}) was killed by SIGKILL '
            'during epoch')
    assert sum(line.startswith(said) for line in lines) == 1, text
    assert lines[-1].startswith('neony_launch: 1 of 3 run(s) failed: robot-elation-seed0 '
                                f'({victim} (node {label}) was killed by SIGKILL during '
                                'epoch'), text
    for k in (1, 2):  # the run beside it, and the one not yet started when it failed
        assert summary(out / f'robot-elation-seed{k}')['finished'], text
    assert summary(killed)['finished'] is False
    data, complete = bag_data(killed)  # the killed run's bag, read up to the kill
    assert complete or victim == 'recorder_node'  # the recorder was stopped, not killed
    assert data.n_trials <= summary(killed)['trials'] < EPOCHS * TRIALS
    if victim != 'recorder_node':  # a killed recorder loses its open chunk
        assert data.n_trials >= (epoch - 1) * TRIALS, text
    report = json.loads((out / 'report' / 'summary.json').read_text())
    assert [r['run'] for r in report['runs']] == ['robot-elation-seed1', 'robot-elation-seed2']
    assert sum(line.startswith('neony_report: left out robot-elation-seed0: its summary.json '
                               'says it did not finish') for line in lines) == 1, text
    kept = {k: untouched(out / f'robot-elation-seed{k}') for k in (1, 2)}

    # Resumed composed and without a report (the other test reads the resumed set's report):
    # how a run's nodes are hosted is no parameter of it, and a composed run chooses as one
    # with a process per node; it halves the rerun's start-up.
    code, lines = Launch(*SET, '--out', out, '--resume', '--compose', '--no-report').end()
    text = '\n'.join(lines)
    assert code == 0, text
    assert ('neony_launch: --resume: 2 of 3 run(s) finished and kept (summary.json and bag '
            'checked); 1 to run again.') in lines, text
    assert ('neony_launch: --resume: robot-elation-seed0 runs again: its summary.json says it '
            'did not finish.') in lines, text
    assert [line for line in lines if line.startswith('neony_launch: starting ')] == [
        line for line in lines if line.startswith('neony_launch: starting robot-elation-seed0 ')]
    assert {k: untouched(out / f'robot-elation-seed{k}') for k in (1, 2)} == kept
    again, complete = bag_data(killed)
    assert complete and again.n_trials == EPOCHS * TRIALS and summary(killed)['finished']
    # Run again from scratch with its seed, it chooses as it did before the kill.
    before = min(data.n_trials, (epoch - 1) * TRIALS)
    assert again.choices[:before] == data.choices[:before]


def test_nothing_a_killed_launcher_started_outlives_it_and_resume_finishes_its_set(tmp_path):
    out = tmp_path / 'set'
    small = ('--protocol', 'robot', '--condition', 'no_elation', '--seeds', '3', '--jobs', '2',
             '--epochs', '3', '--trials-per-epoch', '3', '--onset-epoch', '1', '--compose')
    launch = Launch(*small, '--out', out)
    try:
        first = launch.wait_for(' done in domain ')
        started = psutil.Process(launch.proc.pid).children(recursive=True)
        launch.proc.send_signal(signal.SIGKILL)
        launch.end(timeout_s=10.0)
    finally:
        launch.proc.kill()
    assert started and not gone(started, 20.0), started
    assert not processes_of(out)
    done = first.split(' done in domain ')[0].removeprefix('neony_launch: ')
    finished = [k for k in range(3) if (out / f'robot-no_elation-seed{k}' / 'summary.json')
                .exists() and summary(out / f'robot-no_elation-seed{k}')['finished']]
    assert len(finished) < 3, 'the launcher was killed after its set had finished'
    kept = untouched(out / done)

    # The same set, resumed by Ray: another engine, the same runs (they are plain data).
    code, lines = Launch(*small, '--out', out, '--resume', '--engine', 'ray').end()
    text = '\n'.join(lines)
    assert code == 0, text
    assert f'neony_launch: --resume: {done} runs again' not in text
    assert untouched(out / done) == kept
    for k in range(3):
        assert summary(out / f'robot-no_elation-seed{k}')['finished'], text
    report = json.loads((out / 'report' / 'summary.json').read_text())
    assert len(report['runs']) == 3 and all(r['finished'] for r in report['runs'])
