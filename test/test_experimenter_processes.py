"""The experimenter with every node in its own process, started from its executable."""

from collections import deque
import time

import numpy as np
import pytest
from std_msgs.msg import Float64

from harness import (
    CONFIG,
    executable,
    Graph,
    Recorder,
    start_process,
    started_processes,
    stop_process,
)
from neony_ros.model.decision import DecisionConfig, distance_state
from neony_ros.model.protocol import ExperimenterConfig, robot_schedule
from neony_ros.ros import topics as ifc

N_TRIALS = 24
DELAY_S = 0.1
DELAYED_TOPIC = '/test/delayed_distance'


def node_argv(exe, *params):
    argv = [executable(exe), '--ros-args', '--params-file', CONFIG]
    for p in params:
        argv += ['-p', p]
    return argv


@pytest.fixture
def processes():
    yield from started_processes(check_exit=False)


class DelayedRelay:
    """Republish the sim's /object/distance on another topic DELAY_S of wall time later."""

    def __init__(self, node):
        self.queue = deque()
        self.out = node.create_publisher(Float64, DELAYED_TOPIC, ifc.OBJECT_DISTANCE.qos)
        node.create_subscription(Float64, ifc.OBJECT_DISTANCE.name, self._on_distance,
                                 ifc.OBJECT_DISTANCE.qos)
        node.create_timer(0.005, self._flush)

    def _on_distance(self, msg):
        self.queue.append((time.monotonic() + DELAY_S, msg.data))

    def _flush(self):
        while self.queue and self.queue[0][0] <= time.monotonic():
            self.out.publish(Float64(data=self.queue.popleft()[1]))


def test_each_trial_acts_on_its_own_placement_when_the_distance_alternates(processes):
    """Close and far alternate every trial; the decision must learn in the trial's own state.

    The decision node hears the distance through a relay that delays it by DELAY_S (another
    process on a loaded machine can lag like this): the experimenter sees every placement
    first. With reward_none 1 and no elation every trial changes exactly one Q row: the row of
    the distance state the decision acted on, which must be the state of that trial's
    placement. A decision that acted on the previous placement's distance would be off in
    every trial (checked: without the acknowledgement wait, every trial is off).
    """
    experiment = {'epochs': 1, 'trials_per_epoch': N_TRIALS, 'onset_epoch': 1,
                  'switch_probability': 1.0, 'condition': 'no_elation', 'seed': 3}
    graph = Graph()
    try:
        log = Recorder(graph.probe, ifc.Q_VALUES, ifc.EXPERIMENT_TRIAL, ifc.EXPERIMENT_DONE)
        DelayedRelay(graph.probe)
        for argv in (node_argv('sim_node'), node_argv('reaching_node'),
                     node_argv('walking_node', 'step_budget:=2'), node_argv('affect_node'),
                     node_argv('decision_node', 'reward_none:=1.0', 'tau_min:=10000.0') + [
                         '-r', f'{ifc.OBJECT_DISTANCE.name}:={DELAYED_TOPIC}']):
            processes(argv)
        exp = processes(node_argv('experimenter_node', 'exit_when_done:=true',
                                  *[f'{k}:={v}' for k, v in experiment.items()]))
        assert graph.spin_until(lambda: log.messages[ifc.EXPERIMENT_DONE.name], 120.0), \
            stop_process(exp)
        assert graph.spin_until(
            lambda: len(log.messages[ifc.Q_VALUES.name]) == N_TRIALS + 1, 10.0)
        out = exp.communicate(timeout=20.0)[0]
        assert exp.returncode == 0, out
    finally:
        graph.close()
    assert [m.data for m in log.messages[ifc.EXPERIMENT_DONE.name]] == [True]
    assert len(log.messages[ifc.EXPERIMENT_TRIAL.name]) == N_TRIALS
    q = np.array([m.data for m in log.messages[ifc.Q_VALUES.name]]).reshape(-1, 6, 3)
    acted = [int(np.flatnonzero(np.any(b != a, axis=1))[0]) for a, b in zip(q, q[1:])]
    assert all(np.count_nonzero(np.any(b != a, axis=1)) == 1 for a, b in zip(q, q[1:]))
    edges = DecisionConfig().distance_bin_edges_m
    trials = robot_schedule(ExperimenterConfig(**experiment))
    placed = [distance_state(t.placed_distance_m, edges) for t in trials]
    assert len(set(placed)) == 2 and all(a != b for a, b in zip(placed, placed[1:]))
    assert acted == placed


def test_bad_protocol_condition_or_group_exits_2_with_one_sentence():
    for param, fragment in (('condition:=happy', "parameter 'condition' is 'happy'"),
                            ('protocol:=baby', "parameter 'protocol' is 'baby'"),
                            ('group:=toddler', "parameter 'group' is 'toddler'")):
        proc = start_process(node_argv('experimenter_node', param))
        out, _ = proc.communicate(timeout=30.0)
        assert proc.returncode == 2, out
        errors = [line for line in out.splitlines() if line.startswith('error:')]
        assert len(errors) == 1 and fragment in errors[0], out


def test_missing_peers_stop_the_run_with_one_sentence_and_exit_code_1():
    proc = start_process(node_argv('experimenter_node', 'start_timeout_s:=1.0'))
    out, _ = proc.communicate(timeout=30.0)
    assert proc.returncode == 1, out
    stopped = [line for line in out.splitlines() if 'run stopped:' in line]
    assert len(stopped) == 1 and '/walking/set_parameters is not available' in stopped[0], out
