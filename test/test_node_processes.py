"""The decision scenario with each node in its own process, started from its executable."""

import sys
import time

import numpy as np
import pytest
from std_srvs.srv import Trigger

from harness import (
    CONFIG,
    executable,
    Graph,
    Recorder,
    replay_choices,
    REPO,
    start_process,
    stop_process,
)
from neony_ros import interfaces as ifc
from neony_ros.model.learning import steady_state_q

REACH_P, WALK_P = 0.7, 0.5
N_TRIALS = 3000


@pytest.fixture
def processes():
    started = []

    def start(argv):
        started.append(start_process(argv))
        return started[-1]
    yield start
    for proc in reversed(started):
        out = stop_process(proc)
        assert proc.returncode == 0, out


def node_argv(exe, *params):
    argv = [executable(exe), '--ros-args', '--params-file', CONFIG]
    for p in params:
        argv += ['-p', p]
    return argv


def test_decision_scenario_across_processes_matches_the_closed_form(processes):
    processes(node_argv('affect_node'))
    processes(node_argv('decision_node', 'tau_min:=10000.0'))
    processes([sys.executable, f'{REPO}/test/harness.py', '--reach-p', str(REACH_P),
               '--walk-p', str(WALK_P), '--distance', '0.1'])
    graph = Graph()
    try:
        log = Recorder(graph.probe, ifc.Q_VALUES, ifc.CHOICE, ifc.FRUSTRATION)
        client = graph.probe.create_client(Trigger, ifc.DECISION_ACT.name)
        assert graph.spin_until(log.connected, 20.0), 'the nodes never appeared'
        # A subscriber can see a publisher before that publisher has matched it back: warm up
        # until a trial's choice arrives, then count from a clean slate.
        for _ in range(200):
            graph.call(client, Trigger.Request(), 30.0)
            if graph.spin_until(lambda: log.messages[ifc.CHOICE.name], 0.1):
                break
        for messages in log.messages.values():
            messages.clear()
        started = time.monotonic()
        responses = [graph.call(client, Trigger.Request(), 30.0) for _ in range(N_TRIALS)]
        per_trial_ms = (time.monotonic() - started) / N_TRIALS * 1e3
        ok = graph.spin_until(lambda: len(log.messages[ifc.CHOICE.name]) == N_TRIALS and len(
            log.messages[ifc.FRUSTRATION.name]) >= N_TRIALS, 10.0)
        assert ok, {k: len(v) for k, v in log.messages.items()}
    finally:
        graph.close()
    choices = [r.message for r in responses]
    late = {o: choices[N_TRIALS // 2:].count(o) for o in ('reach', 'walk', 'none')}
    q = np.array([m.data for m in log.messages[ifc.Q_VALUES.name]]).reshape(-1, 6, 3)
    learned = q[len(q) // 2:, 0].mean(axis=0)  # distance 0.1 m is state 0
    for i, (option, p) in enumerate((('reach', REACH_P), ('walk', REACH_P * WALK_P))):
        tolerance = 3 * 90 * np.sqrt(p * (1 - p) / late[option])
        assert learned[i] == pytest.approx(steady_state_q(p, 60, -30, 0.1, 0.1),
                                           abs=tolerance), option
    assert len(log.messages[ifc.FRUSTRATION.name]) >= N_TRIALS
    print(f'{per_trial_ms:.2f} ms per trial across processes')


def test_across_processes_every_choice_is_the_model_s_own(processes):
    processes(node_argv('affect_node'))
    processes(node_argv('decision_node'))
    processes([sys.executable, f'{REPO}/test/harness.py', '--reach-p', str(REACH_P),
               '--walk-p', str(WALK_P), '--distance', '0.1'])
    graph = Graph()
    try:
        client = graph.probe.create_client(Trigger, ifc.DECISION_ACT.name)
        choices = [graph.call(client, Trigger.Request(), 30.0).message for _ in range(400)]
    finally:
        graph.close()
    assert choices == replay_choices(400, REACH_P, WALK_P)


@pytest.mark.parametrize('exe', ['affect_node', 'decision_node'])
def test_a_bad_params_file_value_exits_non_zero_with_one_sentence(tmp_path, exe):
    node = exe.removesuffix('_node')
    bad = tmp_path / 'bad.yaml'
    key = 'leak_rate: -1.0' if node == 'affect' else 'tau_min: -1.0'
    bad.write_text(f'{node}:\n  ros__parameters:\n    {key}\n')
    proc = start_process([executable(exe), '--ros-args', '--params-file', str(bad)])
    out, _ = proc.communicate(timeout=30.0)
    assert proc.returncode == 2, out
    name = key.split(':')[0]
    assert f"parameter '{name}' is -1.0, below 0" in out, out


@pytest.mark.parametrize('content, fragment', [
    ('decision:\n  ros__parameters:\n    tau_mni: 1.0\n', 'has no parameter(s) tau_mni'),
    ('decision:\n  ros__parameters:\n    seed: [1, 2\n', "Couldn't parse params file"),
])
def test_a_broken_params_file_exits_non_zero(tmp_path, content, fragment):
    bad = tmp_path / 'bad.yaml'
    bad.write_text(content)
    proc = start_process([executable('decision_node'), '--ros-args', '--params-file', str(bad)])
    out, _ = proc.communicate(timeout=30.0)
    assert proc.returncode == 2, out
    assert fragment in out, out


def test_a_node_exits_cleanly_on_ctrl_c():
    proc = start_process(node_argv('affect_node'))
    deadline = time.monotonic() + 20
    line = ''
    while 'ready' not in line and time.monotonic() < deadline:
        line = proc.stdout.readline()
    assert 'ready' in line
    out = stop_process(proc)
    assert proc.returncode == 0, out
