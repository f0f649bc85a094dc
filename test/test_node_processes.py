"""The decision scenario with each node in its own process, started from its executable."""

import os
from pathlib import Path
import signal
import sys
import time
import uuid

import numpy as np
import pytest
from rcl_interfaces.srv import GetParameters
from std_srvs.srv import Trigger
import yaml

from harness import (
    CONFIG,
    executable,
    Graph,
    Recorder,
    replay_choices,
    REPO,
    start_process,
    started_processes,
    stop_process,
)
from neony_ros import names
from neony_ros.config.registry import GRAPH
from neony_ros.launch import installed_executables
from neony_ros.model.affect import Affect, AffectConfig
from neony_ros.model.learning import steady_state_q
from neony_ros.names import Outcome
from neony_ros.ros import topics as ifc
from neony_ros.ros.counting import parse_published
from neony_ros.ros.process import TEARDOWN_S

REACH_P, WALK_P = 0.7, 0.5
# Enough trials for the learned Q to settle within its statistical tolerance (which widens as
# 1/sqrt of the trials, so the check is as strict at any count); more only cost time.
N_TRIALS = 1500


@pytest.fixture
def processes():
    yield from started_processes(check_exit=True)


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
    ('decision:\n  ros__parameters:\n    seed: [1, 2\n', 'is not YAML at line 4.'),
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


# A node whose DDS teardown never returns (what Fast DDS 2.14's participant deletion can do).
STUCK_NODE = """
import time
from std_msgs.msg import Int32
from neony_ros.ros.counting import CountedNode
from neony_ros.ros.process import run_node

class Stuck(CountedNode):
    def __init__(self):
        super().__init__('stuck')
        self.create_publisher(Int32, 'stuck_count', 1).publish(Int32(data=1))
        print('ready', flush=True)

    def destroy_node(self):
        time.sleep(60)

raise SystemExit(run_node(Stuck))
"""


def test_a_node_whose_teardown_hangs_still_exits_within_the_bound_with_its_counts():
    proc = start_process([sys.executable, '-c', STUCK_NODE])
    deadline = time.monotonic() + 20
    line = ''
    while 'ready' not in line and time.monotonic() < deadline:
        line = proc.stdout.readline()
    assert 'ready' in line
    t0 = time.monotonic()
    out = stop_process(proc, timeout_s=TEARDOWN_S + 10)
    took = time.monotonic() - t0
    assert proc.returncode == 1, out            # not 0: the teardown did not complete
    assert took < TEARDOWN_S + 5, (took, out)   # without the bound: killed after 10 s
    assert parse_published(out)['/stuck_count'] == 1, out
    assert 'destroy_node' in out, out           # the traceback says where it hung


def test_an_unknown_executor_choice_exits_2_with_one_sentence():
    proc = start_process(node_argv('affect_node'), env_extra={'NEONY_EXECUTOR': 'fast'})
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 2, out
    assert "NEONY_EXECUTOR='fast' is not an executor; allowed: lean, rclpy." in out


def harness_argv(*extra):
    return [sys.executable, f'{REPO}/test/harness.py', '--reach-p', str(REACH_P),
            '--walk-p', str(WALK_P), *extra]


def test_a_restarted_affect_node_is_recovered_and_trials_go_on(processes):
    first_affect = start_process(node_argv('affect_node'))
    processes(node_argv('decision_node', 'input_timeout_s:=20.0'))
    processes(harness_argv('--distance', '0.1'))
    graph = Graph()
    # Each state with the time its publisher sent it: the killed node's last states can still
    # be on their way when the new node starts, and only the send time tells them apart.
    sent = []
    graph.probe.create_subscription(
        ifc.AFFECT_STATE.type, ifc.AFFECT_STATE.name,
        lambda msg, info: sent.append((info['source_timestamp'], msg)), ifc.AFFECT_STATE.qos)
    try:
        log = Recorder(graph.probe, ifc.OUTCOME)
        client = graph.probe.create_client(Trigger, ifc.DECISION_ACT.name)
        before = [graph.call(client, Trigger.Request(), 30.0).message for _ in range(20)]
        first_affect.kill()  # a crash: no clean shutdown
        first_affect.communicate(timeout=10.0)
        killed_ns = time.time_ns()
        processes(node_argv('affect_node'))
        # The first trial after the restart waits for the new node: within one input timeout.
        after = [graph.call(client, Trigger.Request(), 30.0).message for _ in range(20)]
        assert graph.spin_until(lambda: any(m.data[0] == 40 for _, m in sent), 10.0)
    finally:
        stop_process(first_affect)
        graph.close()
    assert set(before + after) <= {'reach', 'walk', 'none'}, before + after
    # The restarted node starts afresh (frustration 0) and integrates every outcome from its
    # first on: trial 21's, or trial 20's when the decision saw the fresh node before trial 21
    # and sent it again. Its frustration is exactly the model's sequence from 0.
    states = [dict(zip(names.AFFECT_STATE_FIELDS, m.data)) for t_ns, m in sent if t_ns > killed_ns]
    # Its own start-up state (run 0) may be overtaken by the resent outcome; where seen, it
    # is frustration 0. The echoes below prove the fresh start either way.
    fresh = [s for s in states if s['run'] == 0]
    assert all(s['frustration'] == 0.0 for s in fresh), fresh[:3]
    outcomes = {}
    for m in log.messages[ifc.OUTCOME.name]:
        outcomes[m.data[0]] = Outcome(m.data[1])  # copies sent again have the same trial
    assert sorted(outcomes) == list(range(1, 41))
    echoes = {}
    for s in states:
        if s['run'] != 0:
            echoes.setdefault(int(s['trial']), s['frustration'])
    first = min(echoes)
    assert first in (20, 21), sorted(echoes)
    model = Affect(AffectConfig())
    for trial in range(first, 41):
        model.update(outcomes[trial])
        assert echoes[trial] == pytest.approx(model.frustration, abs=1e-12), trial


def test_a_default_qos_distance_publisher_started_after_the_decision_node_is_heard(processes):
    processes(node_argv('affect_node'))
    processes(node_argv('decision_node'))
    graph = Graph()
    try:
        client = graph.probe.create_client(Trigger, ifc.DECISION_ACT.name)
        assert graph.spin_until(client.service_is_ready, 20.0), 'the decision node never came up'
        processes(harness_argv('--plain-distance', '0.1'))  # a plain client, default QoS
        response = graph.call(client, Trigger.Request(), 30.0)
    finally:
        graph.close()
    assert response.message in ('reach', 'walk', 'none'), response.message


def shared_params_file(tmp_path, section_extra=None):
    """Write the shipped params file plus a ``/**`` section (use_sim_time, seed); return it.

    Each node's own ``seed`` is taken out, so the shared one applies where a node has one. The
    recorder records into ``tmp_path`` (its default output, runs/<date-time>/bag under the
    current folder, would be the working tree).
    """
    with open(CONFIG) as f:
        data = yaml.safe_load(f)
    for section in data.values():
        section['ros__parameters'].pop('seed', None)
    data['recorder']['ros__parameters']['output'] = str(tmp_path / 'bag')
    node, key = section_extra or (None, None)
    if node:
        data[node]['ros__parameters'][key] = 1.0
    data = {'/**': {'ros__parameters': {'use_sim_time': True, 'seed': 3}}, **data}
    path = tmp_path / 'shared.yaml'
    path.write_text(yaml.safe_dump(data))
    return str(path)


NODE_NAMES = [n.name for n in GRAPH if n.executable in installed_executables()]


def test_a_shared_params_file_with_wildcard_keys_starts_every_node(tmp_path, processes):
    params_file = shared_params_file(tmp_path)
    procs = {node: processes([executable(f'{node}_node'), '--ros-args', '--params-file',
                              params_file]) for node in NODE_NAMES}
    graph = Graph()
    try:
        clients = {node: graph.probe.create_client(GetParameters, f'/{node}/get_parameters')
                   for node in NODE_NAMES}
        values = {}
        for node, client in clients.items():
            names = ['use_sim_time'] + (['seed'] if node in SEEDED else [])
            response = graph.call(client, GetParameters.Request(names=names), 60.0)
            values[node] = [v.bool_value if v.type == 1 else v.integer_value
                            for v in response.values]
    finally:
        graph.close()
    for node, proc in procs.items():
        assert proc.poll() is None, f'{node} exited'
    for node, got in values.items():
        assert got == [True] + ([3] if node in SEEDED else []), node


SEEDED = {n.name for n in GRAPH if n.seeded}


@pytest.mark.parametrize('node', NODE_NAMES)
def test_a_misspelt_key_in_a_node_s_own_section_still_exits_2(tmp_path, node):
    params_file = shared_params_file(tmp_path, (node, 'learning_rat'))
    proc = start_process([executable(f'{node}_node'), '--ros-args', '--params-file',
                          params_file])
    out, _ = proc.communicate(timeout=60.0)
    assert proc.returncode == 2, out
    errors = [line for line in out.splitlines() if line.startswith('error:')]
    assert len(errors) == 1 and f"node '{node}' has no parameter(s) learning_rat" in errors[0], \
        out


def test_a_misspelt_p_argument_still_exits_2():
    proc = start_process([executable('affect_node'), '--ros-args', '-p', 'leak_rat:=1.0'])
    out, _ = proc.communicate(timeout=30.0)
    assert proc.returncode == 2, out
    assert "node 'affect' has no parameter(s) leak_rat" in out, out


@pytest.mark.parametrize('how', ['released', 'withdrawn', 'ctrl_c'])
def test_a_gated_node_joins_the_graph_only_when_released(how, tmp_path):
    """neony_launch starts a run's processes behind a gate while it looks at the domain.

    Held, a node is not on the graph; released (its go line), it starts; withdrawn (end of
    input) or Ctrl-C'd while held, it exits 0 without ever having joined.
    """
    from neony_ros.launch.processes import Launcher
    graph = Graph()
    # A name of its own, every time: no other test's node (nor an earlier run of this one,
    # whose participant the graph may still list for a moment) can be taken for it.
    name = f'gated_affect_{uuid.uuid4().hex[:8]}'
    launcher = Launcher(Path(CONFIG), domain_id=int(os.environ['ROS_DOMAIN_ID']),
                        extra_args=['-r', f'__node:={name}'], log_dir=tmp_path)
    try:
        launcher.start('affect_node', name, gated=True)
        graph.spin_until(lambda: False, 1.5)
        assert name not in graph.probe.get_node_names()
        assert launcher.failed() is None  # waiting, not gone
        if how == 'released':
            launcher.release(['affect_node'])
            # Up is built, not only visible: its name is on the graph while its constructor
            # still runs, and a stop then ends it before its 'ready' (seen under load).
            log = tmp_path / f'{name}.log'
            assert graph.spin_until(lambda: name in graph.probe.get_node_names()
                                    and 'ready' in log.read_text(), 20.0)
        elif how == 'ctrl_c':
            launcher.procs['affect_node'].send_signal(signal.SIGINT)
            launcher.procs['affect_node'].wait(timeout=10)
        assert launcher.stop(grace_s=10.0) == 0
        log = (tmp_path / f'{name}.log').read_text()
        assert ('ready' in log) is (how == 'released'), log
        assert launcher.procs['affect_node'].returncode == 0, log
    finally:
        launcher.stop(grace_s=5.0)
        graph.close()
