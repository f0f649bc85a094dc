"""A run's nodes in one process (``neony_launch --compose``, ``neony_container``).

Composition must change where the nodes run and nothing else: the same choices for the same
seed, the same topics in the bag, every message a node published in it, and the same stops
(Ctrl-C of a composed run: ``test_launch.py``, with the process-per-node form).
"""

import json
import os
from pathlib import Path

import pytest
from test_launch import _start_long_run, alive, bag_run, kill_child, run_launcher, SHORT, stop

from harness import CONFIG, executable, Graph, start_process
from neony_ros.bag import BagReader
from neony_ros.bench.soak import compare_counts
from neony_ros.launch.processes import CONTAINER, Launcher
from neony_ros.ros.counting import parse_published

RUN = 'robot-elation-seed0'


@pytest.fixture(scope='module')
def both(tmp_path_factory):
    """Run the same short run composed and with a process per node."""
    out = tmp_path_factory.mktemp('compose')
    composed = run_launcher(*SHORT, '--condition', 'elation', '--compose', '--no-report',
                            '--out', str(out / 'composed'))
    apart = run_launcher(*SHORT, '--condition', 'elation', '--no-report',
                         '--out', str(out / 'apart'))
    return out, composed, apart


def test_a_composed_run_chooses_as_a_process_per_node_run_and_records_the_same_topics(both):
    out, (code, text), (code_apart, text_apart) = both
    assert code == 0, text
    assert code_apart == 0, text_apart
    assert 'Traceback' not in text
    composed, apart = out / 'composed' / RUN, out / 'apart' / RUN
    a, b = bag_run(composed), bag_run(apart)
    assert a.done and a.n_trials == 4
    assert a.choices == b.choices and a.outcomes == b.outcomes
    with BagReader(composed / 'bag') as ra, BagReader(apart / 'bag') as rb:
        assert set(ra.topics) == set(rb.topics)
        for topic in ('/experiment/trial', '/decision/outcome', '/affect/state',
                      '/neony/motion_result/walking', '/neony/motion_result/reaching'):
            assert ra.topics[topic].message_count == rb.topics[topic].message_count, topic
    summary = json.loads((composed / 'summary.json').read_text())
    assert summary['finished'] and summary['bag_complete']
    assert list(summary['cpu_s']) == ['container']  # one process ran the nodes
    assert sorted(p.name for p in (composed / 'logs').iterdir()) == ['container.log']


def test_the_container_s_bag_holds_every_message_its_nodes_published_on_a_lossless_topic(both):
    out, (code, text), _ = both
    assert code == 0, text
    folder = out / 'composed' / RUN
    published = {'container': parse_published((folder / 'logs' / 'container.log').read_text())}
    assert published['container'] is not None
    with BagReader(folder / 'bag') as bag:
        in_bag = {topic: info.message_count for topic, info in bag.topics.items()}
    rows = compare_counts(published, in_bag)
    checked = {topic for topic, _kind, _n, _m, lossless, _ok in rows if lossless}
    assert {'/experiment/trial', '/decision/outcome', '/neony/motion_result/walking'} <= checked
    assert [r for r in rows if not r[5]] == []


def test_a_killed_container_is_named_with_the_nodes_it_hosted(tmp_path):
    proc, _ = _start_long_run(tmp_path, '--compose')
    try:
        host, out = kill_child(proc, 'neony_contain')
        assert (f'{CONTAINER} (nodes sim, reaching, walking, affect, decision, experimenter, '
                'recorder) was killed by SIGKILL') in out, out
        assert not alive(host)
    finally:
        stop(proc)


@pytest.mark.parametrize('argv, says', [
    ([], 'name the nodes to host'),
    (['sim_node', 'nope_node'], 'nope_node cannot be hosted; allowed: sim_node'),
    (['player_node'], 'player_node cannot be hosted'),
    (['affect_node', 'affect_node'], 'affect_node named twice'),
])
def test_neony_container_refuses_bad_node_lists_with_one_sentence(argv, says):
    proc = start_process([executable('neony_container'), *argv])
    out, _ = proc.communicate(timeout=30.0)
    assert proc.returncode == 2, out
    lines = [line for line in out.splitlines() if line.strip()]
    assert len(lines) == 1 and says in lines[0], out


def test_compose_belongs_to_experiment_runs():
    code, text = run_launcher('--trials', '2', '--compose')
    assert code == 2, text
    assert '--compose belongs to experiment runs' in text, text


def test_a_gated_container_builds_each_node_when_its_go_line_names_it(tmp_path):
    """A run releases its trial nodes first and the experimenter later: two go lines."""
    graph = Graph()
    names = {'affect': 'composed_affect', 'decision': 'composed_decision'}
    remaps = [arg for node, name in names.items() for arg in ('-r', f'{node}:__node:={name}')]
    launcher = Launcher(Path(CONFIG), domain_id=int(os.environ['ROS_DOMAIN_ID']),
                        extra_args=remaps, log_dir=tmp_path)

    def up():
        return set(graph.probe.get_node_names()) & set(names.values())
    try:
        launcher.start_container([('affect_node', 'affect', False),
                                  ('decision_node', 'decision', True)], gated=True)
        graph.spin_until(lambda: False, 1.5)
        assert not up() and launcher.failed() is None  # imported, waiting
        launcher.release(['affect_node'])
        assert graph.spin_until(lambda: up() == {'composed_affect'}, 20.0), up()
        graph.spin_until(lambda: False, 0.5)
        assert up() == {'composed_affect'}  # the other waits for its own line
        launcher.release(['decision_node'])
        assert graph.spin_until(lambda: up() == set(names.values()), 20.0), up()
        assert launcher.stop(first=['affect_node'], grace_s=10.0) == 0
        assert launcher.procs['affect_node'] is launcher.procs['decision_node']
        assert launcher.procs['affect_node'].returncode == 0
        assert list(launcher.cpu_s) == ['container']
    finally:
        launcher.stop(grace_s=5.0)
        graph.close()


def test_a_gated_container_withdrawn_before_its_go_exits_0_without_joining(tmp_path):
    launcher = Launcher(Path(CONFIG), domain_id=int(os.environ['ROS_DOMAIN_ID']),
                        log_dir=tmp_path)
    try:
        launcher.start_container([('affect_node', 'affect', False)], gated=True)
        assert launcher.stop(grace_s=10.0) == 0
        log = (tmp_path / 'container.log').read_text()
        assert 'ready' not in log and 'published per topic' not in log, log
    finally:
        launcher.stop(grace_s=5.0)
