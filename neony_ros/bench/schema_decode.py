"""Benchmark: decoding a bag's messages from its own ros2msg definitions, two libraries.

``python -m neony_ros.bench.schema_decode [--messages 20000] [--rounds 3]`` writes one MCAP
file with ``mcap_ros2``'s writer (not the project's): a ``test_msgs/msg/Arrays``-like type that
is not installed here (fixed arrays of every primitive, nested types, strings) and
sensor_msgs/msg/JointState (the robot's 14 joints), half the messages each. Then it decodes
every message's CDR from the definitions the file carries, once with ``mcap-ros2-support``
(``mcap_ros2._dynamic.generate_dynamic``) and once with the ``rosbags`` type store
(``get_types_from_msg`` + ``Typestore.deserialize_cdr``), rounds interleaved, and prints the
median messages/s of each and their ratio. Parsing the definitions is counted too (once per
type, as a reader does). No rclpy, no ROS graph.
"""

import argparse
import io
import math
import statistics
import sys
import time

from neony_ros.names import JOINT_STATES

ARRAYS = 'bench_msgs/msg/Arrays'
ARRAYS_DEFINITION = """\
bool[3] bool_values
byte[3] byte_values
char[3] char_values
float32[3] float32_values
float64[3] float64_values
int8[3] int8_values
uint8[3] uint8_values
int16[3] int16_values
uint16[3] uint16_values
int32[3] int32_values
uint32[3] uint32_values
int64[3] int64_values
uint64[3] uint64_values
string[3] string_values
BasicTypes[3] basic_types_values
float64[] samples
int32 ALPHA=7
================================================================================
MSG: bench_msgs/BasicTypes
bool bool_value
byte byte_value
float32 float32_value
float64 float64_value
int64 int64_value
string string_value
"""
JOINT_STATE = 'sensor_msgs/msg/JointState'
JOINT_STATE_DEFINITION = """\
std_msgs/Header header
string[] name
float64[] position
float64[] velocity
float64[] effort
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
"""
JOINTS = [f'joint_{i}' for i in range(14)]


def _arrays(i: int) -> dict:
    basic = [{'bool_value': bool(k % 2), 'byte_value': k, 'float32_value': 0.5 * k,
              'float64_value': i * 0.001 + k, 'int64_value': -i * k, 'string_value': f's{k}'}
             for k in range(3)]
    return {'bool_values': [True, False, bool(i % 2)], 'byte_values': [1, 2, 3],
            'char_values': [65, 66, 67], 'float32_values': [0.25, -1.5, float(i % 7)],
            'float64_values': [math.pi, -i * 0.5, 1e-300], 'int8_values': [-128, 0, 127],
            'uint8_values': [0, 128, 255], 'int16_values': [-32768, 0, 32767],
            'uint16_values': [0, 1, 65535], 'int32_values': [-i, 0, i],
            'uint32_values': [0, i, 2**32 - 1], 'int64_values': [-2**63, 0, 2**63 - 1],
            'uint64_values': [0, i, 2**64 - 1], 'string_values': ['a', '', f'n{i}'],
            'basic_types_values': basic, 'samples': [0.1 * k for k in range(i % 32)]}


def _joint_state(i: int) -> dict:
    t = i * 0.01
    return {'header': {'stamp': {'sec': i // 100, 'nanosec': (i % 100) * 10_000_000},
                       'frame_id': ''},
            'name': JOINTS, 'position': [0.4 * math.sin(t + k) for k in range(14)],
            'velocity': [0.4 * math.cos(t + k) for k in range(14)],
            'effort': [2.0 * math.sin(3 * t + k) for k in range(14)]}


def write_bag(messages: int) -> bytes:
    """Write an MCAP file with mcap_ros2's writer: ``messages`` messages on two topics."""
    from mcap_ros2.writer import Writer

    out = io.BytesIO()
    writer = Writer(out)
    schemas = {'/arrays': writer.register_msgdef(ARRAYS, ARRAYS_DEFINITION),
               JOINT_STATES: writer.register_msgdef(JOINT_STATE, JOINT_STATE_DEFINITION)}
    for i in range(messages):
        topic = '/arrays' if i % 2 else JOINT_STATES
        body = _arrays(i) if i % 2 else _joint_state(i)
        writer.write_message(topic, schemas[topic], body, log_time=i * 1000,
                             publish_time=i * 1000)
    writer.finish()
    return out.getvalue()


def read_raw(data: bytes) -> list[tuple[str, str, bytes]]:
    """(type name, definition, CDR) of every message, read once so decoding is timed alone."""
    from mcap.reader import make_reader

    out = []
    for schema, _channel, message in make_reader(io.BytesIO(data)).iter_messages():
        out.append((schema.name, schema.data.decode(), message.data))
    return out


def decode_mcap_ros2(raw) -> int:
    from mcap_ros2._dynamic import generate_dynamic

    decoders = {}
    for name, text, data in raw:
        decoder = decoders.get(name)
        if decoder is None:
            decoder = decoders[name] = generate_dynamic(name, text)[name]
        decoder(data)
    return len(raw)


def decode_rosbags(raw) -> int:
    from rosbags.typesys import get_types_from_msg, get_typestore, Stores

    store = get_typestore(Stores.EMPTY)
    known = set()
    for name, text, data in raw:
        if name not in known:
            store.register(get_types_from_msg(text, name))
            known.add(name)
        store.deserialize_cdr(data, name)
    return len(raw)


LIBRARIES = {'mcap-ros2-support': decode_mcap_ros2, 'rosbags': decode_rosbags}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--messages', type=int, default=20000)
    parser.add_argument('--rounds', type=int, default=3)
    args = parser.parse_args(argv)
    if args.messages < 2 or args.rounds < 1:
        parser.error('--messages must be at least 2 and --rounds at least 1')
    raw = read_raw(write_bag(args.messages))
    rates = {name: [] for name in LIBRARIES}
    for _ in range(args.rounds):
        for name, decode in LIBRARIES.items():
            start = time.perf_counter()
            count = decode(raw)
            rates[name].append(count / (time.perf_counter() - start))
    medians = {name: statistics.median(r) for name, r in rates.items()}
    print(f'{len(raw)} messages ({ARRAYS}-like and {JOINT_STATE}, half each), '
          f'median of {args.rounds} rounds:')
    for name, rate in medians.items():
        print(f'  {name:18s} {rate:10.0f} messages/s')
    ratio = medians['rosbags'] / medians['mcap-ros2-support']
    print(f'  rosbags / mcap-ros2-support: {ratio:.1f}x')
    return 0


if __name__ == '__main__':
    sys.exit(main())
