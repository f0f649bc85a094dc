"""sim_node across processes: determinism between two separate processes, start-up errors."""

import numpy as np
from test_sim_node import as_sent, ns, trajectory

from harness import CONFIG, executable, Graph, Recorder, start_process, stop_process
from neony_ros.model.reaching import reach_motion, ReachingConfig, return_motion
from neony_ros.physics import gait
from neony_ros.physics.robot import Robot
from neony_ros.ros import topics as ifc

ARMS_ONLY = ReachingConfig(lean_deg=0.0)  # the predefined reach without the lean
COMMANDS = [gait.cycle(2), reach_motion(ARMS_ONLY), return_motion(ARMS_ONLY),
            gait.posture_sequence(['P1', 'P2', 'P3'])]
STEP_NS = 5_000_000


def run_sim_process(*params):
    """Start a sim_node process, feed it COMMANDS, return the final /joint_states of each."""
    argv = [executable('sim_node'), '--ros-args', '--params-file', CONFIG]
    for p in params:
        argv += ['-p', p]
    proc = start_process(argv)
    graph = Graph()
    finals = []
    try:
        log = Recorder(graph.probe, ifc.JOINT_STATES, ifc.FALLEN)
        pub = graph.probe.create_publisher(ifc.JOINT_TRAJECTORY.type, ifc.JOINT_TRAJECTORY.name,
                                           ifc.JOINT_TRAJECTORY.qos)
        assert graph.spin_until(lambda: log.connected() and pub.get_subscription_count() > 0
                                and log.messages[ifc.FALLEN.name], 20.0), 'sim never appeared'
        end = 0
        for names, times, positions in COMMANDS:
            end += round(times[-1] * 1e9 / STEP_NS) * STEP_NS
            pub.publish(trajectory(names, times, positions))
            assert graph.spin_until(lambda: any(
                ns(m.header.stamp) == end for m in log.messages[ifc.JOINT_STATES.name]), 20.0)
            finals.append([m for m in log.messages[ifc.JOINT_STATES.name]
                           if ns(m.header.stamp) == end][-1])
    finally:
        graph.close()
        out = stop_process(proc)
    assert proc.returncode == 0, out
    return finals


def test_two_sim_processes_fed_the_same_commands_are_bit_identical():
    """Lockstep determinism across processes: identical float64 joint states, every motion.

    Both also equal the physics wrapper's own Robot.execute in this process.
    """
    first = run_sim_process()
    second = run_sim_process()
    robot = Robot()
    robot.place_object(0.4, 0.0, 0.375)
    for a, b, command in zip(first, second, COMMANDS, strict=True):
        robot.execute(*as_sent(command))
        for field in ('position', 'velocity', 'effort'):
            assert np.array_equal(np.array(getattr(a, field)), np.array(getattr(b, field)))
        assert np.array_equal(np.array(a.position), robot.joint_positions())
        assert a.header.stamp == b.header.stamp


def test_a_missing_model_file_exits_non_zero_with_one_sentence():
    proc = start_process([executable('sim_node'), '--ros-args', '-p', 'model:=/nonexistent.xml'])
    out, _ = proc.communicate(timeout=30.0)
    assert proc.returncode == 2, out
    assert "error: MuJoCo model file '/nonexistent.xml' does not exist." in out, out


def test_a_state_rate_that_is_not_a_whole_number_of_steps_is_refused():
    proc = start_process([executable('sim_node'), '--ros-args', '-p', 'state_rate_hz:=30.0'])
    out, _ = proc.communicate(timeout=30.0)
    assert proc.returncode == 2, out
    assert "parameter 'state_rate_hz' is 30.0" in out, out
