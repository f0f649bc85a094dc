"""affect + decision + test module servers on one executor in one process.

Trials are fully seeded (the decision's softmax draws and the servers' success draws), so each
scenario gives the same numbers on every run; tolerances are stated against the closed form.
"""

import time

import numpy as np
import pytest
from rcl_interfaces.msg import Log
from std_msgs.msg import Float64, Int32MultiArray
from std_srvs.srv import Trigger

from harness import Graph, ModuleServers, publish_distance, Recorder, replay_choices
from neony_ros import names
from neony_ros.model.affect import Affect, AffectConfig
from neony_ros.model.decision import OPTIONS
from neony_ros.model.learning import steady_state_q
from neony_ros.names import Outcome
from neony_ros.nodes.affect import AffectNode
from neony_ros.nodes.decision import DecisionNode
from neony_ros.ros import topics as ifc
from neony_ros.ros.parameters import set_parameter

REACH_P, WALK_P = 0.7, 0.5
# With near-uniform choices (tau_min = 1e4) each option is tried about a third of the time.
UNIFORM = ['-p', 'decision:tau_min:=10000.0']


def run_trials(graph, n, timeout_s=10.0):
    """Call /decision/act n times; return the responses."""
    client = graph.probe.create_client(Trigger, ifc.DECISION_ACT.name)
    return [graph.call(client, Trigger.Request(), timeout_s) for _ in range(n)]


def make_graph(ros_args=(), reach_p=REACH_P, walk_p=WALK_P, distance=0.10, seed=1):
    graph = Graph(ros_args=ros_args)
    ctx = graph.context
    graph.affect = graph.add(AffectNode(context=ctx))
    graph.decision = graph.add(DecisionNode(context=ctx))
    graph.modules = graph.add(ModuleServers(reach_p, walk_p, seed, context=ctx))
    graph.distance_pub = publish_distance(graph.probe, distance)
    graph.spin_until(lambda: graph.decision.distance_m is not None, 5.0)
    return graph


@pytest.fixture
def graph_factory():
    graphs = []

    def factory(*args, **kwargs):
        graphs.append(make_graph(*args, **kwargs))
        return graphs[-1]
    yield factory
    for g in reversed(graphs):
        g.close()


def mean_q_over_second_half(q_messages, state):
    """Average the published Q-values of one state over the second half of the run."""
    table = np.array([m.data for m in q_messages]).reshape(len(q_messages), 6, 3)
    return table[len(table) // 2:, state, :].mean(axis=0)


# Enough trials for each option's Q to settle: the tolerance below is 3 standard errors of its
# late updates, as strict at any count; more trials only cost time.
N_TRIALS = 1500


@pytest.mark.parametrize('elation_mode', ['off', 'on'])
def test_learned_q_matches_the_closed_form(graph_factory, elation_mode):
    graph = graph_factory(UNIFORM + ['-p', f'affect:elation_mode:={elation_mode}'])
    log = Recorder(graph.probe, ifc.Q_VALUES, ifc.CHOICE)
    responses = run_trials(graph, N_TRIALS)
    assert graph.spin_until(lambda: len(log.messages[ifc.CHOICE.name]) == N_TRIALS, 5.0)
    choices = [r.message for r in responses]
    late = {o: choices[N_TRIALS // 2:].count(o) for o in OPTIONS}
    assert min(late.values()) > 0.8 * (N_TRIALS // 2) / 3, late  # about a third each
    alpha = 0.1
    alpha_neg = 0.0 if elation_mode == 'on' else alpha
    p_success = {'reach': REACH_P, 'walk': REACH_P * WALK_P}
    state = graph.decision.module.state_of(0.10)
    learned = mean_q_over_second_half(log.messages[ifc.Q_VALUES.name], state)
    for i, option in enumerate(('reach', 'walk')):
        p = p_success[option]
        expected = steady_state_q(p, 60, -30, alpha, alpha_neg)
        if elation_mode == 'on':
            tolerance = 0.5  # only positive errors: Q climbs to 60 and stays
        else:
            # Averaged over the second half, Q's error is essentially the sampling error of
            # the success rate over that option's n updates: 90*sqrt(p(1-p)/n). Allow 3 sd.
            tolerance = 3 * 90 * np.sqrt(p * (1 - p) / late[option])
        assert learned[i] == pytest.approx(expected, abs=tolerance), (option, learned)
    assert learned[2] == 0.0  # 'none' always earns 0
    # The response reports the outcome: success only when the chosen module succeeded.
    assert not any(r.success for r in responses if r.message == 'none')


def test_frustration_rises_under_repeated_failure_and_decays_under_success(graph_factory):
    # 'none' so costly that the robot keeps trying: every trial is a real failure or success.
    graph = graph_factory(['-p', 'decision:reward_none:=-1000.0'], reach_p=0.0, walk_p=0.0)
    log = Recorder(graph.probe, ifc.FRUSTRATION, ifc.SENSE_OF_CONTROL)
    failures = run_trials(graph, 30)
    assert graph.spin_until(lambda: len(log.messages[ifc.FRUSTRATION.name]) >= 31, 5.0)
    # The highest value, not the last to arrive: the affect node's first (latched) 0.0 can
    # reach a subscriber that started with the graph after the live values, through the
    # transient-local reader of interfaces.subscribe (every value arrives once, not in order).
    peak = max(m.data for m in log.messages[ifc.FRUSTRATION.name])
    graph.modules.p = {'reach': 1.0, 'walk': 1.0}
    successes = run_trials(graph, 30)
    assert graph.spin_until(lambda: len(log.messages[ifc.FRUSTRATION.name]) >= 61, 5.0)
    trace = [m.data for m in log.messages[ifc.FRUSTRATION.name]]
    # 'none' can only be picked before its first -1000 has been learned.
    assert sum(r.message == 'none' for r in failures + successes) <= 3
    assert peak > 0.95  # steady state of df/dt = -f + 1 under constant failure is 1
    assert trace[-1] < 0.05 < peak
    assert log.messages[ifc.SENSE_OF_CONTROL.name][-1].data > 0.95
    assert all(r.success for r in successes[5:])


def choice_sequence(seed, n=200):
    # Each run closes its graph before the next starts: nodes left alive on the same domain
    # would serve the next run's requests and hand it their (transient-local) affect history.
    graph = make_graph(['-p', f'decision:seed:={seed}', '-p', 'decision:tau_min:=20.0'])
    try:
        return [r.message for r in run_trials(graph, n)]
    finally:
        graph.close()


def test_equal_seeds_give_equal_choice_sequences():
    first, second = choice_sequence(7), choice_sequence(7)
    other = choice_sequence(8)
    assert first == second
    assert first != other
    assert len(set(first)) == 3


def test_a_missing_module_service_fails_the_trial_and_the_node_keeps_serving(graph_factory):
    graph = graph_factory(UNIFORM + ['-p', 'decision:module_timeout_s:=0.3'])
    graph.executor.remove_node(graph.modules)
    graph.modules.destroy_node()
    graph.nodes.remove(graph.modules)
    started = time.monotonic()
    responses = run_trials(graph, 12)
    elapsed = time.monotonic() - started
    tried = [r for r in responses if r.message != 'none']
    assert tried and not any(r.success for r in tried)
    assert elapsed < 0.3 * len(tried) + 3.0  # each failed trial ends at the timeout
    # Aborted trials are not learned from.
    assert graph.decision.module.q.values[graph.decision.module.state_of(0.1), :2].tolist() \
        == [0.0, 0.0]
    graph.modules = graph.add(ModuleServers(1.0, 1.0, context=graph.context))
    responses = run_trials(graph, 12)
    assert any(r.success for r in responses)


def test_a_module_that_never_answers_fails_the_trial_at_the_timeout(graph_factory):
    graph = graph_factory(['-p', 'decision:module_timeout_s:=0.3',
                           '-p', 'decision:reward_none:=-1000.0'])
    graph.modules.hang = True
    started = time.monotonic()
    responses = run_trials(graph, 4)
    elapsed = time.monotonic() - started
    tried = [r for r in responses if r.message != 'none']
    assert tried and not any(r.success for r in tried)
    assert elapsed < 0.3 * len(tried) + 3.0
    graph.modules.release()
    assert any(r.success for r in run_trials(graph, 10))


def test_every_choice_uses_the_affect_update_of_the_trial_before(graph_factory):
    # Frustration sets the temperature of every draw; had any trial used a stale
    # frustration, the graph's choices would part from the model's own replay.
    graph = graph_factory()
    choices = [r.message for r in run_trials(graph, 400)]
    assert choices == replay_choices(400, REACH_P, WALK_P)
    assert len(set(choices)) == 3


def test_a_trial_without_a_distance_is_refused(graph_factory):
    graph = Graph()
    try:
        graph.add(AffectNode(context=graph.context))
        graph.add(DecisionNode(context=graph.context))
        set_parameter(graph.nodes[-1], 'input_timeout_s', 0.2)
        started = time.monotonic()
        response = run_trials(graph, 1)[0]
        assert time.monotonic() - started < 5.0
        assert not response.success
        assert 'no /object/distance' in response.message
    finally:
        graph.close()


def test_elation_mode_changes_at_run_time_and_bad_values_are_refused(graph_factory):
    graph = graph_factory()
    log = Recorder(graph.probe, ifc.ELATION)
    assert set_parameter(graph.affect, 'elation_mode', 'on').successful
    assert graph.spin_until(
        lambda: log.messages[ifc.ELATION.name] and log.messages[ifc.ELATION.name][-1].data, 5.0)
    refused = set_parameter(graph.affect, 'elation_mode', 'maybe')
    assert not refused.successful
    assert "parameter 'elation_mode'" in refused.reason and "'dynamic'" in refused.reason
    refused = set_parameter(graph.decision, 'tau_min', -1.0)
    assert not refused.successful and 'tau_min' in refused.reason


def test_a_restarted_decision_node_s_first_trial_is_integrated_not_taken_for_a_copy(
        graph_factory):
    # Every outcome raises frustration ('none' too), so a skipped update would show.
    graph = graph_factory(['-p', 'affect:input_none:=1.0'], reach_p=0.0, walk_p=0.0)
    log = Recorder(graph.probe, ifc.AFFECT_STATE)
    run_trials(graph, 1)
    graph.executor.remove_node(graph.decision)
    graph.decision.destroy_node()
    graph.nodes.remove(graph.decision)
    graph.decision = graph.add(DecisionNode(context=graph.context))
    assert graph.spin_until(lambda: graph.decision.distance_m is not None, 5.0)
    run_trials(graph, 1)  # trial 1 again, of a new run
    run = graph.decision.run
    assert graph.spin_until(lambda: any(
        m.data[4] == run for m in log.messages[ifc.AFFECT_STATE.name]), 5.0)
    last = dict(zip(names.AFFECT_STATE_FIELDS, log.messages[ifc.AFFECT_STATE.name][-1].data))
    assert last['trial'] == 1 and last['run'] == run
    model = Affect(AffectConfig(input_none=1.0))
    model.update(Outcome.FAILURE)
    model.update(Outcome.FAILURE)
    assert last['frustration'] == pytest.approx(model.frustration, abs=1e-12)


def test_an_outcome_sent_again_is_integrated_once_and_echoed_again(graph_factory):
    graph = graph_factory()
    log = Recorder(graph.probe, ifc.AFFECT_STATE)
    assert graph.spin_until(lambda: log.messages[ifc.AFFECT_STATE.name], 5.0)
    pub = graph.probe.create_publisher(ifc.OUTCOME.type, ifc.OUTCOME.name, 10)
    assert graph.spin_until(lambda: pub.get_subscription_count() > 0, 5.0)
    for _ in range(2):
        pub.publish(Int32MultiArray(data=[1, int(Outcome.FAILURE), 42, 0]))
    assert graph.spin_until(lambda: len(log.messages[ifc.AFFECT_STATE.name]) >= 3, 5.0)
    states = [dict(zip(names.AFFECT_STATE_FIELDS, m.data))
              for m in log.messages[ifc.AFFECT_STATE.name][1:]]
    model = Affect(AffectConfig())
    model.update(Outcome.FAILURE)
    assert [(s['run'], s['trial']) for s in states] == [(42, 1), (42, 1)]
    assert [s['frustration'] for s in states] == [model.frustration] * 2


@pytest.mark.parametrize('distance', [-0.1, float('nan')])
def test_a_negative_or_nan_distance_refuses_the_trial_with_one_sentence(graph_factory, distance):
    graph = graph_factory(distance=distance)
    response = run_trials(graph, 1)[0]
    assert not response.success
    assert response.message.startswith(
        'object distance must be a finite non-negative number of metres'), response.message
    assert graph.decision.trial == 0  # nothing was run or learned


def test_a_malformed_or_unknown_outcome_is_ignored_with_one_sentence(graph_factory):
    graph = graph_factory()
    lines = []
    graph.probe.create_subscription(Log, '/rosout', lambda m: lines.append(m.msg), 100)
    pub = graph.probe.create_publisher(ifc.OUTCOME.type, ifc.OUTCOME.name, 10)
    assert graph.spin_until(lambda: pub.get_subscription_count() > 0, 5.0)
    pub.publish(Int32MultiArray(data=[1, 0, 7]))
    pub.publish(Int32MultiArray(data=[1, 5, 7, 0]))
    assert graph.spin_until(lambda: len([s for s in lines if s.startswith('ignored')]) == 2,
                            5.0), lines
    ignored = [s for s in lines if s.startswith('ignored')]
    assert ignored == [
        'ignored a /decision/outcome message with 3 values; expected [trial, outcome, run, '
        'state].',
        'ignored outcome 5 for trial 1; allowed: -1 failure, 0 none, 1 success.']
    assert (graph.affect.run, graph.affect.trial, graph.affect.affect.frustration) == (0, 0, 0.0)


def test_setting_a_read_only_parameter_at_run_time_is_refused(graph_factory):
    graph = graph_factory()
    refused = set_parameter(graph.decision, 'seed', 5)
    assert not refused.successful
    assert refused.reason == 'Trying to set a read-only parameter: seed.'
    assert graph.decision.module.config.seed == 0


def test_dynamic_elation_arises_from_a_frustrated_spell_overcome_and_blocks_negative_learning(
        graph_factory):
    # The paper's mechanism end to end on the nodes: failures build a frustrated spell, one
    # success ends it with a sudden drop, the affect node's detector makes the robot elated
    # for duration_trials outcomes, and during them the decision learns no failure.
    duration = 5
    graph = graph_factory(['-p', 'affect:elation_mode:=dynamic', '-p', 'affect:spell_trials:=6',
                           '-p', f'affect:duration_trials:={duration}',
                           '-p', 'affect:input_none:=1.0', '-p', 'decision:reward_none:=-1000.0'],
                          reach_p=0.0, walk_p=0.0)
    log = Recorder(graph.probe, ifc.AFFECT_STATE)
    state = graph.decision.module.state_of(0.10)
    q = graph.decision.module.q.values

    def trial(p):
        graph.modules.p = {'reach': p, 'walk': p}
        before = q[state].copy()
        response = run_trials(graph, 1)[0]
        # The affect node integrates the outcome after the answer: wait for it.
        assert graph.spin_until(lambda: graph.affect.trial == graph.decision.trial, 5.0)
        return response, before, q[state].copy()

    spell = [trial(0.0) for _ in range(6)]
    assert not any(r.success for r, _, _ in spell)
    assert graph.affect.affect.frustration > 0.9
    assert not graph.affect.affect.elated  # a spell alone is not elation
    success, _, _ = trial(1.0)
    assert success.success
    assert graph.affect.affect.elated  # the drop that ended the spell
    elated = [trial(0.0) for _ in range(duration)]
    tried = [(r, b, a) for r, b, a in elated if r.message != 'none']
    assert tried and not any(r.success for r, _, _ in tried)
    for _, before, after in elated:  # failures while elated are not learned
        assert (after[:2] >= before[:2]).all(), (before, after)
    assert not graph.affect.affect.elated  # it lasted duration_trials outcomes
    sober = [trial(0.0) for _ in range(4)]
    assert any((a[:2] < b[:2]).any() for _, b, a in sober)  # failures are learned again

    def by_trial():
        states = [dict(zip(names.AFFECT_STATE_FIELDS, m.data))
                  for m in log.messages[ifc.AFFECT_STATE.name]]
        return {int(s['trial']): s['elation'] for s in states if s['run'] == graph.decision.run}
    assert graph.spin_until(lambda: 16 in by_trial(), 5.0)
    by_trial = by_trial()
    assert [by_trial[k] for k in range(1, 17)] == [0.0] * 6 + [1.0] * duration + [0.0] * 5


def test_dynamic_elation_comes_from_getting_the_far_object_not_the_close_one(graph_factory):
    # The paper's elation on the nodes: far failures make a prolonged spell; reaching the close
    # object ends it without elation; getting the far object after the next spell elates.
    far, close = 0.40, 0.10
    graph = graph_factory(['-p', 'affect:elation_mode:=dynamic', '-p', 'affect:spell_trials:=4',
                           '-p', 'affect:duration_trials:=3', '-p', 'decision:tau_min:=10000.0'],
                          reach_p=0.0, walk_p=0.0, distance=far)

    def place(distance):
        graph.distance_pub.publish(Float64(data=distance))
        assert graph.spin_until(lambda: graph.decision.distance_m == distance, 5.0)

    def trial(p):
        graph.modules.p = {'reach': p, 'walk': p}
        response = run_trials(graph, 1)[0]
        assert graph.spin_until(lambda: graph.affect.trial == graph.decision.trial, 5.0)
        return response

    for _ in range(6):
        trial(0.0)
    assert graph.affect.affect.frustration > 0.9
    place(close)
    while not trial(1.0).success:  # 'none' may be drawn: the close object is got at last
        pass
    assert not graph.affect.affect.elated  # the close success ended the spell, unelated
    assert graph.affect.affect.triggers == 0
    place(far)
    for _ in range(6):
        trial(0.0)
    while not trial(1.0).success:
        pass
    assert graph.affect.affect.elated and graph.affect.affect.triggers == 1
