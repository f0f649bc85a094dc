"""Benchmark: BagWriter throughput for /joint_states-sized messages, per chunk compression.

``python -m neony_ros.bench.bag_throughput [--messages 20000] [--rounds 3]`` writes the same
stream of sensor_msgs/JointState messages (the robot's 14 joints, positions, velocities and
efforts changing every message as in a walk, CDR as a recorder receives it) into a fresh bag per
compression (none, zstd, lz4) and prints, per compression, the median over the rounds (taken
interleaved, so machine noise hits all alike) of messages/s and MB/s of message data
(add_topic to close, metadata.yaml written), and the file size against the data size.
No ROS graph is involved: this is the bag format's own cost, the ceiling of any recorder.
"""

import argparse
import math
from pathlib import Path
import statistics
import struct
import sys
import tempfile
import time

from neony_ros.bag import BagWriter, QosRecord
from neony_ros.joints import ARM_JOINT_NAMES, LEG_JOINT_NAMES
from neony_ros.names import JOINT_STATES

JOINTS = LEG_JOINT_NAMES + ARM_JOINT_NAMES
COMPRESSIONS = ('none', 'zstd', 'lz4')


def _cdr_string(text: str, offset: int) -> tuple[bytes, int]:
    raw = text.encode() + b'\0'
    out = b'\0' * (-offset % 4) + struct.pack('<I', len(raw)) + raw
    return out, offset + len(out)


def joint_state_cdr(t: float, stamp_ns: int) -> bytes:
    """One JointState in little-endian CDR: header, names, positions, velocities, efforts.

    Written by hand so the benchmark needs no rclpy; the test suite checks it against rclpy.
    """
    body = struct.pack('<iI', stamp_ns // 10**9, stamp_ns % 10**9)
    part, offset = _cdr_string('', len(body))  # frame_id
    body += part
    body += b'\0' * (-offset % 4) + struct.pack('<I', len(JOINTS))
    offset = len(body)
    for name in JOINTS:
        part, offset = _cdr_string(name, offset)
        body += part
    for values in ([0.4 * math.sin(t + i) for i in range(len(JOINTS))],
                   [0.4 * math.cos(t + i) for i in range(len(JOINTS))],
                   [2.0 * math.sin(3 * t + i) for i in range(len(JOINTS))]):
        body += b'\0' * (-len(body) % 4) + struct.pack('<I', len(values))
        body += b'\0' * (-len(body) % 8) + struct.pack(f'<{len(values)}d', *values)
    return b'\x00\x01\x00\x00' + body


def write_once(folder: Path, compression: str, stream: list[tuple[bytes, int]]) -> float:
    """Write ``stream`` into a new bag; return the wall seconds it took."""
    start = time.perf_counter()
    writer = BagWriter(folder, compression=compression)
    writer.add_topic(JOINT_STATES, 'sensor_msgs/msg/JointState', [QosRecord(depth=100)])
    for data, t in stream:
        writer.write(JOINT_STATES, data, t)
    writer.close()
    return time.perf_counter() - start


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--messages', type=int, default=20000)
    parser.add_argument('--rounds', type=int, default=3)
    args = parser.parse_args(argv)
    if args.messages < 1 or args.rounds < 1:
        print('--messages and --rounds must be at least 1.', file=sys.stderr)
        return 2
    t0 = 1_765_000_000_000_000_000
    stream = [(joint_state_cdr(i * 0.004, t0 + i * 4_000_000), t0 + i * 4_000_000)
              for i in range(args.messages)]  # 250 Hz of sim time
    data_bytes = sum(len(d) for d, _ in stream)
    print(f'bag writer: {args.messages} JointState messages of {len(stream[0][0])} bytes '
          f'({len(JOINTS)} joints), {args.rounds} interleaved rounds, median', flush=True)
    times: dict[str, list[float]] = {c: [] for c in COMPRESSIONS}
    sizes: dict[str, int] = {}
    with tempfile.TemporaryDirectory(prefix='neony_bag_bench_') as tmp:
        for r in range(args.rounds):
            for compression in COMPRESSIONS:
                folder = Path(tmp) / f'{compression}_{r}'
                times[compression].append(write_once(folder, compression, stream))
                sizes[compression] = (folder / f'{folder.name}_0.mcap').stat().st_size
            print(f'  round {r + 1}/{args.rounds} done', flush=True)
    for compression in COMPRESSIONS:
        seconds = statistics.median(times[compression])
        print(f'  {compression:5s} {args.messages / seconds:10.0f} messages/s '
              f'{data_bytes / seconds / 1e6:7.1f} MB/s   file {sizes[compression] / 1e6:6.2f} MB '
              f'= {sizes[compression] / data_bytes:5.1%} of the data')
    return 0


if __name__ == '__main__':
    sys.exit(main())
