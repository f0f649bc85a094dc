"""Test harness: per-test rclpy contexts, bounded spinning, and test-only module servers.

Run as a script it serves ``/reaching/reach`` and ``/walking/walk`` in a process of its own:
``python test/harness.py --reach-p 0.7 --walk-p 0.5 --seed 1``.
"""

import argparse
import os
import subprocess
import sys

import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.task import Future
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

from neony_ros.launch.processes import stop_and_read
from neony_ros.ros import topics as ifc
from neony_ros.ros.inprocess import InProcessGraph

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

CONFIG = os.path.join(REPO, 'config', 'neony.yaml')


class ModuleServers(Node):
    """Stand-ins for the reaching and walking modules: succeed with chosen probabilities."""

    def __init__(self, reach_p: float, walk_p: float, seed: int = 1, **kwargs):
        super().__init__('test_modules', **kwargs)
        self.p = {'reach': reach_p, 'walk': walk_p}
        self.rng = np.random.default_rng(seed)
        self.calls = {'reach': 0, 'walk': 0}
        self.hang = False  # True: accept requests and answer none until release()
        self._held = []
        self.create_service(Trigger, ifc.REACH.name, self._serve('reach'))
        self.create_service(Trigger, ifc.WALK.name, self._serve('walk'))

    def release(self):
        """Stop hanging: let held requests finish (their callers gave up) and serve again."""
        self.hang = False
        for held in self._held:
            held.set_result(None)
        self._held.clear()

    def _serve(self, name):
        async def callback(request, response):
            self.calls[name] += 1
            if self.hang:
                held = Future()
                self._held.append(held)
                await held  # the caller's timeout must end the trial first
            response.success = bool(self.rng.random() < self.p[name])
            response.message = name
            return response
        return callback


class Graph(InProcessGraph):
    """The in-process graph loading the shipped params file (plus ``ros_args``)."""

    def __init__(self, params_file: str = CONFIG, ros_args=()):
        super().__init__(['--ros-args', '--params-file', params_file, *ros_args],
                         probe_name='test_probe')


class Recorder:
    """Collect every message of some topics on the probe node."""

    def __init__(self, node: Node, *topics):
        self.messages = {t.name: [] for t in topics}
        # The nodes' own subscription QoS (ifc.subscribe), deep enough to lose no message.
        self._subs = [ifc.subscribe(node, t, self.messages[t.name].append, depth=10000)
                      for t in topics]

    def connected(self) -> bool:
        """Whether every recorded topic has a publisher matched (discovery is done)."""
        return all(sub.get_publisher_count() > 0 for sub in self._subs)


def replay_choices(n: int, reach_p: float, walk_p: float, seed: int = 1,
                   decision=None, affect=None) -> list:
    """Return the choices the model itself makes in n trials: no ROS, fresh affect each time.

    The stand-in modules' draws are replayed in the order the graph would call them (walk,
    then reach after a successful walk), so a graph that synchronises correctly must make
    exactly these choices.
    """
    from neony_ros.model.affect import Affect, AffectConfig
    from neony_ros.model.decision import DecisionConfig, DecisionModule

    module = DecisionModule(decision or DecisionConfig())
    feelings = Affect(affect or AffectConfig())
    rng = np.random.default_rng(seed)
    state = module.state_of(0.10)
    choices = []
    for _ in range(n):
        option = module.choose(state, feelings.frustration)
        success = None
        if option == 'walk':
            success = bool(rng.random() < walk_p)
        if option == 'reach' or success:
            success = bool(rng.random() < reach_p)
        outcome = module.outcome_of(option, success)
        module.learn(state, option, outcome, feelings.elated)
        feelings.update(outcome, state)
        choices.append(option)
    return choices


def publish_distance(node: Node, distance_m: float):
    """Publish a latched ``/object/distance`` the way the sim node will."""
    pub = node.create_publisher(ifc.OBJECT_DISTANCE.type, ifc.OBJECT_DISTANCE.name,
                                ifc.OBJECT_DISTANCE.qos)
    pub.publish(Float64(data=distance_m))
    return pub


# Every child a test starts, so the suite can kill what a failing test left running: a
# straggler on the suite's domain would publish into every later test.
STARTED: list = []


def start_process(argv, env_extra=None):
    """Start a child process in the suite's ROS domain, output captured.

    A crash prints its Python trace (faulthandler) into the output the test shows.
    """
    env = dict(os.environ, PYTHONUNBUFFERED='1', PYTHONFAULTHANDLER='1', **(env_extra or {}))
    proc = subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    STARTED.append(proc)
    return proc


def kill_stragglers() -> list:
    """Kill every started child that is still running; return their command lines."""
    left = [p for p in STARTED if p.poll() is None]
    for proc in left:
        proc.kill()
    for proc in left:
        proc.communicate()
    STARTED.clear()
    return [' '.join(map(str, p.args)) for p in left]


def stop_process(proc, timeout_s: float = 10.0) -> str:
    """Ctrl-C a child process, wait for it, and return its output."""
    return stop_and_read(proc, timeout_s=timeout_s)


def started_processes(check_exit: bool):
    """Yield ``start(argv)``, which starts a process; stop them all, last first, after.

    ``check_exit``: each must then have exited with code 0 (a clean Ctrl-C).
    """
    started = []

    def start(argv):
        started.append(start_process(argv))
        return started[-1]
    yield start
    for proc in reversed(started):
        out = stop_process(proc)
        if check_exit:
            assert proc.returncode == 0, out


def executable(name: str) -> str:
    """Path of a console script installed into the running interpreter's environment."""
    path = os.path.join(os.path.dirname(sys.executable), name)
    assert os.path.exists(path), f'{name} is not installed next to {sys.executable}'
    return path


def main():
    """Serve the test-only module services until Ctrl-C."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--reach-p', type=float, required=True)
    parser.add_argument('--walk-p', type=float, required=True)
    parser.add_argument('--seed', type=int, default=1)
    parser.add_argument('--distance', type=float, default=None,
                        help='also publish a latched /object/distance (m)')
    parser.add_argument('--plain-distance', type=float, default=None,
                        help="also publish /object/distance (m) at 10 Hz with rclpy's default "
                             'QoS, as a plain client (ros2 topic pub) does')
    a = parser.parse_args()
    rclpy.init()
    node = ModuleServers(a.reach_p, a.walk_p, a.seed)
    if a.distance is not None:
        publish_distance(node, a.distance)
    if a.plain_distance is not None:
        plain = node.create_publisher(Float64, ifc.OBJECT_DISTANCE.name, 10)
        node.create_timer(0.1, lambda: plain.publish(Float64(data=a.plain_distance)))
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    print('module servers ready', flush=True)
    try:
        executor.spin()
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
