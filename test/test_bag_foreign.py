"""Bags from other writers, with types not installed here, read from their own definitions.

The bags are written here by rosbags' rosbag2 writer (a bag folder with metadata.yaml) and by
mcap-ros2-support's writer (lone .mcap files, also split into several, with Foxy-era
``pkg/Type`` names), with ``test_msgs`` types defined inline: test_msgs is not installed in
this environment, so nothing can come from an installed message class.
"""

import csv
import dataclasses
import importlib

from mcap.writer import Writer as McapWriter
from mcap_ros2.writer import Writer as Ros2McapWriter
import numpy as np
import pytest
from rclpy.parameter import Parameter
from rosbags.rosbag2 import StoragePlugin, Writer as RosbagsWriter
from rosbags.typesys import get_types_from_msg, get_typestore, Stores
from std_msgs.msg import Float64

from neony_ros.bag import BagError, BagReader
from neony_ros.bag_verbs import main
from neony_ros.bag_verbs.info import format_info
from neony_ros.nodes.player import PlayerNode
from neony_ros.params import UsageError
from neony_ros.ros import topics as ifc
from neony_ros.ros.inprocess import InProcessGraph

T0 = 1_765_000_000_000_000_000
ARRAYS = 'test_msgs/msg/Arrays'
BASIC_TYPES = 'test_msgs/msg/BasicTypes'
# The fields of test_msgs' BasicTypes and (a part of) Arrays, written as a user's own .msg.
BASIC_TYPES_MSG = """\
bool bool_value
byte byte_value
float32 float32_value
float64 float64_value
int8 int8_value
uint8 uint8_value
int16 int16_value
uint16 uint16_value
int32 int32_value
uint32 uint32_value
int64 int64_value
uint64 uint64_value
string string_value
"""
ARRAYS_MSG = """\
bool[3] bool_values
byte[3] byte_values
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
"""
SERVICE_EVENT_MSG = """\
service_msgs/ServiceEventInfo info
AddTwoInts_Request[<=1] request
AddTwoInts_Response[<=1] response
"""


def test_msgs_is_not_installed_here():
    with pytest.raises(ImportError):
        importlib.import_module('test_msgs.msg')


def plain(value):
    """Return a decoded message as dicts and lists, whatever library's classes it came in."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)
                if 'ClassVar' not in str(f.type)}  # rosbags' constants and __msgtype__
    if hasattr(value, 'get_fields_and_field_types'):
        return {f: plain(getattr(value, f)) for f in value.get_fields_and_field_types()}
    if isinstance(value, np.ndarray):
        return [plain(v) for v in value.tolist()]
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    return value


def typestore():
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg(BASIC_TYPES_MSG, BASIC_TYPES))
    store.register(get_types_from_msg(ARRAYS_MSG, ARRAYS))
    return store


def arrays_message(store, i):
    basic_cls, arrays_cls = store.types[BASIC_TYPES], store.types[ARRAYS]
    basic = [basic_cls(bool_value=bool(k % 2), byte_value=k, float32_value=0.5 * k,
                       float64_value=i + 0.1 * k, int8_value=-k, uint8_value=200 + k,
                       int16_value=-300 * k, uint16_value=60000 + k, int32_value=-i,
                       uint32_value=4_000_000_000 + k, int64_value=-2**63 + k,
                       uint64_value=2**64 - 1 - k, string_value=f'basic {i}.{k} ✓')
             for k in range(3)]
    return arrays_cls(
        bool_values=np.array([True, False, bool(i % 2)]),
        byte_values=np.array([0, 127, 255], dtype=np.uint8),
        float32_values=np.array([0.25, -1.5, i], dtype=np.float32),
        float64_values=np.array([np.pi, -i * 0.5, 1e-300]),
        int8_values=np.array([-128, 0, 127], dtype=np.int8),
        uint8_values=np.array([0, i, 255], dtype=np.uint8),
        int16_values=np.array([-32768, i, 32767], dtype=np.int16),
        uint16_values=np.array([0, i, 65535], dtype=np.uint16),
        int32_values=np.array([-2**31, i, 2**31 - 1], dtype=np.int32),
        uint32_values=np.array([0, i, 2**32 - 1], dtype=np.uint32),
        int64_values=np.array([-2**63, i, 2**63 - 1], dtype=np.int64),
        uint64_values=np.array([0, i, 2**64 - 1], dtype=np.uint64),
        string_values=['a', '', f'n{i}'], basic_types_values=basic,
        samples=np.array([0.1 * k for k in range(i)]))


def write_rosbags_bag(folder, n=4, services=False):
    """Write a bag folder with rosbags' writer: /arrays (not installed), /affect/frustration.

    Return the messages written per topic. ``services``: also two service event topics.
    """
    store = typestore()
    written = {'/arrays': [], ifc.FRUSTRATION.name: []}
    writer = RosbagsWriter(folder, version=9, storage_plugin=StoragePlugin.MCAP)
    with writer:
        arrays = writer.add_connection('/arrays', ARRAYS, typestore=store)
        frustration = writer.add_connection(ifc.FRUSTRATION.name, 'std_msgs/msg/Float64',
                                            typestore=store)
        float64 = store.types['std_msgs/msg/Float64']
        for i in range(n):
            msg = arrays_message(store, i)
            writer.write(arrays, T0 + 2 * i * 1000, store.serialize_cdr(msg, ARRAYS))
            written['/arrays'].append(msg)
            value = float64(data=0.5 * i)
            writer.write(frustration, T0 + (2 * i + 1) * 1000,
                         store.serialize_cdr(value, 'std_msgs/msg/Float64'))
            written[ifc.FRUSTRATION.name].append(value)
        if services:
            for name, count in (('/add_two_ints', 3), ('/robot/reset', 1)):
                events = writer.add_connection(
                    f'{name}/_service_event', 'example_interfaces/srv/AddTwoInts_Event',
                    msgdef=SERVICE_EVENT_MSG, rihs01='RIHS01_' + '0' * 64)
                for k in range(count):  # info counts events; it does not decode them
                    writer.write(events, T0 + 10_000 + k, b'\x00\x01\x00\x00' + bytes(8))
    return written


def write_old_style_mcap(path, values, log_times):
    """Write a lone .mcap with mcap-ros2-support's writer, Foxy-era names (test_msgs/Nested)."""
    with path.open('wb') as stream:
        writer = Ros2McapWriter(stream)
        schema = writer.register_msgdef(
            'test_msgs/Nested',
            'BasicTypes basic\nfloat64[] more\n' + '=' * 80 + '\nMSG: test_msgs/BasicTypes\n'
            + BASIC_TYPES_MSG)
        for value, t in zip(values, log_times):
            writer.write_message('/nested', schema, value, log_time=t, publish_time=t)
        writer.finish()


def nested(i):
    return {'basic': {'bool_value': bool(i % 2), 'byte_value': i, 'float32_value': 0.5,
                      'float64_value': -i / 3, 'int8_value': -i, 'uint8_value': i,
                      'int16_value': -i, 'uint16_value': i, 'int32_value': -i,
                      'uint32_value': i, 'int64_value': -i, 'uint64_value': i,
                      'string_value': f'v{i}'},
            'more': [float(k) for k in range(i)]}


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


# -- the reader ---------------------------------------------------------------------------------

def test_a_rosbags_bag_decodes_its_uninstalled_type_equal_to_what_was_written(tmp_path):
    written = write_rosbags_bag(tmp_path / 'bag')
    reader = BagReader(tmp_path / 'bag')
    assert reader.complete and reader.topics['/arrays'].type_name == ARRAYS
    got = {'/arrays': [], ifc.FRUSTRATION.name: []}
    for topic, msg, _t in reader.deserialized():
        got[topic].append(msg)
    assert [plain(m) for m in got['/arrays']] == [plain(m) for m in written['/arrays']]
    # the installed type still comes back as rclpy's class
    assert all(isinstance(m, Float64) for m in got[ifc.FRUSTRATION.name])
    assert [m.data for m in got[ifc.FRUSTRATION.name]] == [0.0, 0.5, 1.0, 1.5]


def test_old_pkg_type_names_split_files_and_a_lone_mcap_are_decoded(tmp_path):
    lone = tmp_path / 'lone.mcap'
    write_old_style_mcap(lone, [nested(i) for i in range(3)], [T0, T0 + 1, T0 + 2])
    reader = BagReader(lone)
    assert reader.topics['/nested'].type_name == 'test_msgs/Nested'
    got = [plain(m) for _t, m, _ in reader.deserialized('/nested')]
    assert [g['basic'] | {'more': g['more']} for g in got] == \
        [n['basic'] | {'more': n['more']} for n in map(nested, range(3))]

    split = tmp_path / 'split'
    split.mkdir()
    # file 0 holds the even log times, file 1 the odd: the reader merges them in time order
    write_old_style_mcap(split / 'split_0.mcap', [nested(i) for i in (0, 2, 4)],
                         [T0, T0 + 2, T0 + 4])
    write_old_style_mcap(split / 'split_1.mcap', [nested(i) for i in (1, 3)], [T0 + 1, T0 + 3])
    reader = BagReader(split)
    assert len(reader.files) == 2 and reader.message_count == 5
    assert [m.basic.byte_value for _t, m, _ in reader.deserialized()] == [0, 1, 2, 3, 4]


# -- neony_bag export ---------------------------------------------------------------------------

def test_export_writes_an_uninstalled_types_fields_as_columns(capsys, tmp_path):
    written = write_rosbags_bag(tmp_path / 'bag', n=3)
    out_csv = tmp_path / 'arrays.csv'
    code, out, err = run(capsys, 'export', tmp_path / 'bag', '--topics', '/arrays',
                         '--csv', out_csv)
    assert (code, err) == (0, '')
    assert out == f'/arrays: 3 rows x {2 + 13 * 3 + 13 * 3 + 2} columns -> {out_csv}\n'
    rows = list(csv.DictReader(out_csv.open()))
    header = list(rows[0])
    assert header[:5] == ['log_time_ns', 'log_time_s', 'bool_values.0', 'bool_values.1',
                          'bool_values.2']
    assert header[-2:] == ['samples.0', 'samples.1']  # row 2 has the most samples
    last, msg = rows[2], written['/arrays'][2]
    assert last['log_time_ns'] == str(T0 + 4000)
    assert last['uint64_values.2'] == str(2**64 - 1) and last['int8_values.0'] == '-128'
    assert last['float64_values.2'] == '1e-300' and last['float32_values.1'] == '-1.5'
    assert last['string_values.2'] == 'n2' and last['bool_values.2'] == 'False'
    assert last['basic_types_values.1.string_value'] == msg.basic_types_values[1].string_value
    assert last['samples.1'] == repr(0.1)
    assert rows[0]['samples.0'] == ''  # row 0 has no samples


def test_export_of_an_old_style_lone_mcap(capsys, tmp_path):
    lone = tmp_path / 'lone.mcap'
    write_old_style_mcap(lone, [nested(1), nested(2)], [T0, T0 + 5])
    code, out, err = run(capsys, 'export', lone, '--topics', '/nested', '--csv',
                         tmp_path / 'n.csv')
    assert (code, err) == (0, '')
    rows = list(csv.DictReader((tmp_path / 'n.csv').open()))
    assert [r['basic.string_value'] for r in rows] == ['v1', 'v2']
    assert [r['more.1'] for r in rows] == ['', '1.0']


def _raw_mcap(path, schema_name, definition, data, encoding='ros2msg'):
    """Write a file with mcap's own low-level writer: one schema (or none), one message."""
    with path.open('wb') as stream:
        writer = McapWriter(stream)
        writer.start(profile='ros2', library='test')
        schema_id = writer.register_schema(schema_name, encoding, definition.encode()) \
            if definition is not None else 0
        channel = writer.register_channel('/x', 'cdr', schema_id)
        writer.add_message(channel, log_time=T0, data=data, publish_time=T0)
        writer.finish()
    return path


@pytest.mark.parametrize('definition, data, sentence', [
    ('flot64[ x\n', b'\x00\x01\x00\x00' + bytes(8),
     'The definition of test_msgs/msg/Broken in the bag does not parse: '),
    ('float64 x\nfloat64 y\n', b'\x00\x01\x00\x00' + bytes(8),
     f'The message on /x logged at {T0} ns does not decode as test_msgs/msg/Broken: '),
    (None, bytes(12), None),
])
def test_a_definition_that_does_not_parse_or_fit_is_one_sentence_and_exit_2(
        capsys, tmp_path, definition, data, sentence):
    bag = _raw_mcap(tmp_path / 'b.mcap', 'test_msgs/msg/Broken', definition, data)
    code, out, err = run(capsys, 'export', bag, '--topics', '/x', '--csv', tmp_path / 'x.csv')
    assert code == 2 and out == ''
    assert err.count('\n') == 1 and err.startswith('neony_bag export: ') and err.endswith('.\n')
    if sentence is not None:
        assert err.startswith(f'neony_bag export: {sentence}')
    else:  # a channel with no schema: the type is unknown, and nothing says what it was
        assert 'carries no definition' in err or 'not of the form' in err
    assert not (tmp_path / 'x.csv').exists()


def test_an_empty_definition_is_a_message_with_no_fields(capsys, tmp_path):
    """rosbag2 (and rosbags) store a type with no fields, test_msgs/msg/Empty, as ''."""
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg('', 'test_msgs/msg/Empty'))
    with RosbagsWriter(tmp_path / 'bag', version=9, storage_plugin=StoragePlugin.MCAP) as w:
        empty = w.add_connection('/empty', 'test_msgs/msg/Empty', typestore=store)
        message = store.types['test_msgs/msg/Empty']()
        for i in range(3):
            w.write(empty, T0 + i, store.serialize_cdr(message, 'test_msgs/msg/Empty'))
    reader = BagReader(tmp_path / 'bag')
    info = reader.topics['/empty']
    assert (info.definition, info.definition_encoding) == ('', 'ros2msg')
    assert [(t, n) for t, _m, n in reader.deserialized()] == [('/empty', T0 + i)
                                                             for i in range(3)]
    code, out, err = run(capsys, 'export', tmp_path / 'bag', '--topics', '/empty', '--csv',
                         tmp_path / 'e.csv')
    assert code == 0 and err == '' and out.startswith('/empty: 3 rows x 2 columns')
    with (tmp_path / 'e.csv').open(newline='') as stream:
        rows = list(csv.reader(stream))
    assert rows[0] == ['log_time_ns', 'log_time_s'] and len(rows) == 4
    code, out, err = run(capsys, 'recover', tmp_path / 'bag', '-o', tmp_path / 'copy')
    assert code == 0 and err == ''
    copied = BagReader(tmp_path / 'copy').topics['/empty']
    assert (copied.definition, copied.definition_encoding, copied.message_count) == (
        '', 'ros2msg', 3)


def test_a_definition_in_another_encoding_is_named_in_the_sentence(tmp_path):
    bag = _raw_mcap(tmp_path / 'b.mcap', 'test_msgs/msg/Idl', 'module test_msgs {};',
                    bytes(12), encoding='ros2idl')
    with pytest.raises(BagError) as info:
        BagReader(bag).decoders()
    assert str(info.value) == ('The message type test_msgs/msg/Idl is not installed and the '
                               'bag defines it as ros2idl, not ros2msg, so its messages can '
                               'only be read as bytes.')


# -- neony_bag info -----------------------------------------------------------------------------

def test_info_lists_service_event_topics_under_services_as_ros2_bag_info(capsys, tmp_path):
    write_rosbags_bag(tmp_path / 'bag', n=2, services=True)
    code, out, err = run(capsys, 'info', tmp_path / 'bag')
    assert (code, err) == (0, '')
    lines = out.split('\n')
    assert lines[8] == 'Messages:          4'  # service events are not counted here
    assert lines[9:] == [
        'Topic information: Topic: /affect/frustration | Type: std_msgs/msg/Float64 | '
        'Count: 2 | Serialization Format: cdr',
        ' ' * 19 + 'Topic: /arrays | Type: test_msgs/msg/Arrays | Count: 2 | '
        'Serialization Format: cdr',
        'Service:           2',
        'Service information: Service: /add_two_ints | Type: example_interfaces/srv/AddTwoInts '
        '| Event Count: 3 | Serialization Format: cdr',
        ' ' * 21 + 'Service: /robot/reset | Type: example_interfaces/srv/AddTwoInts | '
        'Event Count: 1 | Serialization Format: cdr',
        '']
    code, out, _ = run(capsys, 'info', '-t', tmp_path / 'bag')
    assert (code, out) == (0, '/affect/frustration\n/arrays\n')  # ros2 bag info -t's list


def test_a_hidden_topic_named_like_a_service_event_but_of_a_message_type_is_a_topic(tmp_path):
    bag = _raw_mcap(tmp_path / 'b.mcap', 'std_msgs/msg/Float64', 'float64 data\n',
                    b'\x00\x01\x00\x00' + bytes(8))
    reader = BagReader(bag)
    text = format_info(reader, ['b.mcap'])
    assert 'Topic information: Topic: /x |' in text and 'Service:           0' in text


# -- player_node --------------------------------------------------------------------------------

@pytest.fixture
def graph():
    g = InProcessGraph(probe_name='foreign_player_probe')
    yield g
    g.close()


def test_the_player_skips_an_uninstalled_type_with_one_sentence_and_plays_the_rest(
        graph, tmp_path):
    write_rosbags_bag(tmp_path / 'bag', n=4)
    values = []
    graph.probe.create_subscription(Float64, ifc.FRUSTRATION.name,
                                    lambda m: values.append(m.data), 100)
    overrides = [Parameter('bag', value=str(tmp_path / 'bag')),
                 Parameter('start_delay_s', value=0.0), Parameter('wait_for_subscribers', value=1),
                 Parameter('rate', value=10.0)]
    node = graph.add(PlayerNode(exit_at_end=False, context=graph.context,
                                parameter_overrides=overrides))
    sentence = ('/arrays is not replayed: its type test_msgs/msg/Arrays is not installed here, '
                'and publishing needs the installed type (as ros2 bag play does).')
    assert node.skipped == {'/arrays': sentence}
    assert node.topics == [ifc.FRUSTRATION.name]
    assert graph.spin_until(lambda: node.finished and len(values) == 4, 20.0)
    assert values == [0.0, 0.5, 1.0, 1.5]


def test_the_player_refuses_a_named_topic_of_an_uninstalled_type(graph, tmp_path):
    write_rosbags_bag(tmp_path / 'bag', n=1)
    overrides = [Parameter('bag', value=str(tmp_path / 'bag')),
                 Parameter('topics', value=['/arrays'])]
    with pytest.raises(UsageError) as info:
        graph.add(PlayerNode(exit_at_end=False, context=graph.context,
                             parameter_overrides=overrides))
    assert str(info.value).startswith('/arrays is not replayed: its type test_msgs/msg/Arrays')
