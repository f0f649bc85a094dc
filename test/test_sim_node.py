"""sim_node in-process (one SingleThreadedExecutor): lockstep timing, commands, contact, falls.

Every check runs the real MuJoCo physics through the node's topics and services, the way the
walking and reaching modules will use it.
"""

from dataclasses import replace
import math

from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PointStamped
import numpy as np
import pytest
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from harness import Graph, Recorder
from neony_ros import joints, names
from neony_ros.model.reaching import reach_motion, ReachingConfig, return_motion
from neony_ros.nodes import sim as sim_node
from neony_ros.nodes.sim import SimNode
from neony_ros.params import UsageError
from neony_ros.physics import gait
from neony_ros.physics.robot import Robot
from neony_ros.ros import topics as ifc
from neony_ros.ros.parameters import set_parameter

ARMS_ONLY = ReachingConfig(lean_deg=0.0)  # the predefined reach without the lean
STATE_TOPICS = (ifc.CLOCK, ifc.JOINT_STATES, ifc.ODOM, ifc.TOUCH, ifc.FALLEN,
                ifc.OBJECT_POSE, ifc.OBJECT_DISTANCE, ifc.REAL_TIME_FACTOR, ifc.JOINT_TARGETS,
                ifc.MOTION_RESULT)
LATCHED_TOPICS = (ifc.TOUCH, ifc.FALLEN, ifc.OBJECT_POSE, ifc.OBJECT_DISTANCE,
                  ifc.JOINT_TARGETS)


def ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def trajectory(names, times, positions) -> JointTrajectory:
    msg = JointTrajectory(joint_names=list(names))
    for t, row in zip(times, np.atleast_2d(positions)):
        sec, nanosec = divmod(round(t * 1e9), 1_000_000_000)
        msg.points.append(JointTrajectoryPoint(positions=[float(v) for v in row],
                                               time_from_start=Duration(sec=sec, nanosec=nanosec)))
    return msg


def as_sent(command):
    """Return a (names, times, positions) command with times as a JointTrajectory carries them.

    time_from_start is whole nanoseconds, so 2.9000000000000004 s arrives as 2.9 s; the
    Robot a test compares with must get the same times.
    """
    names, times, positions = command
    return names, np.array([round(t * 1e9) / 1e9 for t in times]), positions


class Sim:
    """A sim node with a probe that commands it and records everything it publishes."""

    def __init__(self, ros_args=()):
        self.graph = Graph(ros_args=ros_args)
        self.node = self.graph.add(SimNode(context=self.graph.context))
        probe = self.graph.probe
        self.log = Recorder(probe, *STATE_TOPICS)
        self.traj = probe.create_publisher(ifc.JOINT_TRAJECTORY.type, ifc.JOINT_TRAJECTORY.name,
                                           ifc.JOINT_TRAJECTORY.qos)
        self.place_pub = probe.create_publisher(ifc.OBJECT_PLACE.type, ifc.OBJECT_PLACE.name,
                                                ifc.OBJECT_PLACE.qos)
        self.reset_client = probe.create_client(Trigger, ifc.SIM_RESET.name)
        self.step_client = probe.create_client(Trigger, ifc.SIM_STEP.name)
        assert self.graph.spin_until(
            lambda: self.log.connected() and self.traj.get_subscription_count() > 0
            and self.place_pub.get_subscription_count() > 0
            and all(self.last(t) is not None for t in LATCHED_TOPICS), 10.0)

    def last(self, topic):
        msgs = self.log.messages[topic.name]
        return msgs[-1] if msgs else None

    def now_ns(self) -> int:
        return self.node.steps * self.node.dt_ns

    def final_states_at(self, end_ns):
        return [m for m in self.log.messages[ifc.JOINT_STATES.name]
                if ns(m.header.stamp) == end_ns]

    def move(self, names, times, positions, timeout_s=20.0):
        """Send one trajectory and spin until its final /joint_states; return that message."""
        start = self.now_ns()
        steps = max(1, round(float(np.asarray(times)[-1]) / self.node.robot.timestep_s))
        end = start + steps * self.node.dt_ns
        self.traj.publish(trajectory(names, times, positions))
        assert self.graph.spin_until(lambda: self.final_states_at(end), timeout_s)
        return self.final_states_at(end)[-1]

    def reject(self, msg):
        """Send a trajectory expected to be rejected; spin until the node says so."""
        before = len(self.node.rejected)
        self.traj.publish(msg)
        assert self.graph.spin_until(lambda: len(self.node.rejected) > before, 5.0)
        return self.node.rejected[-1]

    def place(self, x, y, z, frame='world'):
        msg = PointStamped()
        msg.header.frame_id = frame
        msg.point.x, msg.point.y, msg.point.z = float(x), float(y), float(z)
        self.place_pub.publish(msg)

    def close(self):
        self.graph.close()


@pytest.fixture
def sim_factory():
    sims = []

    def factory(*ros_args):
        sims.append(Sim(ros_args))
        return sims[-1]
    yield factory
    for s in reversed(sims):
        s.close()


@pytest.fixture
def sim(sim_factory):
    return sim_factory()


def arms(deg):
    return joints.ARM_JOINT_NAMES, [1.0], np.radians([list(deg) * 2])


def test_lockstep_motion_advances_sim_time_by_exactly_its_duration(sim):
    """The clock advances by the motion's duration; the final state carries that stamp.

    In between, state comes at state_rate_hz of sim time, and afterwards the sim holds.
    """
    t0 = sim.now_ns()
    count0 = len(sim.log.messages[ifc.JOINT_STATES.name])
    final = sim.move(*gait.posture_sequence(['P1']))  # 0.4 s + 0.1 s hold
    end = t0 + 500_000_000
    assert ns(final.header.stamp) == end
    assert ns(sim.last(ifc.CLOCK).clock) == end
    # Distinct stamps: an idle sim republishes its held state (same stamp) on a steady timer.
    stamps = sorted({ns(m.header.stamp)
                     for m in sim.log.messages[ifc.JOINT_STATES.name][count0:]})
    period_ns = round(1e9 / sim.node.config.state_rate_hz)
    samples = 500_000_000 // period_ns
    assert stamps == [t0 + k * period_ns for k in range(1, samples + 1)]
    assert final.name == list(sim.node.robot.joint_names)
    assert len(final.position) == len(final.velocity) == len(final.effort) == 14
    assert np.allclose(final.position[:8], gait.posture_rad('P1'), atol=0.06)
    # Holding: nothing new is published (only the held state again, same stamp) and physics
    # does not run while idle.
    state = sim.node.robot.state_bytes()
    sim.graph.spin_until(lambda: False, 0.3)
    assert sim.node.robot.state_bytes() == state
    later = sim.log.messages[ifc.JOINT_STATES.name][count0 + samples:]
    assert all(ns(m.header.stamp) == end and m.position == final.position for m in later)
    assert sim.last(ifc.REAL_TIME_FACTOR).data > 1.0


def test_the_node_reproduces_robot_execute_bit_for_bit(sim):
    """The node's own vectorised stepping is the Robot's: same commands, identical state."""
    sequence = [gait.cycle(2), reach_motion(ARMS_ONLY), return_motion(ARMS_ONLY)]
    robot = Robot()
    robot.place_object(0.4, 0.0, 0.375)
    for command in sequence:
        final = sim.move(*command)
        robot.execute(*as_sent(command))
    assert np.array_equal(np.array(final.position), robot.joint_positions())
    assert sim.node.robot.state_bytes()[:-8] == robot.state_bytes()[:-8]  # time: float sums
    assert sim.node.robot.targets() == robot.targets()


def test_every_state_sample_arrives_in_order_carrying_the_state_at_its_stamp(sim):
    """Samples are sent in bursts per slice, yet each is the state at its own stamp.

    A 9 s walk spans two slices of ``SLICE_STEPS``; the samples arrive in stamp order, one per
    period, and each one's joint positions equal the Robot's at that step.
    """
    command = gait.cycle(3)
    robot = Robot()
    robot.place_object(0.4, 0.0, 0.375)
    robot.start_motion(*as_sent(command))
    steps_per_sample = sim.node.steps_per_state
    assert robot.motion_table().shape[0] > sim_node.SLICE_STEPS
    expected = []
    while robot.motion_active:
        robot.advance_steps(steps_per_sample)
        expected.append(robot.joint_positions())
    t0 = sim.now_ns()
    count0 = len(sim.log.messages[ifc.JOINT_STATES.name])
    sim.move(*command)
    samples = sim.log.messages[ifc.JOINT_STATES.name][count0:count0 + len(expected)]
    period_ns = steps_per_sample * sim.node.dt_ns
    assert [ns(m.header.stamp) for m in samples] == [
        t0 + (k + 1) * period_ns for k in range(len(expected))]
    for got, want in zip(samples, expected):
        assert np.array_equal(np.array(got.position), want)


def test_queued_trajectories_run_in_order_from_the_previous_targets(sim):
    """A trajectory that arrives while another runs is queued, not a replacement.

    Both run in full, back to back, with the same result as sending them one by one.
    """
    t0 = sim.now_ns()
    a, b = gait.posture_sequence(['P1']), gait.posture_sequence(['P2'])
    sim.traj.publish(trajectory(*a))
    sim.traj.publish(trajectory(*b))
    end = t0 + 1_000_000_000
    assert sim.graph.spin_until(lambda: sim.final_states_at(end), 10.0)
    robot = Robot()
    robot.execute(*as_sent(a))
    robot.execute(*as_sent(b))
    assert np.array_equal(np.array(sim.final_states_at(end)[-1].position),
                          robot.joint_positions())
    assert sim.node.motions_done == 2


def test_reset_restores_the_start_pose_but_not_the_object_or_the_clock(sim):
    """Reset puts the robot back in `stand`, leaves the ball where it was, never rewinds time."""
    start = sim.node.robot.joint_positions()
    sim.move(*gait.cycle(1))
    sim.place(0.7, 0.1, 0.3)
    assert sim.graph.spin_until(lambda: sim.last(ifc.OBJECT_POSE).point.x == 0.7, 5.0)
    t = sim.now_ns()
    assert sim.last(ifc.ODOM).pose.pose.position.x > 0.03
    response = sim.graph.call(sim.reset_client, Trigger.Request())
    assert response.success, response.message
    assert sim.graph.spin_until(lambda: sim.last(ifc.ODOM).pose.pose.position.x < 1e-3, 5.0)
    js = sim.last(ifc.JOINT_STATES)
    assert ns(js.header.stamp) == t
    assert np.allclose(js.position, start, atol=1e-9)
    assert sim.node.robot.targets() == Robot().targets()
    assert np.allclose(sim.node.robot.object_position(), [0.7, 0.1, 0.3])


def test_object_placement_publishes_pose_and_horizontal_distance(sim):
    """The ball starts object_distance_m ahead on the midline; placing moves it.

    Placing republishes its pose and horizontal torso distance; bad placements change nothing.
    """
    torso = sim.node.robot.torso_position()
    assert sim.last(ifc.OBJECT_DISTANCE).data == pytest.approx(0.4, abs=1e-12)
    assert sim.last(ifc.OBJECT_POSE).point.z == pytest.approx(0.375)
    sim.place(torso[0] + 0.3, torso[1] + 0.4, 0.3)
    assert sim.graph.spin_until(lambda: abs(sim.last(ifc.OBJECT_DISTANCE).data - 0.5) < 1e-9,
                                5.0)
    pose = sim.last(ifc.OBJECT_POSE)
    assert (pose.header.frame_id, pose.point.z) == ('world', 0.3)
    for bad, fragment in (((math.nan, 0, 0.3), 'finite'), ((0.2, 0, math.inf), 'finite'),
                          ((0.2, 0, 0.0), 'outside'), ((0.2, 0, 0.9), 'outside')):
        before = len(sim.node.rejected)
        sim.place(*bad)
        assert sim.graph.spin_until(lambda: len(sim.node.rejected) > before, 5.0)
        assert fragment in sim.node.rejected[-1]
    before = len(sim.node.rejected)
    sim.place(0.2, 0.0, 0.3, frame='map')
    assert sim.graph.spin_until(lambda: len(sim.node.rejected) > before, 5.0)
    assert "frame 'map'" in sim.node.rejected[-1]
    assert sim.node.robot.object_distance_m() == pytest.approx(0.5)


def test_an_arm_driven_into_the_ball_touches_it(sim):
    """The predefined reach touches a ball in range (/neony/touch true); out of range, no."""
    sim.place(sim.node.robot.torso_position()[0] + 0.30, 0.0, 0.375)
    sim.move(*reach_motion(ARMS_ONLY))
    assert sim.last(ifc.TOUCH).data is False
    sim.move(*return_motion(ARMS_ONLY))
    sim.place(sim.node.robot.torso_position()[0] + 0.14, 0.0, 0.375)
    assert sim.graph.spin_until(lambda: sim.last(ifc.OBJECT_DISTANCE).data < 0.15, 5.0)
    sim.move(*reach_motion(ARMS_ONLY))
    assert sim.last(ifc.TOUCH).data is True
    assert sim.last(ifc.FALLEN).data is False


def test_touch_reports_a_contact_at_any_step_of_the_motion(sim):
    """Touch during the motion counts even if the hand has left the ball by its end."""
    sim.place(sim.node.robot.torso_position()[0] + 0.14, 0.0, 0.375)
    names, times, positions = reach_motion(replace(ARMS_ONLY, hold_s=0.0))
    rest = np.radians(gait.REST_ARM_DEG * 2)
    final = sim.move(names, [0.8, 1.6], np.vstack([positions[0], rest]))
    assert sim.last(ifc.TOUCH).data is True
    assert not sim.node.robot.hand_touches_object()
    assert final is sim.last(ifc.JOINT_STATES)


def test_legs_driven_into_a_bad_posture_fall(sim):
    """A transition known to topple the robot reports /neony/fallen true, and reset clears it."""
    sim.move(*gait.posture_sequence(['P1', 'P2', 'P3', 'P4']))
    assert sim.last(ifc.FALLEN).data is False
    sim.move(*gait.posture_sequence(['P2'], hold_s=1.0))  # P4 -> P2 falls
    assert sim.last(ifc.FALLEN).data is True
    assert sim.last(ifc.ODOM).pose.pose.position.z < 0.25 or sim.node.robot.fallen()
    sim.graph.call(sim.reset_client, Trigger.Request())
    assert sim.graph.spin_until(lambda: sim.last(ifc.FALLEN).data is False, 5.0)


def bad_trajectories():
    ok_names = list(joints.ARM_JOINT_NAMES[:2])
    cases = {
        'unknown joint': (trajectory(['left_wrist'], [0.5], [[0.1]]), 'Unknown joint'),
        'repeated joint': (trajectory(['left_elbow', 'left_elbow'], [0.5], [[0.1, 0.1]]),
                           'must not repeat'),
        'no joints': (trajectory([], [0.5], [[]]), 'at least one joint'),
        'no points': (JointTrajectory(joint_names=ok_names), 'at least one point'),
        'non-increasing times': (trajectory(ok_names, [0.5, 0.5], [[0.1, 0.1]] * 2),
                                 'strictly increasing'),
        'decreasing times': (trajectory(ok_names, [0.5, 0.3], [[0.1, 0.1]] * 2),
                             'strictly increasing'),
        'zero time': (trajectory(ok_names, [0.0], [[0.1, 0.1]]), 'positive'),
        'nan target': (trajectory(ok_names, [0.5], [[math.nan, 0.1]]), 'finite'),
        'inf target': (trajectory(ok_names, [0.5], [[0.1, math.inf]]), 'finite'),
        'out of range': (trajectory(ok_names, [0.5], [[0.1, 2.0]]), 'outside its range'),
    }
    wrong = trajectory(ok_names, [0.5], [[0.1, 0.1]])
    wrong.points[0].positions = [0.1]
    cases['wrong number of positions'] = (wrong, '1 positions for 2 joint names')
    return cases


def test_every_bad_trajectory_is_rejected_and_changes_nothing(sim):
    """Each malformed command is refused with its own sentence; clock and state stay put."""
    sim.move(*arms(gait.REACH_ARM_DEG))
    state, targets = sim.node.robot.state_bytes(), sim.node.robot.targets()
    clock, count = sim.now_ns(), len(sim.log.messages[ifc.CLOCK.name])
    held = sim.last(ifc.CLOCK).clock
    for case, (msg, fragment) in bad_trajectories().items():
        sentence = sim.reject(msg)
        assert fragment in sentence, (case, sentence)
        assert sentence.startswith(f'rejected a {ifc.JOINT_TRAJECTORY.name} message: ')
    sim.graph.spin_until(lambda: False, 0.1)
    assert sim.node.robot.state_bytes() == state
    assert sim.node.robot.targets() == targets
    assert sim.now_ns() == clock
    # No clock message but the held one, republished while idle.
    assert all(m.clock == held for m in sim.log.messages[ifc.CLOCK.name][count:])
    # A rejected command while a motion runs leaves the running motion alone.
    names, times, positions = gait.posture_sequence(['P1'])
    sim.traj.publish(trajectory(names, times, positions))
    sim.traj.publish(bad_trajectories()['nan target'][0])
    end = clock + 500_000_000
    assert sim.graph.spin_until(lambda: sim.final_states_at(end), 10.0)
    assert sim.node.motions_done == 2


def test_a_trajectory_beyond_the_full_queue_is_rejected_with_one_sentence(sim):
    """100 trajectories wait behind the running one; the 101st is refused, the rest stay."""
    sim.traj.publish(trajectory(*gait.cycle(200)))  # 600 s of sim time: runs for seconds
    assert sim.graph.spin_until(lambda: sim.node.run is not None, 5.0)
    for _ in range(sim_node.QUEUE_LIMIT):
        sim.traj.publish(trajectory(*arms(gait.REACH_ARM_DEG)))
    assert sim.graph.spin_until(lambda: len(sim.node.queue) == sim_node.QUEUE_LIMIT, 10.0)
    sentence = sim.reject(trajectory(*arms(gait.REACH_ARM_DEG)))
    assert sentence == (f'rejected a {ifc.JOINT_TRAJECTORY.name} message: '
                        f'{sim_node.QUEUE_LIMIT} trajectories are already queued.')
    assert len(sim.node.queue) == sim_node.QUEUE_LIMIT
    sim.graph.call(sim.reset_client, Trigger.Request())  # cancels them all
    assert not sim.node.queue and sim.node.run is None


def test_a_timestep_that_is_not_whole_nanoseconds_is_refused_with_one_sentence():
    graph = Graph()
    try:
        with pytest.raises(UsageError) as info:
            SimNode(context=graph.context,
                    parameter_overrides=[Parameter('timestep_s', value=0.0012345678901)])
        assert str(info.value) == ("parameter 'timestep_s' is 0.0012345678901, not a whole "
                                   'number of nanoseconds.')
    finally:
        graph.close()


@pytest.mark.parametrize('dense', [False, True])
def test_odometry_comes_with_each_final_state_or_with_every_sample(sim_factory, dense):
    sim = sim_factory('-p', f'sim:odom_every_sample:={str(dense).lower()}')
    odom0 = len(sim.log.messages[ifc.ODOM.name])
    states0 = len(sim.log.messages[ifc.JOINT_STATES.name])
    final = sim.move(*gait.posture_sequence(['P1']))  # 0.5 s: 5 samples at 10 Hz
    assert sim.graph.spin_until(
        lambda: ns(sim.last(ifc.ODOM).header.stamp) == ns(final.header.stamp), 5.0)
    samples = len(sim.log.messages[ifc.JOINT_STATES.name]) - states0
    odoms = sim.log.messages[ifc.ODOM.name][odom0:]
    assert len(odoms) == (samples if dense else 1)
    assert ns(odoms[-1].header.stamp) == ns(final.header.stamp)


def test_step_advances_exactly_one_control_period_holding_the_targets(sim):
    """/sim/step runs 1/state_rate_hz of physics with the targets in force and publishes it."""
    t0 = sim.now_ns()
    targets = sim.node.robot.targets()
    response = sim.graph.call(sim.step_client, Trigger.Request())
    assert response.success, response.message
    period_ns = round(1e9 / sim.node.config.state_rate_hz)
    assert sim.now_ns() == t0 + period_ns
    assert sim.graph.spin_until(lambda: ns(sim.last(ifc.CLOCK).clock) == t0 + period_ns, 5.0)
    assert ns(sim.last(ifc.JOINT_STATES).header.stamp) == t0 + period_ns
    assert sim.node.robot.targets() == targets
    robot = Robot()
    robot.step(sim.node.steps_per_state)
    assert sim.node.robot.state_bytes()[:-8] == robot.state_bytes()[:-8]


def test_step_is_refused_while_a_motion_runs(sim):
    """A /sim/step arriving mid-motion is refused (deterministic: the motion runs unchanged)."""
    sim.traj.publish(trajectory(*gait.cycle(4)))  # 12 s: more than two slices
    assert sim.graph.spin_until(lambda: sim.node.run is not None, 5.0)
    future = sim.step_client.call_async(Trigger.Request())
    assert sim.graph.spin_until(future.done, 10.0)
    assert not future.result().success and 'motion is running' in future.result().message


def test_maturity_flip_ties_and_releases_the_torso(sim_factory):
    """Young (mature false): the gait goes nowhere; flipping mature at run time walks."""
    sim = sim_factory('-p', 'sim:mature:=false')
    assert sim.node.robot.mature is False
    sim.move(*gait.cycle(2))
    assert abs(sim.last(ifc.ODOM).pose.pose.position.x) < 0.01
    assert sim.last(ifc.FALLEN).data is False
    assert set_parameter(sim.node, 'mature', True).successful
    assert sim.node.robot.mature is True
    x0 = sim.last(ifc.ODOM).pose.pose.position.x
    sim.move(*gait.cycle(2))
    assert sim.last(ifc.ODOM).pose.pose.position.x - x0 > 0.1
    assert sim.last(ifc.FALLEN).data is False
    assert not set_parameter(sim.node, 'mode', 'realtime').successful  # read-only


def test_the_gait_walks_through_the_node(sim):
    """The 6-posture cycle sent through the node walks at least 0.3 m without falling.

    One posture per trajectory, as the walking module will; a wrong order falls or goes nowhere.
    """
    for _ in range(5):
        for posture in gait.CORRECT_CYCLE:
            sim.move(*gait.posture_sequence([posture]))
            assert sim.last(ifc.FALLEN).data is False
    assert sim.last(ifc.ODOM).pose.pose.position.x >= 0.3
    sim.graph.call(sim.reset_client, Trigger.Request())
    fell = False
    for posture in ('P1', 'P3', 'P2', 'P4', 'P6', 'P5') * 2:
        sim.move(*gait.posture_sequence([posture]))
        fell = fell or sim.last(ifc.FALLEN).data
    assert fell or abs(sim.last(ifc.ODOM).pose.pose.position.x) < 0.05


def results(sim, command_id):
    return [m for m in sim.log.messages[ifc.MOTION_RESULT.name] if m.name == command_id]


def test_every_motion_gets_one_result_named_by_its_command_id(sim):
    """The result echoes the trajectory's header.frame_id with touched, fell, advance, stamps.

    The targets in force are published (latched) before it; a resent id runs only once.
    """
    t0 = sim.now_ns()
    msg = trajectory(*gait.posture_sequence(['P1']))
    msg.header.frame_id = 'test/1'
    sim.traj.publish(msg)
    assert sim.graph.spin_until(lambda: results(sim, 'test/1'), 10.0)
    (result,) = results(sim, 'test/1')
    values = {kv.key: kv.value for kv in result.values}
    assert list(values) == list(names.MOTION_RESULT_KEYS)
    assert result.level == DiagnosticStatus.OK and values['status'] == 'done'
    assert (values['touched'], values['fell']) == ('false', 'false')
    assert int(values['start_stamp_ns']) == t0 and int(values['end_stamp_ns']) == t0 + 500_000_000
    assert float(values['advance_m']) == pytest.approx(
        float(values['end_x_m']) - float(values['start_x_m']))
    targets = sim.last(ifc.JOINT_TARGETS)
    assert ns(targets.header.stamp) == t0 + 500_000_000
    assert dict(zip(targets.name, targets.position)) == sim.node.robot.targets()
    assert np.allclose(targets.position[:8], gait.posture_rad('P1'))
    # The result carries the end state the latched topics hold, exactly (a module needs
    # nothing else): the targets in force, the torso pose, the ball and its distance.
    assert [float(values[f'target_{j}_rad']) for j in targets.name] == list(targets.position)
    pose = sim.last(ifc.ODOM).pose.pose
    assert [float(values[k]) for k in ('end_x_m', 'end_y_m', 'end_z_m', 'end_qw', 'end_qx',
                                       'end_qy', 'end_qz')] == [
        pose.position.x, pose.position.y, pose.position.z, pose.orientation.w,
        pose.orientation.x, pose.orientation.y, pose.orientation.z]
    ball = sim.last(ifc.OBJECT_POSE).point
    assert [float(values[k]) for k in ('object_x_m', 'object_y_m', 'object_z_m')] == [
        ball.x, ball.y, ball.z]
    assert float(values['object_distance_m']) == sim.last(ifc.OBJECT_DISTANCE).data
    done = sim.node.motions_done
    sim.traj.publish(msg)  # the same id again: answered with the stored result, not run
    assert sim.graph.spin_until(lambda: len(results(sim, 'test/1')) == 2, 5.0)
    assert sim.node.motions_done == done and sim.now_ns() == t0 + 500_000_000


def test_rejected_and_cancelled_motions_get_a_result_too(sim):
    bad = trajectory(['left_elbow'], [0.5], [[3.0]])
    bad.header.frame_id = 'test/bad'
    sim.traj.publish(bad)
    assert sim.graph.spin_until(lambda: results(sim, 'test/bad'), 5.0)
    (rejected,) = results(sim, 'test/bad')
    assert rejected.level == DiagnosticStatus.ERROR and 'outside its range' in rejected.message
    for i in (1, 2):
        msg = trajectory(*gait.cycle(20))  # 60 s of sim time: still running at the reset
        msg.header.frame_id = f'test/long{i}'
        sim.traj.publish(msg)
    assert sim.graph.spin_until(lambda: sim.node.run is not None and sim.node.queue, 5.0)
    sim.graph.call(sim.reset_client, Trigger.Request())
    assert sim.graph.spin_until(
        lambda: results(sim, 'test/long1') and results(sim, 'test/long2'), 5.0)
    for i in (1, 2):
        (cancelled,) = results(sim, f'test/long{i}')
        assert cancelled.level == DiagnosticStatus.WARN
        assert {kv.key: kv.value for kv in cancelled.values}['status'] == 'cancelled'


@pytest.mark.parametrize('cap_hz', [0.0, 20.0])
def test_clock_during_a_motion_keeps_to_clock_max_rate_hz_and_always_ends_exact(
        sim_factory, cap_hz):
    """With the cap, /clock comes at most cap_hz per wall second; 0 means with every sample.

    Either way the motion's final /clock carries its end stamp, so no node acts on a stale
    time, and /clock never goes backwards.
    """
    sim = sim_factory('-p', f'sim:clock_max_rate_hz:={cap_hz}')
    clocks0 = len(sim.log.messages[ifc.CLOCK.name])
    states0 = len(sim.log.messages[ifc.JOINT_STATES.name])
    names, times, positions = gait.cycle(10)  # 30 s of sim time in one motion
    wall0 = sim.graph.probe.get_clock().now()  # not sim time: the probe has none
    final = sim.move(names, times, positions, timeout_s=60.0)
    wall_s = (sim.graph.probe.get_clock().now() - wall0).nanoseconds * 1e-9
    clocks = [ns(m.clock) for m in sim.log.messages[ifc.CLOCK.name][clocks0:]]
    clocks = [c for c in clocks if c <= ns(final.header.stamp)]
    samples = {ns(m.header.stamp) for m in sim.log.messages[ifc.JOINT_STATES.name][states0:]}
    assert clocks[-1] == ns(final.header.stamp)
    assert clocks == sorted(clocks)
    if cap_hz == 0:
        assert set(clocks) == samples  # one /clock with every state sample
    else:
        assert len(set(clocks)) <= cap_hz * wall_s + 2, (len(set(clocks)), wall_s)
        assert len(samples) == 300  # /joint_states itself is not capped: 10 Hz of 30 s
