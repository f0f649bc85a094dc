"""The bag format: round trips through BagWriter, read back by BagReader and by ``rosbags``.

``rosbags`` is an independent implementation of rosbag2 (metadata.yaml, its MCAP storage,
CDR and RIHS01 hashing): a bag it opens, describes and deserialises the same way is a bag that
rosbag2 tools open too.
"""

import json
from pathlib import Path
import subprocess
import sys

from bag_samples import messages_equal, T0, write_bag
from mcap.reader import make_reader
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosDurability, QosHistory, QosLiveliness, QosReliability
from rosbags.rosbag2 import Reader as RosbagsReader, StoragePlugin, Writer as RosbagsWriter
from rosbags.typesys import get_types_from_msg, get_typestore, Stores
import yaml

from neony_ros.bag import BagError, BagReader, BagWriter, message_class, QosRecord
from neony_ros.bag.definitions import message_definition, share_dir, type_hash
from neony_ros.bag.metadata import BagMetadata

REPO = Path(__file__).resolve().parent.parent


def installed_hash(type_name):
    pkg, _, name = type_name.split('/')
    hashes = json.loads((share_dir(pkg) / 'msg' / f'{name}.json').read_text())['type_hashes']
    return next(h['hash_string'] for h in hashes if h['type_name'] == type_name)


# -- our reader ----------------------------------------------------------------------------

def test_reader_finds_every_topic_type_hash_qos_and_count(bag, sample_list):
    with BagReader(bag) as reader:
        assert reader.complete and reader.notice is None
        assert set(reader.topics) == {s.topic for s in sample_list}
        for s in sample_list:
            info = reader.topics[s.topic]
            assert info.type_name == s.type_name
            assert info.serialization_format == 'cdr'
            assert info.offered_qos == s.qos
            assert info.type_hash == installed_hash(s.type_name)
            assert info.type_hash.startswith('RIHS01_')
            assert info.message_count == len(s.messages)


def test_reader_returns_the_same_bytes_times_and_order(bag, stream):
    with BagReader(bag) as reader:
        assert list(reader.messages()) == stream
        assert reader.start_ns == stream[0][2] and reader.end_ns == stream[-1][2]
        assert reader.duration_ns == stream[-1][2] - stream[0][2]
        assert reader.message_count == len(stream)
        assert reader.size_bytes == sum(p.stat().st_size for p in bag.iterdir())


def test_reader_deserialises_every_message_with_rclpy(bag, sample_list):
    sent = {s.topic: list(s.messages) for s in sample_list}
    with BagReader(bag) as reader:
        for topic, msg, _t in reader.deserialized():
            assert messages_equal(msg, sent[topic].pop(0))
    assert not any(sent.values())


def test_reader_filters_topics_and_start_time(bag, stream):
    with BagReader(bag) as reader:
        got = list(reader.messages(topics=['/neony/log', '/q'], start_ns=stream[5][2]))
    assert got == [m for m in stream[5:] if m[0] in ('/neony/log', '/q')]


def test_unknown_topic_is_refused_with_the_bag_topics_named(bag):
    with pytest.raises(BagError, match=r'Topic /nope is not in the bag; it has .*/joint_states'):
        list(BagReader(bag).messages(topics=['/nope']))


def test_serialize_message_bytes_are_stored_exactly(tmp_path):
    data = serialize_message(message_class('sensor_msgs/msg/JointState')(name=['a']))
    with BagWriter(tmp_path / 'b') as writer:
        writer.add_topic('/j', 'sensor_msgs/msg/JointState', [QosRecord()])
        writer.write('/j', data, 5, publish_time_ns=3)
    assert list(BagReader(tmp_path / 'b').messages()) == [('/j', data, 5)]
    with open(tmp_path / 'b' / 'b_0.mcap', 'rb') as stream:
        (_s, _c, message), = make_reader(stream).iter_messages()
    assert (message.log_time, message.publish_time) == (5, 3)


# -- rosbags, the independent implementation ---------------------------------------------------

def test_rosbags_sees_the_same_topics_types_hashes_qos_and_counts(bag, sample_list, stream):
    with RosbagsReader(bag) as reader:
        by_topic = {c.topic: c for c in reader.connections}
        assert set(by_topic) == {s.topic for s in sample_list}
        for s in sample_list:
            conn = by_topic[s.topic]
            assert conn.msgtype == s.type_name
            assert conn.digest == installed_hash(s.type_name)
            assert conn.msgcount == len(s.messages)
            assert conn.ext.serialization_format == 'cdr'
            qos = conn.ext.offered_qos_profiles
            assert len(qos) == len(s.qos)
            for theirs, ours in zip(qos, s.qos):
                assert theirs.history == QosHistory[ours.history.upper()]
                assert theirs.depth == ours.depth
                assert theirs.reliability == QosReliability[ours.reliability.upper()]
                assert theirs.durability == QosDurability[ours.durability.upper()]
                assert theirs.liveliness == QosLiveliness[ours.liveliness.upper()]
                assert (theirs.deadline.sec * 10**9 + theirs.deadline.nsec == ours.deadline_ns)
                assert (theirs.lifespan.sec * 10**9 + theirs.lifespan.nsec == ours.lifespan_ns)
                lease = theirs.liveliness_lease_duration
                assert lease.sec * 10**9 + lease.nsec == ours.liveliness_lease_duration_ns
                assert theirs.avoid_ros_namespace_conventions == \
                    ours.avoid_ros_namespace_conventions
        assert reader.message_count == len(stream)
        assert reader.start_time == stream[0][2]
        assert reader.ros_distro == 'jazzy'
        got = [(c.topic, bytes(raw), t) for c, t, raw in reader.messages()]
    assert got == stream


def test_rosbags_deserialises_every_message_with_the_definitions_stored_in_the_bag(
        bag, sample_list):
    sent = {s.topic: list(s.messages) for s in sample_list}
    with AnyReader([bag]) as reader:  # no default typestore: only the bag's own definitions
        assert {c.msgdef.data for c in reader.connections} == \
            {message_definition(s.type_name) for s in sample_list}
        for conn, _t, raw in reader.messages():
            theirs = reader.deserialize(raw, conn.msgtype)
            ours = sent[conn.topic].pop(0)
            # re-serialise rosbags' message and decode it with rclpy: the same values
            again = deserialize_message(bytes(reader.typestore.serialize_cdr(theirs,
                                                                             conn.msgtype)),
                                        type(ours))
            assert messages_equal(again, ours)
    assert not any(sent.values())


def _same_values(theirs, ours) -> bool:
    """Compare a decoded message of any library with an rclpy message, field by field."""
    if hasattr(ours, 'get_fields_and_field_types'):
        return all(_same_values(getattr(theirs, f), getattr(ours, f))
                   for f in ours.get_fields_and_field_types())
    if isinstance(ours, str):
        return theirs == ours
    if hasattr(ours, '__len__'):
        return len(theirs) == len(ours) and all(_same_values(a, b) for a, b in zip(theirs, ours))
    return theirs == ours


def test_foxgloves_decoder_reads_every_message_from_the_mcap_file_alone(bag, sample_list):
    # mcap-ros2-support parses the ros2msg schema text the way Foxglove does, with no ROS
    from mcap_ros2.decoder import DecoderFactory
    sent = {s.topic: list(s.messages) for s in sample_list}
    with open(bag / 'run_bag_0.mcap', 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _schema, channel, _message, decoded in reader.iter_decoded_messages():
            assert _same_values(decoded, sent[channel.topic].pop(0))
    assert not any(sent.values())


def test_stored_definitions_hash_to_the_installed_rihs01(sample_list):
    for s in sample_list:
        store = get_typestore(Stores.EMPTY)
        store.register(get_types_from_msg(message_definition(s.type_name), s.type_name))
        assert store.hash_rihs01(s.type_name) == type_hash(s.type_name)


def test_schema_text_appends_dependencies_depth_first_as_rosbag2_does():
    text = message_definition('nav_msgs/msg/Odometry')
    separator = '\n' + '=' * 80 + '\nMSG: '
    parts = text.split(separator)
    assert parts[0] == (share_dir('nav_msgs') / 'msg' / 'Odometry.msg').read_text()
    names = [p.split('\n', 1)[0] for p in parts[1:]]
    assert names == ['geometry_msgs/PoseWithCovariance', 'geometry_msgs/Pose',
                     'geometry_msgs/Point', 'geometry_msgs/Quaternion',
                     'geometry_msgs/TwistWithCovariance', 'geometry_msgs/Twist',
                     'geometry_msgs/Vector3', 'std_msgs/Header', 'builtin_interfaces/Time']
    for name, part in zip(names, parts[1:]):
        pkg, msg = name.split('/')
        assert part.split('\n', 1)[1] == (share_dir(pkg) / 'msg' / f'{msg}.msg').read_text()


def test_mcap_records_are_those_of_rosbag2s_mcap_plugin(bag, sample_list):
    with open(bag / 'run_bag_0.mcap', 'rb') as stream:
        reader = make_reader(stream)
        header = reader.get_header()
        summary = reader.get_summary()
        records = list(reader.iter_metadata())
    assert header.profile == 'ros2' and header.library.startswith('neony_ros ')
    assert {s.encoding for s in summary.schemas.values()} == {'ros2msg'}
    assert sorted(s.name for s in summary.schemas.values()) == \
        sorted(s.type_name for s in sample_list)
    for channel in summary.channels.values():
        assert channel.message_encoding == 'cdr'
        assert set(channel.metadata) == {'offered_qos_profiles', 'topic_type_hash'}
        s = next(x for x in sample_list if x.topic == channel.topic)
        assert [QosRecord.from_dict(q)
                for q in yaml.safe_load(channel.metadata['offered_qos_profiles'])] == s.qos
        assert channel.metadata['topic_type_hash'] == installed_hash(s.type_name)
    assert [r.name for r in records] == ['rosbag2', 'rosbag2']  # at open and at close
    final = yaml.safe_load(records[-1].metadata['serialized_metadata'])
    assert final['version'] == 9 and final['message_count'] == summary.statistics.message_count


def test_metadata_yaml_has_rosbag2s_fields_in_rosbag2s_order(bag, sample_list, stream):
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert list(info) == ['version', 'storage_identifier', 'duration', 'starting_time',
                          'message_count', 'topics_with_message_count', 'compression_format',
                          'compression_mode', 'relative_file_paths', 'files', 'custom_data',
                          'ros_distro']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['starting_time'] == {'nanoseconds_since_epoch': T0}
    assert info['duration'] == {'nanoseconds': stream[-1][2] - T0}
    assert info['message_count'] == len(stream)
    assert info['relative_file_paths'] == ['run_bag_0.mcap']
    assert info['files'] == [{'path': 'run_bag_0.mcap',
                              'starting_time': {'nanoseconds_since_epoch': T0},
                              'duration': {'nanoseconds': stream[-1][2] - T0},
                              'message_count': len(stream)}]
    # chunk compression lives inside the MCAP file: rosbag2's file/message compression is off
    assert info['compression_format'] == '' and info['compression_mode'] == ''
    assert info['custom_data'] is None and info['ros_distro'] == 'jazzy'
    # yaml-cpp's layout: sequences indented under their key, no newline after the last line
    text = (bag / 'metadata.yaml').read_text()
    assert '\n  topics_with_message_count:\n    - topic_metadata:\n        name: ' in text
    assert text.endswith('\n  custom_data: ~\n  ros_distro: jazzy')
    entry = info['topics_with_message_count'][0]
    assert list(entry) == ['topic_metadata', 'message_count']
    assert list(entry['topic_metadata']) == ['name', 'type', 'serialization_format',
                                             'offered_qos_profiles', 'type_description_hash']
    assert list(entry['topic_metadata']['offered_qos_profiles'][0]) == [
        'history', 'depth', 'reliability', 'durability', 'deadline', 'lifespan', 'liveliness',
        'liveliness_lease_duration', 'avoid_ros_namespace_conventions']
    assert entry['topic_metadata']['offered_qos_profiles'][0]['deadline'] == \
        {'sec': 9223372036, 'nsec': 854775807}  # rmw's infinite duration


# -- compression, split files, several bags -----------------------------------------------------

@pytest.mark.parametrize('compression', ['zstd', 'lz4'])
def test_compressed_bag_round_trips_through_both_readers(tmp_path, sample_list, stream,
                                                         compression):
    folder = tmp_path / compression
    write_bag(folder, sample_list, stream, compression=compression, chunk_size=2000)
    with open(folder / f'{compression}_0.mcap', 'rb') as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    assert len(chunks) > 1 and {c.compression for c in chunks} == {compression}
    assert list(BagReader(folder).messages()) == stream
    with RosbagsReader(folder) as reader:
        assert [(c.topic, bytes(raw), t) for c, t, raw in reader.messages()] == stream


def test_compression_shrinks_repetitive_joint_states(tmp_path):
    from sensor_msgs.msg import JointState
    data = serialize_message(JointState(name=[f'joint_{i}' for i in range(18)],
                                        position=[0.0] * 18, velocity=[0.0] * 18))
    sizes = {}
    for compression in ('none', 'zstd', 'lz4'):
        with BagWriter(tmp_path / compression, compression=compression) as writer:
            writer.add_topic('/joint_states', 'sensor_msgs/msg/JointState', [QosRecord()])
            for i in range(2000):
                writer.write('/joint_states', data, T0 + i)
        sizes[compression] = (tmp_path / compression / f'{compression}_0.mcap').stat().st_size
    assert sizes['zstd'] < sizes['none'] / 5 and sizes['lz4'] < sizes['none'] / 3


def test_split_files_are_listed_and_read_as_one_bag(tmp_path, sample_list, stream):
    folder = tmp_path / 'split'
    thirds = [stream[:7], stream[7:13], stream[13:]]
    with BagWriter(folder) as writer:
        for s in sample_list:
            writer.add_topic(s.topic, s.type_name, s.qos)
        for k, part in enumerate(thirds):
            if k:
                assert writer.split() == folder / f'split_{k}.mcap'
            for topic, data, t in part:
                writer.write(topic, data, t)
    assert writer.files == [folder / f'split_{k}.mcap' for k in range(3)]
    meta = BagMetadata.from_yaml((folder / 'metadata.yaml').read_text(), 'metadata.yaml')
    assert [f.path for f in meta.files] == [f'split_{k}.mcap' for k in range(3)]
    assert [f.message_count for f in meta.files] == [len(p) for p in thirds]
    assert [f.starting_time_ns for f in meta.files] == [p[0][2] for p in thirds]
    assert [f.duration_ns for f in meta.files] == [p[-1][2] - p[0][2] for p in thirds]
    for k, part in enumerate(thirds):  # each file stands alone: schemas and channels repeated
        assert list(BagReader(folder / f'split_{k}.mcap').messages()) == part
    assert list(BagReader(folder).messages()) == stream
    with RosbagsReader(folder) as reader:
        assert [(c.topic, bytes(raw), t) for c, t, raw in reader.messages()] == stream


def test_several_bags_are_read_merged_in_log_time_order(tmp_path, sample_list, stream):
    evens, odds = stream[0::2], stream[1::2]
    write_bag(tmp_path / 'a', sample_list, evens)
    write_bag(tmp_path / 'b', sample_list, odds)
    reader = BagReader([tmp_path / 'b', tmp_path / 'a' / 'a_0.mcap'])
    assert list(reader.messages()) == stream
    assert reader.topics['/q'].message_count == 3


def test_reader_reads_a_bag_that_rosbags_wrote(tmp_path, sample_list, stream):
    store = get_typestore(Stores.ROS2_JAZZY)
    writer = RosbagsWriter(tmp_path / 'theirs', version=9, storage_plugin=StoragePlugin.MCAP)
    with writer:
        conns = {s.topic: writer.add_connection(s.topic, s.type_name, typestore=store)
                 for s in sample_list}
        for topic, data, t in stream:
            writer.write(conns[topic], t, data)
    reader = BagReader(tmp_path / 'theirs')
    assert reader.complete
    assert list(reader.messages()) == stream
    assert {n: t.type_name for n, t in reader.topics.items()} == \
        {s.topic: s.type_name for s in sample_list}


def test_empty_bag_has_rosbag2s_empty_times_and_opens_in_rosbags(tmp_path):
    with BagWriter(tmp_path / 'empty') as writer:
        writer.add_topic('/x', 'std_msgs/msg/Float64', [QosRecord()])
    info = yaml.safe_load((tmp_path / 'empty' / 'metadata.yaml').read_text())
    assert info['rosbag2_bagfile_information']['message_count'] == 0
    reader = BagReader(tmp_path / 'empty')
    assert reader.topics['/x'].message_count == 0 and list(reader.messages()) == []
    with RosbagsReader(tmp_path / 'empty') as theirs:
        assert theirs.message_count == 0 and theirs.connections[0].topic == '/x'


def test_bags_that_disagree_on_a_topics_type_are_not_read_as_one(tmp_path):
    for name, type_name in (('a', 'std_msgs/msg/Float64'), ('b', 'std_msgs/msg/String')):
        with BagWriter(tmp_path / name) as writer:
            writer.add_topic('/x', type_name, [QosRecord()])
    with pytest.raises(BagError, match='Topic /x has type std_msgs/msg/Float64 in one file '
                       'and std_msgs/msg/String in .*: these are not one bag'):
        BagReader([tmp_path / 'a', tmp_path / 'b'])


def test_paths_that_are_not_bags_get_one_sentence(tmp_path):
    (tmp_path / 'notes.txt').write_text('hello')
    with pytest.raises(BagError, match=r'notes.txt is not an MCAP file \(it does not start '):
        BagReader(tmp_path / 'notes.txt')
    (tmp_path / 'emptydir').mkdir()
    with pytest.raises(BagError, match='is not a bag: it holds neither metadata.yaml nor'):
        BagReader(tmp_path / 'emptydir')
    with pytest.raises(BagError, match='does not exist'):
        BagReader(tmp_path / 'missing')


# -- writer refusals -----------------------------------------------------------------------------

def test_writer_refuses_a_non_empty_folder(tmp_path):
    (tmp_path / 'used').mkdir()
    (tmp_path / 'used' / 'x').write_text('')
    with pytest.raises(BagError, match='already exists and is not an empty folder'):
        BagWriter(tmp_path / 'used')
    BagWriter(tmp_path / 'fresh_empty_is_fine').close()


@pytest.mark.parametrize('kwargs, match', [
    ({'compression': 'gzip'}, "Compression 'gzip' is not one of none, zstd, lz4"),
    ({'chunk_size': 0}, 'chunk_size must be a positive number of bytes'),
    ({'max_chunk_age_s': 0}, 'max_chunk_age_s must be positive'),
])
def test_writer_refuses_bad_options(tmp_path, kwargs, match):
    with pytest.raises(BagError, match=match):
        BagWriter(tmp_path / 'b', **kwargs)


def test_writer_refuses_unknown_types_topics_and_late_writes(tmp_path):
    writer = BagWriter(tmp_path / 'b')
    with pytest.raises(BagError, match="'no_such_msgs' is not installed"):
        writer.add_topic('/x', 'no_such_msgs/msg/Thing', [QosRecord()])
    with pytest.raises(BagError, match='is not of the form pkg/msg/Type'):
        writer.add_topic('/x', 'Float64', [QosRecord()])
    with pytest.raises(BagError, match='call add_topic first'):
        writer.write('/x', b'', 1)
    writer.add_topic('/x', 'std_msgs/msg/Float64', [QosRecord()])
    writer.add_topic('/x', 'std_msgs/msg/Float64', [QosRecord()])  # again: no-op
    with pytest.raises(BagError, match='already in the bag with type std_msgs/msg/Float64'):
        writer.add_topic('/x', 'std_msgs/msg/String', [QosRecord()])
    writer.write('/x', bytes(12), 1)
    writer.close()
    writer.close()  # idempotent
    with pytest.raises(BagError, match='is closed'):
        writer.write('/x', bytes(12), 2)
    assert writer.message_counts == {'/x': 1}


# -- QoS records ------------------------------------------------------------------------------

def test_qos_record_reads_rosbag2_strings_and_pre_v9_integers():
    record = QosRecord(history='keep_all', depth=0, reliability='best_effort',
                       durability='transient_local', deadline_ns=1_000_000_007,
                       liveliness='manual_by_topic')
    assert QosRecord.from_dict(record.to_dict()) == record
    legacy = {'history': 1, 'depth': 5, 'reliability': 2, 'durability': 1,
              'deadline': {'sec': 0, 'nsec': 0}, 'lifespan': {'sec': 0, 'nsec': 0},
              'liveliness': 3, 'liveliness_lease_duration': {'sec': 0, 'nsec': 0},
              'avoid_ros_namespace_conventions': False}
    assert QosRecord.from_dict(legacy) == QosRecord(
        depth=5, reliability='best_effort', durability='transient_local', deadline_ns=0,
        lifespan_ns=0, liveliness='manual_by_topic', liveliness_lease_duration_ns=0)
    with pytest.raises(BagError, match="QoS reliability 'sure' is not one of"):
        QosRecord(reliability='sure')
    with pytest.raises(BagError, match='QoS depth must be a non-negative integer'):
        QosRecord(depth=-1)


# -- without ROS -------------------------------------------------------------------------------

NO_ROS = """
import sys
class NoRos:
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in ('rclpy', 'rosidl_runtime_py', 'ament_index_python'):
            raise ImportError('no ROS here: ' + name)
sys.meta_path.insert(0, NoRos())
from neony_ros.bag import BagReader, BagWriter, QosRecord
w = BagWriter(sys.argv[1] + '/new')
w.add_topic('/x', 'std_msgs/msg/Float64', [QosRecord()])
w.write('/x', bytes(12), 7)
w.close()
r = BagReader(sys.argv[1] + '/run_bag')
new = BagReader(sys.argv[1] + '/new')
print(r.message_count, r.start_ns, len(list(r.messages())), len(new.topics))
topic, msg, t = next(r.deserialized(['/affect/frustration']))
print(topic, type(msg).__module__.split('.')[0], msg.data, t)
"""


def test_bags_are_written_and_read_without_rclpy(bag, stream):
    out = subprocess.run([sys.executable, '-c', NO_ROS, str(bag.parent)], cwd=REPO,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0].split() == [str(len(stream)), str(T0), str(len(stream)), '1']
    # without rclpy every type is decoded from the definition the bag carries (rosbags)
    assert lines[1] == f'/affect/frustration rosbags 0.0 {T0}'


# -- the benchmark's messages ------------------------------------------------------------------

def test_benchmark_joint_states_are_the_cdr_rclpy_and_rosbags_read(capsys):
    from sensor_msgs.msg import JointState

    from neony_ros.bench.bag_throughput import joint_state_cdr, JOINTS, main as bench_main
    raw = joint_state_cdr(0.5, T0 + 123)
    msg = deserialize_message(raw, JointState)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (T0 // 10**9, 123)
    assert list(msg.name) == list(JOINTS) and len(msg.effort) == len(JOINTS)
    store = get_typestore(Stores.ROS2_JAZZY)
    theirs = store.deserialize_cdr(raw, 'sensor_msgs/msg/JointState')
    assert bytes(store.serialize_cdr(theirs, 'sensor_msgs/msg/JointState')) == raw
    assert bench_main(['--messages', '50', '--rounds', '1']) == 0
    out = capsys.readouterr().out
    assert [line.split()[0] for line in out.splitlines()[-3:]] == ['none', 'zstd', 'lz4']
