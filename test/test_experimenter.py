"""The experimenter node through the real graph (sim, reaching, walking, affect, decision).

All six nodes run on one executor in this process; the runs are a few trials long. The
cross-process synchronisation test is in test_experimenter_processes.py.
"""

import numpy as np
import pytest
import yaml

from harness import CONFIG, Graph, Recorder, REPO
from neony_ros import params
from neony_ros.experiments.graph import overrides
from neony_ros.model.protocol import ExperimenterConfig, INFANT_DISTANCES_CM, robot_schedule
from neony_ros.nodes.affect import AffectNode
from neony_ros.nodes.decision import DecisionNode
from neony_ros.nodes.experimenter import ExperimenterNode
from neony_ros.nodes.reaching import ReachingNode
from neony_ros.nodes.sim import SimNode
from neony_ros.nodes.walking import WalkingNode
from neony_ros.ros import topics as ifc

TOPICS = (ifc.EXPERIMENT_EPOCH, ifc.EXPERIMENT_TRIAL, ifc.EXPERIMENT_CONDITION,
          ifc.EXPERIMENT_PROTOCOL, ifc.EXPERIMENT_DONE, ifc.EXPERIMENT_REACH_RATES, ifc.CHOICE)


def run(experimenter: dict, seed: int = 0, walking=None, timeout_s: float = 60.0,
        also=(), fails=False, inspect=None, affect=None, decision=None):
    """Run the whole graph in-process until the experimenter is done; return graph facts.

    ``also``: further topics to record; ``fails``: the run is expected to stop on an error;
    ``inspect(graph)`` runs at the end, before the graph is closed.
    """
    graph = Graph()
    try:
        ctx = graph.context
        sim = graph.add(SimNode(context=ctx, parameter_overrides=overrides({'seed': seed})))
        graph.add(ReachingNode(context=ctx))
        # A short step budget keeps the young robot's fruitless walks cheap in tests.
        walk = graph.add(WalkingNode(context=ctx, parameter_overrides=overrides(
            {'seed': seed, 'step_budget': 4, **(walking or {})})))
        affect = graph.add(AffectNode(context=ctx, parameter_overrides=overrides(affect or {})))
        decision = graph.add(DecisionNode(context=ctx, parameter_overrides=overrides(
            {'seed': seed, **(decision or {})})))
        log = Recorder(graph.probe, *TOPICS, *also)
        exp = graph.add(ExperimenterNode(context=ctx, parameter_overrides=overrides(
            {'seed': seed, **experimenter})))
        assert graph.spin_until(lambda: exp.done is not None, timeout_s), 'run not done'
        if fails:
            assert exp.done is False
            assert graph.spin_until(lambda: log.messages[ifc.EXPERIMENT_DONE.name], 5.0)
            return {'exp': exp, 'log': log.messages}
        assert exp.done, exp.failure
        assert graph.spin_until(lambda: log.messages[ifc.EXPERIMENT_DONE.name], 5.0)
        if exp.config.protocol == 'infant':
            assert graph.spin_until(lambda: log.messages[ifc.EXPERIMENT_REACH_RATES.name], 5.0)
        assert graph.spin_until(
            lambda: len(log.messages[ifc.CHOICE.name]) == len(exp.records), 5.0)
        if inspect is not None:
            inspect(graph)
        return {'exp': exp, 'log': log.messages, 'sim_mature': sim.robot.mature,
                'walking_mature': walk.config.mature, 'elation_mode':
                affect.affect.config.elation_mode, 'interest': decision.module.config.interest}
    finally:
        graph.close()


SHORT = {'epochs': 2, 'trials_per_epoch': 3, 'onset_epoch': 1}


def test_a_short_robot_run_publishes_epochs_trials_and_done_and_sets_the_onset():
    r = run({**SHORT, 'condition': 'elation'})
    log, exp = r['log'], r['exp']
    assert [m.data for m in log[ifc.EXPERIMENT_EPOCH.name]] == [1, 2]
    assert [list(m.data) for m in log[ifc.EXPERIMENT_TRIAL.name]] == [
        [e, t] for e in (1, 2) for t in (1, 2, 3)]
    assert [m.data for m in log[ifc.EXPERIMENT_PROTOCOL.name]] == ['robot']
    assert [m.data for m in log[ifc.EXPERIMENT_CONDITION.name]] == ['elation']
    assert [m.data for m in log[ifc.EXPERIMENT_DONE.name]] == [True]
    # every trial is one /decision/act, answered with one of the options
    assert [m.data for m in log[ifc.CHOICE.name]] == [ch for _, ch, _ in exp.records]
    # onset after epoch 1: walking (and the sim's tie) mature, the second epoch far only
    assert r['walking_mature'] and r['sim_mature']
    assert [t.label for t, _, _ in exp.records][3:] == ['far'] * 3
    assert r['elation_mode'] == 'on'
    assert r['interest'] == 0.0  # the robot protocol leaves the decision's interest alone


def test_the_first_placement_waits_for_place_subscribers_and_every_one_hears_it():
    # The probe's reader of /object/place is the second subscriber (as a recorder would be).
    r = run({'epochs': 1, 'trials_per_epoch': 2, 'condition': 'no_elation',
             'place_subscribers': 2}, also=(ifc.OBJECT_PLACE,))
    heard = r['log'][ifc.OBJECT_PLACE.name]
    assert len(heard) >= len(r['exp'].records) == 2


def test_fewer_place_subscribers_than_wanted_stop_the_run_with_one_sentence():
    r = run({'epochs': 1, 'trials_per_epoch': 2, 'condition': 'no_elation',
             'place_subscribers': 3, 'start_timeout_s': 1.0}, fails=True)
    assert r['exp'].failure == (
        '/object/place has 1 matched subscription(s) after 1 s; place_subscribers wants 3 (is '
        'sim_node running, and the recorder if one was counted?).')
    assert [m.data for m in r['log'][ifc.EXPERIMENT_DONE.name]] == [False]
    assert not r['exp'].records


def test_the_first_trial_waits_for_trial_subscribers_and_every_one_hears_every_tag():
    # The probe's reader pair of /experiment/trial counts 2 (as the launcher's and a recorder's).
    r = run({'epochs': 1, 'trials_per_epoch': 3, 'condition': 'no_elation',
             'trial_subscribers': 2})
    tags = [list(m.data) for m in r['log'][ifc.EXPERIMENT_TRIAL.name]]
    assert tags == [[1, 1], [1, 2], [1, 3]]


def test_more_trial_subscribers_than_subscribe_stop_the_run_with_one_sentence():
    r = run({'epochs': 1, 'trials_per_epoch': 2, 'condition': 'no_elation',
             'trial_subscribers': 5, 'start_timeout_s': 1.0}, fails=True)
    assert r['exp'].failure.startswith('/experiment/trial has ')
    assert r['exp'].failure.endswith(
        'matched subscription(s) after 1 s; trial_subscribers wants 5 (is the launcher or '
        'recorder that was counted running?).')
    assert not r['exp'].records


def test_trials_leave_no_dead_entity_in_any_callback_group():
    """Each wait's timer leaves its group again (rclpy 7.1 would keep it: ros2/rclpy#1356).

    Three timed waits per trial kept about 850 bytes per trial in the experimenter for good
    before (0.8 MiB per 1,000 trials in ``make soak``).
    """
    dead = {}

    def count(graph):
        for node in graph.nodes:
            groups = {node.default_callback_group} | {
                e.callback_group for kind in (node.subscriptions, node.clients, node.services,
                                              node.timers) for e in kind}
            dead[node.get_name()] = sum(ref() is None for group in groups
                                        for ref in group.entities)
    r = run({'epochs': 2, 'trials_per_epoch': 5, 'condition': 'no_elation'}, inspect=count)
    assert len(r['exp'].records) == 10
    assert dead and not any(dead.values()), dead


def test_no_elation_keeps_the_affect_node_off_and_an_onset_after_the_run_keeps_it_young():
    r = run({'epochs': 1, 'trials_per_epoch': 2, 'onset_epoch': 1, 'condition': 'no_elation'})
    assert r['elation_mode'] == 'off'
    assert not r['walking_mature'] and not r['sim_mature']


def test_the_same_seed_gives_the_same_choices_and_placements_through_the_nodes():
    config = {'epochs': 2, 'trials_per_epoch': 5, 'onset_epoch': 1, 'condition': 'no_elation'}
    a, b = run(config, seed=4)['exp'], run(config, seed=4)['exp']
    assert [ch for _, ch, _ in a.records] == [ch for _, ch, _ in b.records]
    assert [t for t, _, _ in a.records] == [t for t, _, _ in b.records]
    assert [t for t, _, _ in a.records] == robot_schedule(ExperimenterConfig(seed=4, **config))


def test_an_infant_run_publishes_reach_rates_per_distance_and_time():
    r = run({'protocol': 'infant', 'group': 'walker_without_help', 'infant_prior_trials': 2,
             'infant_repetitions': 1})
    log, exp = r['log'], r['exp']
    assert [m.data for m in log[ifc.EXPERIMENT_CONDITION.name]] == ['walker_without_help']
    assert [m.data for m in log[ifc.EXPERIMENT_EPOCH.name]] == [0, 1]
    msg = log[ifc.EXPERIMENT_REACH_RATES.name][-1]
    assert [d.label for d in msg.layout.dim] == [
        'distance_cm:' + ','.join(map(str, INFANT_DISTANCES_CM)), 'time:1']
    rates = np.array(msg.data).reshape(5, 1)
    test = [(int(t.label), ch) for t, ch, _ in exp.records if t.epoch == 1]
    for row, cm in enumerate(INFANT_DISTANCES_CM):
        shown = [ch for d, ch in test if d == cm]
        assert rates[row, 0] == pytest.approx(100.0 * shown.count('reach') / len(shown))
    assert not r['walking_mature'] and not r['sim_mature']  # seated: the tie stays on
    assert r['elation_mode'] == 'on'
    assert r['interest'] == exp.config.infant_interest > 0  # a 12-month-old's interest


def test_a_walker_is_seated_after_its_first_detected_elation_and_stays_elated(tmp_path):
    """Infant history 'life': the walker's elation is the detector's, carried into the test.

    A walking node that already knows the designed cycle (in its Q-table; a 1 deg execution
    error makes some walks fall) and a 1-outcome spell: walks got without frustration before
    them elate nobody; the life ends on the first walk got after a failure, and the seated
    test starts from that robot's own state, elated.
    """
    import json
    q = np.zeros((6, 6))
    for i in range(6):
        q[i, (i + 1) % 6] = 50.0  # P1 -> P2 -> ... -> P6 -> P1
    path = tmp_path / 'walker.json'
    path.write_text(json.dumps({'postures': ['P1', 'P2', 'P3', 'P4', 'P5', 'P6'],
                                'q': q.tolist()}))
    r = run({'protocol': 'infant', 'group': 'walker_with_help', 'infant_history': 'life',
             'epochs': 4, 'onset_epoch': 0, 'trials_per_epoch': 5, 'infant_repetitions': 1},
            walking={'q_table_file': str(path), 'step_budget': 60, 'execution_noise_deg': 1.0},
            decision={'tau_gain': 20.0},
            affect={'elation_mode': 'dynamic', 'spell_trials': 1}, timeout_s=240.0,
            also=(ifc.AFFECT_STATE,))
    exp, log = r['exp'], r['log']
    life = [(t, ch, ok) for t, ch, ok in exp.records if t.epoch == 0]
    test = [(t, ch, ok) for t, ch, ok in exp.records if t.epoch == 1]
    assert 1 <= len(life) < 20 and len(test) == 9
    assert life[-1][1:] == ('walk', True)  # the life ends on the walk that was got
    # The affect node's state after every trial: elated from that walk on, through the test.
    elated = [m.data[2] > 0.5 for m in log[ifc.AFFECT_STATE.name]
              if m.data[0] >= 1][:len(exp.records)]
    assert not any(elated[:len(life) - 1]) and all(elated[len(life) - 1:])
    assert not r['walking_mature'] and r['elation_mode'] == 'dynamic'


def test_the_infant_distances_scale_by_the_arm_length_read_from_the_mjcf():
    from neony_ros.physics.robot import arm_length_m, Robot
    assert arm_length_m(Robot().model) == pytest.approx(0.165)


def test_the_yaml_section_mirrors_the_defaults_and_the_docs_document_each_parameter():
    with open(CONFIG) as f:
        section = yaml.safe_load(f)['experimenter']['ros__parameters']
    assert section == params.defaults(ExperimenterConfig)
    with open(f'{REPO}/docs/nodes.md') as f:  # the experimenter's section of the node reference
        page = f.read().split('\n## experimenter_node (node `experimenter`)\n', 1)[1]
    page = page.split('\n## ', 1)[0]
    assert [n for n in params.specs(ExperimenterConfig) if f'| `{n}` |' not in page] == []


def test_the_protocol_study_prints_its_figures_for_a_tiny_budget():
    import subprocess
    import sys
    result = subprocess.run(
        [sys.executable, '-m', 'neony_ros.experiments.protocol_study', '--conditions',
         'no_elation', '--seeds', '1', '--epochs', '2', '--onset', '1', '--trials', '2',
         '--set', 'walking.step_budget=2'], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "changed from the defaults: {'walking': {'step_budget': 2}}" in result.stdout
    assert 'no_elation: after onset reach' in result.stdout
    assert 'wall per epoch young' in result.stdout
