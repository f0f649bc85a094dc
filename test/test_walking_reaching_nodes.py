"""sim + walking + reaching nodes on one executor: episodes learn through the real physics.

Everything runs through the topics and services (no shortcut into the Robot), except where a
test reads the sim's Robot to confirm what the physics did (a reset really stood it up again).
"""

import time

from geometry_msgs.msg import PointStamped
import numpy as np
import pytest
from std_srvs.srv import Trigger

from harness import Graph, Recorder
from neony_ros import names
from neony_ros.model.walking import POSTURE_NAMES, REWARD_TERMS, WalkingConfig
from neony_ros.nodes.reaching import ReachingNode
from neony_ros.nodes.sim import SimNode
from neony_ros.nodes.walking import WalkingNode
from neony_ros.params import UsageError
from neony_ros.ros import topics as ifc
from neony_ros.ros.parameters import set_parameter

P3, P6 = POSTURE_NAMES.index('P3'), POSTURE_NAMES.index('P6')


def make_graph(ros_args=(), sim=True):
    graph = Graph(ros_args=list(ros_args))
    ctx = graph.context
    graph.sim = graph.add(SimNode(context=ctx)) if sim else None
    graph.walking = graph.add(WalkingNode(context=ctx))
    graph.reaching = graph.add(ReachingNode(context=ctx))
    graph.log = Recorder(graph.probe, ifc.WALKING_REWARD, ifc.WALKING_Q_TABLE,
                         ifc.OBJECT_DISTANCE, ifc.WALKING_TRANSITION, ifc.WALKING_EPISODE)
    graph.walk = graph.probe.create_client(Trigger, ifc.WALK.name)
    graph.reach = graph.probe.create_client(Trigger, ifc.REACH.name)
    # The Q-table is latched: the first message is the initial table.
    assert graph.spin_until(lambda: graph.log.messages[ifc.WALKING_Q_TABLE.name], 5.0)
    return graph


@pytest.fixture
def graphs():
    made = []

    def factory(*args, **kwargs):
        made.append(make_graph(*args, **kwargs))
        return made[-1]
    yield factory
    for g in reversed(made):
        g.close()


def tables(graph):
    return [np.array(m.data).reshape(6, 6) for m in graph.log.messages[ifc.WALKING_Q_TABLE.name]]


def rewards(graph):
    return [m.data for m in graph.log.messages[ifc.WALKING_REWARD.name]]


def test_a_walk_episode_runs_and_the_first_transition_is_the_td_update(graphs):
    graph = graphs(['-p', 'walking:step_budget:=6', '-p', 'walking:seed:=4',
                    '-p', 'walking:initial_q:=5.0'])
    response = graph.call(graph.walk, Trigger.Request(), 20.0)
    assert not response.success  # 6 transitions cannot cover 0.2 m
    steps = int(response.message.split(': ')[1].split(' steps')[0])
    assert graph.spin_until(lambda: len(rewards(graph)) == steps, 5.0)
    q = tables(graph)
    assert len(q) == steps + 1
    changed = np.argwhere(q[1] != q[0])
    assert len(changed) == 1
    state, action = changed[0]
    assert state == P6  # the stand pose is settled P6: the node classified the legs
    c = WalkingConfig()
    terminal = steps == 1  # only a fall can end a 6-step episode at its first transition
    target = rewards(graph)[0] + (0.0 if terminal else c.discount * q[0][action].max())
    expected = q[0][state, action] + c.learning_rate * (target - q[0][state, action])
    assert q[1][state, action] == pytest.approx(expected, abs=1e-12)
    assert set(rewards(graph)) <= {0.0, 10.0, -3.0, -30.0}


def test_a_fall_is_punished_by_minus_30_and_resets_the_robot(graphs):
    graph = graphs(['-p', 'walking:temperature:=0.001', '-p', 'walking:step_budget:=3'])
    graph.walking.learner.q.values[P6, P3] = 100.0  # P6 -> P3 falls (gait.FALLING_TRANSITIONS)
    response = graph.call(graph.walk, Trigger.Request(), 20.0)
    assert not response.success
    assert 'fell: 1 steps' in response.message, response.message
    assert graph.spin_until(lambda: rewards(graph), 5.0)
    assert rewards(graph) == [-30.0]
    alpha = WalkingConfig().learning_rate
    assert tables(graph)[-1][P6, P3] == pytest.approx(100.0 + alpha * (-30.0 - 100.0))
    robot = graph.sim.robot
    assert not robot.fallen() and abs(robot.forward_position_m()) < 0.01
    # The next episode starts from the reset stand pose (P6) and walks without falling first.
    graph.walking.learner.q.values[P6, POSTURE_NAMES.index('P1')] = 200.0
    n = len(rewards(graph))
    graph.call(graph.walk, Trigger.Request(), 20.0)
    assert graph.spin_until(lambda: len(rewards(graph)) > n, 5.0)
    assert rewards(graph)[n] == 10.0  # P6 -> P1, the weight shift: +4.9 cm


def test_an_immature_robot_tries_but_makes_no_progress(graphs):
    graph = graphs(['-p', 'walking:step_budget:=12', '-p', 'walking:temperature:=1000.0'])
    assert set_parameter(graph.walking, 'mature', False).successful
    response = graph.call(graph.walk, Trigger.Request(), 20.0)
    assert not response.success
    assert graph.sim.get_parameter('mature').value is False  # forwarded to the sim
    assert response.message.startswith('no progress: 12 steps, advanced +0.00'), \
        response.message
    assert graph.spin_until(lambda: len(rewards(graph)) == 12, 5.0)
    assert rewards(graph) == [0.0] * 12  # no progress, no fall (random postures, tied torso)
    assert set_parameter(graph.walking, 'mature', True).successful
    graph.call(graph.walk, Trigger.Request(), 20.0)
    assert graph.sim.get_parameter('mature').value is True


def test_without_a_sim_node_the_episode_fails_clearly_and_quickly(graphs):
    graph = graphs(['-p', 'walking:motion_timeout_s:=0.5', '-p', 'reaching:motion_timeout_s:=0.5'],
                   sim=False)
    start = time.monotonic()
    response = graph.call(graph.walk, Trigger.Request(), 5.0)
    assert not response.success
    assert 'service /sim/set_parameters is not available' in response.message
    reach = graph.call(graph.reach, Trigger.Request(), 5.0)
    assert not reach.success and 'is sim_node running?' in reach.message, reach.message
    assert time.monotonic() - start < 3.0
    assert rewards(graph) == []


def place(graph, distance_m):
    pub = graph.probe.create_publisher(ifc.OBJECT_PLACE.type, ifc.OBJECT_PLACE.name,
                                       ifc.OBJECT_PLACE.qos)
    assert graph.spin_until(lambda: pub.get_subscription_count() > 0, 5.0)
    x = graph.sim.robot.torso_position()[0] + distance_m
    pub.publish(PointStamped(point=PointStamped().point.__class__(x=x, y=0.0, z=0.375)))
    distances = graph.log.messages[ifc.OBJECT_DISTANCE.name]
    assert graph.spin_until(
        lambda: distances and abs(distances[-1].data - distance_m) < 1e-6, 5.0)


@pytest.mark.parametrize('distance_m, touched', [(0.14, True), (0.17, True), (0.20, True),
                                                 (0.25, False), (0.35, False)])
def test_a_reach_touches_close_objects_and_not_far_ones(graphs, distance_m, touched):
    graph = graphs()
    place(graph, distance_m)
    response = graph.call(graph.reach, Trigger.Request(), 20.0)
    assert response.success is touched, response.message
    # The arms came back to rest and the robot still stands.
    arms = graph.sim.robot.targets()
    assert arms['left_shoulder_pitch'] == pytest.approx(0.0)
    assert not graph.sim.robot.fallen()


def test_the_q_table_is_saved_after_an_episode_and_loaded_by_a_new_node(graphs, tmp_path):
    path = tmp_path / 'walking_q.json'
    graph = graphs(['-p', f'walking:q_table_file:={path}', '-p', 'walking:step_budget:=3',
                    '-p', 'walking:initial_q:=5.0'])
    graph.call(graph.walk, Trigger.Request(), 20.0)
    assert path.exists()
    learned = graph.walking.learner.q.values.copy()
    assert not np.array_equal(learned[~np.eye(6, dtype=bool)], np.full(30, 5.0))
    reloaded = WalkingNode(context=graph.context)
    try:
        np.testing.assert_array_equal(reloaded.learner.q.values, learned)
    finally:
        reloaded.destroy_node()


@pytest.mark.parametrize('content, why', [
    ('{"postures": ["P1"], "q": []}', "its postures are ['P1'], not"),
    ('not json', 'Expecting value'),
])
def test_a_q_table_file_that_cannot_be_loaded_is_refused_with_one_sentence(tmp_path, content,
                                                                            why):
    path = tmp_path / 'walking_q.json'
    path.write_text(content)
    graph = Graph(ros_args=['-p', f'walking:q_table_file:={path}'])
    try:
        with pytest.raises(UsageError) as info:
            WalkingNode(context=graph.context)
        sentence = str(info.value)
        assert sentence.startswith(f"parameter 'q_table_file': cannot load '{path}': ")
        assert why in sentence and '\n' not in sentence
    finally:
        graph.close()


def walk_run(seed: int, episodes: int = 4):
    """Run seeded walking episodes in a fresh graph; return (messages, final Q-table)."""
    graph = make_graph(['-p', f'walking:seed:={seed}', '-p', 'walking:step_budget:=12'])
    try:
        messages = [graph.call(graph.walk, Trigger.Request(), 30.0).message
                    for _ in range(episodes)]
        assert graph.spin_until(lambda: len(tables(graph)) > 1, 5.0)
        return messages, graph.walking.learner.q.values.copy()
    finally:
        graph.close()


def test_equal_seeds_give_equal_walking_episodes_and_q_tables():
    first, second, other = walk_run(3), walk_run(3), walk_run(4)
    assert first[0] == second[0]
    np.testing.assert_array_equal(first[1], second[1])
    assert first[0] != other[0] or not np.array_equal(first[1], other[1])


def fields(msg, names):
    """Read a labelled Float64MultiArray into a dict, checking its label."""
    assert msg.layout.dim[0].label == ','.join(names)
    return dict(zip(names, msg.data))


def test_each_transition_and_episode_is_published_as_labelled_data(graphs):
    """Reward terms per transition and the episode summary are data, not a sentence to parse."""
    graph = graphs(['-p', 'walking:step_budget:=6', '-p', 'walking:seed:=2'])
    response = graph.call(graph.walk, Trigger.Request(), 20.0)
    episodes = graph.log.messages[ifc.WALKING_EPISODE.name]
    assert graph.spin_until(lambda: episodes, 5.0)
    summary = fields(episodes[-1], names.WALKING_EPISODE_FIELDS)
    steps = int(summary['steps'])
    assert f'{steps} steps' in response.message
    assert bool(summary['success']) is response.success
    transitions = graph.log.messages[ifc.WALKING_TRANSITION.name]
    assert graph.spin_until(lambda: len(transitions) == steps, 5.0)
    rows = [fields(m, names.WALKING_TRANSITION_FIELDS) for m in transitions]
    assert [r['step'] for r in rows] == list(range(1, steps + 1))
    assert [r['reward'] for r in rows] == rewards(graph)
    for r in rows:
        assert r['reward'] == sum(r[k] for k in names.WALKING_REWARD_TERMS)
    assert sum(r['reward'] for r in rows) == summary['return']
    assert rows[-1]['advance_m'] == summary['advance_m']
    assert names.WALKING_REWARD_TERMS == REWARD_TERMS  # the model's terms, in the same order
    # The practice before this (first, mature) episode and the execution error it had.
    assert summary['practice'] == 0.0
    assert summary['noise_deg'] == pytest.approx(WalkingConfig().execution_noise_deg)


def test_mature_walks_are_practice_that_shrinks_the_error_and_the_q_file_keeps_it(graphs,
                                                                                   tmp_path):
    path = tmp_path / 'walking_q.json'
    graph = graphs(['-p', 'walking:step_budget:=3', '-p', f'walking:q_table_file:={path}'])
    for _ in range(2):
        graph.call(graph.walk, Trigger.Request(), 20.0)
    episodes = graph.log.messages[ifc.WALKING_EPISODE.name]
    assert graph.spin_until(lambda: len(episodes) == 2, 5.0)
    rows = [fields(m, names.WALKING_EPISODE_FIELDS) for m in episodes]
    assert [r['practice'] for r in rows] == [0.0, 1.0]
    assert rows[1]['noise_deg'] < rows[0]['noise_deg']
    assert graph.walking.learner.execution.practice == 2
    reloaded = WalkingNode(context=graph.context)
    try:
        assert reloaded.learner.execution.practice == 2  # a trained walker keeps its practice
    finally:
        reloaded.destroy_node()
    assert set_parameter(graph.walking, 'mature', False).successful  # young legs
    graph.call(graph.walk, Trigger.Request(), 20.0)
    assert graph.spin_until(lambda: len(episodes) == 3, 5.0)
    young = fields(episodes[-1], names.WALKING_EPISODE_FIELDS)
    assert young['practice'] == 2.0 and graph.walking.learner.execution.practice == 2


def test_setting_walking_mature_reaches_the_sim_at_once_without_a_walk(graphs):
    """The onset (and its reverse) is forwarded when the parameter changes, acknowledged."""
    graph = graphs(['-p', 'walking:mature:=false'])
    # Start-up: the walking node's value reaches the sim without any walk.
    assert graph.spin_until(lambda: graph.sim.get_parameter('mature').value is False, 5.0)
    assert graph.spin_until(lambda: graph.walking.sim_mature is False, 5.0)
    assert graph.sim.robot.mature is False
    assert set_parameter(graph.walking, 'mature', True).successful
    assert graph.spin_until(lambda: graph.sim.get_parameter('mature').value is True, 5.0)
    assert graph.sim.robot.mature is True
    assert graph.spin_until(lambda: graph.walking.sim_mature is True, 5.0)
    assert rewards(graph) == []  # no walk happened


@pytest.mark.parametrize('distance_m', [0.17, 0.40])
def test_a_young_robot_gets_no_result_from_walking_and_stops_after_the_stall_limit(
        graphs, distance_m):
    """Close or far, an immature walk fails, in stall_transitions moves, not the budget."""
    graph = graphs(['-p', 'walking:mature:=false', '-p', 'sim:mature:=false'])
    place(graph, distance_m)
    response = graph.call(graph.walk, Trigger.Request(), 30.0)
    c = WalkingConfig()
    assert not response.success, response.message
    assert response.message.startswith(f'no progress: {c.stall_transitions} steps'), \
        response.message
    assert c.stall_transitions < c.step_budget
    # The reach after it would touch at 0.17 m: walking itself is what gives no result.
    if distance_m < 0.2:
        assert graph.call(graph.reach, Trigger.Request(), 20.0).success


def _waited_topics(node) -> set:
    """Return the topics of a node's subscriptions that its executor wakes it for."""
    return {s.topic_name for s in node.subscriptions
            if not isinstance(s.callback_group, ifc.Polled)}


def test_each_module_hears_only_its_own_motions_and_never_the_latched_state(graphs):
    """A walk's results reach the walking node alone, a reach's the reaching node alone.

    Neither module is woken by /neony/joint_targets or /object/pose (read when needed), and
    nothing of theirs goes to the shared /neony/motion_result.
    """
    graph = graphs()
    log = Recorder(graph.probe, *ifc.MOTION_RESULTS.values())
    assert graph.spin_until(log.connected, 5.0)
    place(graph, 0.17)
    assert graph.call(graph.reach, Trigger.Request(), 20.0).success
    graph.call(graph.walk, Trigger.Request(), 60.0)
    by_topic = {name: {m.name.split('/')[1] for m in msgs}
                for name, msgs in log.messages.items()}
    assert by_topic == {ifc.MOTION_RESULT.name: set(),
                        '/neony/motion_result/walking': {'walking'},
                        '/neony/motion_result/reaching': {'reaching'}}
    for node, own in ((graph.walking, 'walking'), (graph.reaching, 'reaching')):
        waited = _waited_topics(node)
        assert f'/neony/motion_result/{own}' in waited
        assert not waited & {ifc.MOTION_RESULT.name, ifc.JOINT_TARGETS.name,
                             ifc.OBJECT_POSE.name, *ifc.MOTION_RESULTS} - {
            f'/neony/motion_result/{own}'}
