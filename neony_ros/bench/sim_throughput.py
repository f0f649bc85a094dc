"""Benchmark: raw mj_step throughput versus the sim node's physics throughput.

``python -m neony_ros.bench.sim_throughput [--cycles 20] [--rounds 5]`` measures, in one run
and in interleaved rounds:

1. raw ``mj_step`` on the model while it walks the gait (controls precomputed, nothing else
   in the loop): the physical limit;
2. the lockstep sim node (in this process, on the LeanExecutor) executing the same gait
   as back-to-back JointTrajectories (one 3 s cycle each), with ``/joint_states`` at the
   default ``state_rate_hz`` going to a subscriber in ANOTHER process (started here).

It prints both figures in sim steps per wall second, their ratio (target >= 0.8) and the
node's real-time factor. DDS stays on loopback and the run uses a ROS domain of its own
unless ``ROS_DOMAIN_ID`` is set.
"""

import argparse
import os
import signal
import statistics
import subprocess
import sys
import time

from neony_ros.bench.figures import record


def _subscriber() -> None:
    """Count /joint_states (and read /neony/scene raw) until Ctrl-C; print the count."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.node import Node

    from neony_ros.ros import topics as ifc
    from neony_ros.ros.executor import LeanExecutor
    rclpy.init()
    node = Node('sim_throughput_subscriber')
    count = [0]
    ifc.subscribe(node, ifc.JOINT_STATES, lambda _m: count.__setitem__(0, count[0] + 1))
    # as a recorder or a viewer does: the sim makes /neony/scene only while it has a reader
    node.create_subscription(ifc.SCENE.type, ifc.SCENE.name, lambda _m: None, ifc.SCENE.qos,
                             raw=True)
    executor = LeanExecutor()  # what every node process spins on
    executor.add_node(node)
    print('subscriber ready', flush=True)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    print(f'received {count[0]}', flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


def _raw_steps_per_s(cycles: int) -> float:
    import mujoco

    from neony_ros.physics import gait
    from neony_ros.physics.robot import Robot
    robot = Robot()
    names, times, positions = gait.cycle(cycles)
    robot.start_motion(names, times, positions)
    rows = robot.motion_table()  # the same target rows the node's motions step through
    n = len(rows)
    m, d = robot.model, robot.data
    start = time.perf_counter()
    for row in rows:
        d.ctrl[:] = row
        mujoco.mj_step(m, d)
    return n / (time.perf_counter() - start)


def _wrapper_steps_per_s(cycles: int) -> float:
    """Step the same gait with the wrapper itself (``Robot.advance_steps``), no ROS."""
    from neony_ros.physics import gait
    from neony_ros.physics.robot import Robot
    robot = Robot()
    names, times, positions = gait.cycle(cycles)
    robot.start_motion(names, times, positions)
    n = len(robot.motion_table())
    start = time.perf_counter()
    done = 0
    while done < n:
        done += robot.advance_steps(n - done)
    return n / (time.perf_counter() - start)


def main(argv=None) -> int:
    """Run the benchmark and print raw steps/s, node steps/s, their ratio and the RTF."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--cycles', type=int, default=20,
                        help='gait cycles per round (3 s sim each)')
    parser.add_argument('--rounds', type=int, default=5, help='interleaved raw/node rounds')
    parser.add_argument('--state-rate-hz', type=float, default=None,
                        help="override the sim node's state_rate_hz (default: its default)")
    parser.add_argument('--scene-rate-hz', type=float, default=None,
                        help="override the sim node's scene_rate_hz (/neony/scene; 0 = off)")
    parser.add_argument('--odom-every-sample', action='store_true',
                        help="set the sim node's odom_every_sample (odometry with every sample)")
    parser.add_argument('--subscriber', action='store_true', help=argparse.SUPPRESS)
    a = parser.parse_args(argv)
    from neony_ros.ros.env import apply_ros_defaults
    apply_ros_defaults(own_domain=True)
    if a.subscriber:
        _subscriber()
        return 0

    import rclpy
    from rclpy.node import Node

    from neony_ros.nodes.sim import SimNode
    from neony_ros.physics import gait
    from neony_ros.ros import topics as ifc
    from neony_ros.ros.executor import LeanExecutor
    from neony_ros.ros.messages import trajectory_message

    sub = subprocess.Popen([sys.executable, '-m', 'neony_ros.bench.sim_throughput',
                            '--subscriber'], stdout=subprocess.PIPE, text=True,
                           env=dict(os.environ, PYTHONUNBUFFERED='1'))
    sub.stdout.readline()
    context = rclpy.Context()
    rclpy.init(context=context)
    executor = LeanExecutor(context=context)
    overrides = [] if a.state_rate_hz is None else [
        rclpy.parameter.Parameter('state_rate_hz', value=a.state_rate_hz)]
    if a.scene_rate_hz is not None:
        overrides.append(rclpy.parameter.Parameter('scene_rate_hz', value=a.scene_rate_hz))
    if a.odom_every_sample:
        overrides.append(rclpy.parameter.Parameter('odom_every_sample', value=True))
    sim = SimNode(context=context, parameter_overrides=overrides)
    driver = Node('sim_throughput_driver', context=context)
    for node in (sim, driver):
        executor.add_node(node)
    pub = driver.create_publisher(ifc.JOINT_TRAJECTORY.type, ifc.JOINT_TRAJECTORY.name,
                                  ifc.JOINT_TRAJECTORY.qos)
    deadline = time.monotonic() + 30.0
    while (driver.count_subscribers(ifc.JOINT_STATES.name) < 1
           or pub.get_subscription_count() < 1) and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    cycle = gait.cycle(1)
    steps_per_cycle = int(round(cycle[1][-1] / sim.robot.timestep_s))
    steps = a.cycles * steps_per_cycle

    def node_steps_per_s() -> float:
        done = sim.motions_done
        start = time.perf_counter()
        for _ in range(a.cycles):
            pub.publish(trajectory_message(*cycle))
        while sim.motions_done < done + a.cycles:
            executor.spin_once(timeout_sec=0.05)
        return steps / (time.perf_counter() - start)

    # Interleaved rounds: machine noise (this is a shared VM) hits both measurements alike;
    # the figure is the median of the per-round ratios.
    raws, nodes, wrappers = [], [], []
    for _ in range(a.rounds):
        raws.append(_raw_steps_per_s(a.cycles))
        nodes.append(node_steps_per_s())
        wrappers.append(_wrapper_steps_per_s(a.cycles))
    ratios = sorted(n / r for n, r in zip(nodes, raws))
    wrapper_ratios = sorted(w / r for w, r in zip(wrappers, raws))
    x = sim.robot.forward_position_m()
    executor.shutdown()
    rate = sim.config.state_rate_hz
    sim.destroy_node()
    driver.destroy_node()
    rclpy.try_shutdown(context=context)
    sub.send_signal(signal.SIGINT)
    out, _ = sub.communicate(timeout=10.0)
    dt = sim.robot.timestep_s
    raw, node = statistics.median(raws), statistics.median(nodes)
    print(f'model timestep {dt:g} s; {a.rounds} rounds of {a.cycles} gait cycles = {steps} '
          f"steps ({steps * dt:g} s sim) each; the node's robot walked {x:.3f} m")
    print(f'raw mj_step:        {raw:10.0f} steps/s  (RTF {raw * dt:.0f}), median of rounds')
    print(f'sim node lockstep:  {node:10.0f} steps/s  (RTF {node * dt:.0f}), '
          f'/joint_states at {rate:g} Hz to another process: {out.strip()} of '
          f'{a.rounds * a.cycles * int(round(3.0 * rate))} sent')
    print(f'ratio node / raw:   {statistics.median(ratios):.3f} median of rounds '
          f'(range {ratios[0]:.3f}-{ratios[-1]:.3f}; target >= 0.8)'
          f'{"; odom_every_sample on" if a.odom_every_sample else ""}')
    ratio = statistics.median(ratios)
    record('sim node / raw mj_step' + (' (odom_every_sample)' if a.odom_every_sample else ''),
           ratio, '>= 0.8', ratio >= 0.8)
    print(f'ratio wrapper / raw: {statistics.median(wrapper_ratios):.3f} median of rounds '
          f'(Robot.advance_steps, no ROS; range {wrapper_ratios[0]:.3f}-{wrapper_ratios[-1]:.3f})')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
