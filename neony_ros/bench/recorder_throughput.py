"""The highest rate recorder_node records with zero loss, in messages/s and MB/s.

recorder_node runs in its own process (``python -m neony_ros.nodes.recorder``); this process
publishes counting messages (std_msgs/UInt8MultiArray whose first 8 data bytes are the
message's index) at rising rates, each rate on a topic of its own, with the project's event
QoS (reliable, keep-last 1000, volatile). Each publisher waits until the recorder has
subscribed, publishes at its rate (scheduled against its start, so the rate holds), then
awaits every acknowledgement. After Ctrl-C the recorder finishes the bag, and a rate counts
as loss-free only when the bag holds every index of its topic once, in order.
Usage: ``python -m neony_ros.bench.recorder_throughput [--seconds 2] [--sizes 8,4096]``.
"""

import argparse
import os
import struct
import subprocess
import sys
import tempfile
import time

from neony_ros.launch.processes import stop_and_read
from neony_ros.ros.env import apply_ros_defaults

RATES_HZ = (1000, 2000, 5000, 10000, 20000, 40000)
# CDR of UInt8MultiArray with no layout dims: encapsulation (4), dim count (4), data_offset
# (4), data length (4), then the data; the index is the first 8 data bytes.
_HEADER = b'\x00\x01\x00\x00'
INDEX_OFFSET = 16


def counting_message(index: int, size: int) -> bytes:
    """Return the exact CDR of a UInt8MultiArray of ``size`` (>= 8) bytes carrying ``index``."""
    payload = bytearray(size)
    struct.pack_into('<Q', payload, 0, index)
    return _HEADER + struct.pack('<III', 0, 0, size) + bytes(payload)


def index_of(data: bytes) -> int:
    """Return the index a counting message carries."""
    return struct.unpack_from('<Q', data, INDEX_OFFSET)[0]


def publish_counting(node, spin, topics, rate_hz: float, count: int, size: int,
                     timeout_s: float = 30.0, qos=None) -> float:
    """Publish ``count`` counting messages on each of ``topics`` at ``rate_hz``; return seconds.

    Waits (spinning with ``spin(timeout)``) until every topic has a subscriber matched, and
    afterwards until every message is acknowledged; TimeoutError with a sentence if either
    does not happen within ``timeout_s``. ``qos``: the publishers' QoS, the project's event
    QoS by default.
    """
    from rclpy.duration import Duration
    from std_msgs.msg import UInt8MultiArray

    from neony_ros.ros import topics as ifc

    pubs = [node.create_publisher(UInt8MultiArray, topic, qos or ifc.EVENTS) for topic in topics]
    try:
        deadline = time.monotonic() + timeout_s
        while not all(pub.get_subscription_count() for pub in pubs):
            if time.monotonic() > deadline:
                raise TimeoutError(f'nothing subscribed to {", ".join(topics)} within '
                                   f'{timeout_s:g} s.')
            spin(0.01)
        messages = [counting_message(i, size) for i in range(count)]
        start = time.perf_counter()
        for i, data in enumerate(messages):
            ahead = start + i / rate_hz - time.perf_counter()
            if ahead > 0.001:  # sleep only when ahead; a late message goes out at once
                time.sleep(ahead)
            for pub in pubs:
                pub.publish(data)
        took = time.perf_counter() - start
        for topic, pub in zip(topics, pubs):
            if not pub.wait_for_all_acked(Duration(seconds=timeout_s)):
                raise TimeoutError(f'the messages on {topic} were not all acknowledged within '
                                   f'{timeout_s:g} s.')
        return took
    finally:
        for pub in pubs:
            node.destroy_publisher(pub)


def lost(indices: list, count: int) -> int:
    """Messages of 0..count-1 that are missing, repeated or out of order (0: all there)."""
    if indices == list(range(count)):
        return 0
    return max(1, count - len(set(indices) & set(range(count))))


def start_recorder(folder: str, *params: str) -> subprocess.Popen:
    """Start recorder_node in a process of its own, recording into ``folder``."""
    argv = [sys.executable, '-m', 'neony_ros.nodes.recorder', '--ros-args',
            '-p', f'output:={folder}']
    for p in params:
        argv += ['-p', p]
    return subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=dict(os.environ, PYTHONUNBUFFERED='1'))


def measure(seconds: float, sizes) -> list:
    """Publish every (size, rate) step; return (size, rate, count, seconds, lost) rows."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from neony_ros.bag import BagReader

    folder = os.path.join(tempfile.mkdtemp(prefix='neony_bench_'), 'bag')
    recorder = start_recorder(folder)
    rclpy.init()
    node = rclpy.create_node('bench_counting')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    steps = []
    try:
        for size in sizes:
            for rate in RATES_HZ:
                topic = f'/bench/size{size}_rate{rate}'
                count = int(rate * seconds)
                took = publish_counting(node, lambda t: executor.spin_once(timeout_sec=t),
                                        [topic], rate, count, size)
                steps.append((size, rate, topic, count, took))
                print(f'  published {count} x {size} B on {topic} in {took:.2f} s', flush=True)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        out = stop_and_read(recorder, timeout_s=30.0)
    if recorder.returncode != 0:
        raise RuntimeError(f'recorder_node exited with {recorder.returncode}:\n{out}')
    reader = BagReader(folder)
    indices = {topic: [] for *_, topic, _, _ in steps}
    for topic, data, _ in reader.messages(topics=list(indices)):
        indices[topic].append(index_of(data))
    return [(size, rate, count, took, lost(indices[topic], count))
            for size, rate, topic, count, took in steps]


def main(argv=None):
    """Print each step and, per message size, the highest loss-free rate."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=2.0, help='publishing time per rate')
    parser.add_argument('--sizes', default='8,4096',
                        help='comma-separated data sizes in bytes (each >= 8)')
    args = parser.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(',')]
    if args.seconds <= 0 or any(s < 8 for s in sizes):
        parser.error('--seconds must be positive and every size at least 8 bytes.')
    apply_ros_defaults(own_domain=True)
    print(f'recorder_throughput: rates {", ".join(map(str, RATES_HZ))} msg/s for '
          f'{args.seconds:g} s each, data sizes {args.sizes} B', flush=True)
    rows = measure(args.seconds, sizes)
    for size in sizes:
        best = None
        for s, rate, count, took, missing in rows:
            if s != size:
                continue
            achieved = count / took
            mb_s = achieved * len(counting_message(0, size)) / 1e6
            print(f'size {size:6d} B  target {rate:6d}/s  achieved {achieved:8.0f} msg/s '
                  f'{mb_s:7.2f} MB/s  lost {missing}', flush=True)
            if missing == 0 and (best is None or achieved > best[0]):
                best = (achieved, mb_s)
        if best is None:
            print(f'recorder, {size} B messages: loss at every rate tried')
        else:
            print(f'recorder, {size} B messages: {best[0]:.0f} msg/s ({best[1]:.2f} MB/s) '
                  'with zero loss')


if __name__ == '__main__':
    main()
