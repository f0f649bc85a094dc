"""How much wall time a /decision/act trial adds over calling the module directly.

Every node runs in its own process from its executable (affect_node, decision_node) and the
module services answer instantly from a third process; the caller is this process. One run
measures, interleaved in rounds so machine noise hits both alike:

- the direct round trip caller -> /reaching/reach (the floor any trial pays per module call);
- /decision/act trials, split by the option chosen: ``none`` (no module call), ``reach`` (one
  call) and ``walk`` (walk, then reach: two calls).

A trial's floor is (1 + its module calls) round trips: the caller's call to /decision/act
plus each nested module call. What the decision layer adds is the trial's mean minus that
floor: choosing, learning, publishing, and the affect synchronisation.
Usage: ``python -m neony_ros.bench.decision_overhead [--trials 3000]``.
"""

import argparse
import os
import signal
import statistics
import subprocess
import sys
import time

from neony_ros.paths import default_params_file
from neony_ros.ros.env import apply_ros_defaults


def serve() -> None:
    """Answer /reaching/reach and /walking/walk at once with success."""
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    from neony_ros.ros import topics as ifc

    rclpy.init()
    node = rclpy.create_node('bench_modules')

    def ok(request, response):
        response.success = True
        return response
    node.create_service(ifc.REACH.type, ifc.REACH.name, ok)
    node.create_service(ifc.WALK.type, ifc.WALK.name, ok)
    pub = node.create_publisher(ifc.OBJECT_DISTANCE.type, ifc.OBJECT_DISTANCE.name,
                                ifc.OBJECT_DISTANCE.qos)
    pub.publish(ifc.OBJECT_DISTANCE.type(data=0.1))
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def measure(trials: int, rounds: int) -> dict:
    """Run the interleaved measurement; return mean milliseconds per kind of call."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_srvs.srv import Trigger

    from neony_ros.ros import topics as ifc

    rclpy.init()
    node = rclpy.create_node('bench_caller')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    act = node.create_client(Trigger, ifc.DECISION_ACT.name)
    reach = node.create_client(Trigger, ifc.REACH.name)

    def call(client):
        future = client.call_async(Trigger.Request())
        deadline = time.monotonic() + 10.0
        while not future.done():
            if time.monotonic() > deadline:
                raise TimeoutError(f'{client.srv_name} did not answer within 10 s')
            executor.spin_once(timeout_sec=0.01)
        return future.result()

    times = {'direct': [], 'none': [], 'reach': [], 'walk': []}
    try:
        for client in (act, reach):
            deadline = time.monotonic() + 30.0
            while not client.service_is_ready():
                if time.monotonic() > deadline:
                    raise TimeoutError(f'{client.srv_name} never appeared')
                executor.spin_once(timeout_sec=0.05)
        for _ in range(50):  # warm-up: discovery of every pair, caches
            call(act)
            call(reach)
        per_round = max(trials // rounds, 1)
        for _ in range(rounds):
            for _ in range(per_round):
                t0 = time.perf_counter()
                call(reach)
                times['direct'].append(time.perf_counter() - t0)
            for _ in range(per_round):
                t0 = time.perf_counter()
                option = call(act).message
                times[option].append(time.perf_counter() - t0)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return {k: (statistics.fmean(v) * 1e3, len(v)) for k, v in times.items() if v}


def main(argv=None) -> int:
    """Start the graph, measure, print the figures."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--trials', type=int, default=3000)
    parser.add_argument('--rounds', type=int, default=10)
    parser.add_argument('--serve', action='store_true', help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    apply_ros_defaults(own_domain=True)
    if args.serve:
        serve()
        return 0
    bindir = os.path.dirname(sys.executable)
    params = ['--ros-args', '--params-file', str(default_params_file())]
    # Near-uniform choices so every option is measured many times.
    procs = [subprocess.Popen([os.path.join(bindir, 'affect_node'), *params]),
             subprocess.Popen([os.path.join(bindir, 'decision_node'), *params,
                               '-p', 'tau_min:=10000.0']),
             subprocess.Popen([sys.executable, '-m', 'neony_ros.bench.decision_overhead',
                               '--serve'])]
    try:
        result = measure(args.trials, args.rounds)
    finally:
        for p in procs:
            p.send_signal(signal.SIGINT)
        for p in procs:
            p.wait(timeout=15)
    direct = result['direct'][0]
    print('\ndecision overhead, every node in its own process (ms per call, mean):')
    print(f'  direct /reaching/reach round trip : {direct:6.3f}  (n={result["direct"][1]})')
    calls = {'none': 0, 'reach': 1, 'walk': 2}
    for option, n_calls in calls.items():
        if option in result:
            mean, n = result[option]
            floor = (1 + n_calls) * direct
            print(f'  /decision/act choosing {option:<5s}     : {mean:6.3f}  (n={n}); floor of '
                  f'{1 + n_calls} round trip(s) {floor:6.3f}; added by the decision layer '
                  f'{mean - floor:6.3f}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
