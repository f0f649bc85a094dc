"""McapOut writes the bytes the mcap library's Writer writes for the same calls."""

import io
import random

from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer as McapWriter
import pytest

from neony_ros.bag.mcap_out import McapOut

LIBRARY = {'none': CompressionType.NONE, 'zstd': CompressionType.ZSTD,
           'lz4': CompressionType.LZ4}


def _calls(seed: int) -> list:
    """Return a random sequence of writer calls: schemas, channels, messages, chunk ends, ..."""
    rng = random.Random(seed)
    calls = [('metadata', 'rosbag2', {'serialized_metadata': 'opened'}),
             ('schema', 'std_msgs/msg/String', 'ros2msg', b'string data\n'),
             ('channel', '/a', 'cdr', 1, {'offered_qos_profiles': '[]', 'topic_type_hash': 'x'})]
    channels, t = 1, 1_765_000_000_000_000_000
    for _ in range(300):
        roll = rng.random()
        if roll < 0.03:
            calls.append(('schema', f'pkg/msg/T{len(calls)}', 'ros2msg', b'int32 x\n'))
        elif roll < 0.06:
            channels += 1
            calls.append(('channel', f'/t{channels}', 'cdr', 1, {'k': str(channels)}))
        elif roll < 0.12:
            calls.append(('end',))
        elif roll < 0.13:
            calls.append(('metadata', 'other', {'n': str(len(calls))}))
        else:
            t += rng.choice([0, 0, 1000, 5_000_000, -3000])  # equal and earlier times too
            batch = [(bytes(rng.randrange(256) for _ in range(rng.randrange(0, 40))),
                      rng.choice([None, t - 17, 0])) for _ in range(rng.randrange(1, 5))]
            calls.append(('messages', rng.randrange(1, channels + 1), t, batch))
    return calls


def _library_bytes(calls, compression) -> bytes:
    stream = io.BytesIO()
    writer = McapWriter(stream, chunk_size=2**62, compression=LIBRARY[compression])
    writer.start(profile='ros2', library='test')
    for call in calls:
        kind, *args = call
        if kind == 'schema':
            writer.register_schema(name=args[0], encoding=args[1], data=args[2])
        elif kind == 'channel':
            writer.register_channel(topic=args[0], message_encoding=args[1], schema_id=args[2],
                                    metadata=args[3])
        elif kind == 'metadata':
            writer.add_metadata(args[0], args[1])
        elif kind == 'end':
            writer.flush()
        else:
            channel, t, batch = args
            for data, publish in batch:
                writer.add_message(channel_id=channel, log_time=t, data=data,
                                   publish_time=t if publish is None else publish)
    writer.finish()
    return stream.getvalue()


def _own_bytes(calls, compression) -> bytes:
    stream = io.BytesIO()
    writer = McapOut(stream, compression=compression)
    writer.start('ros2', 'test')
    for call in calls:
        kind, *args = call
        if kind == 'schema':
            writer.register_schema(*args)
        elif kind == 'channel':
            writer.register_channel(*args)
        elif kind == 'metadata':
            writer.add_metadata(*args)
        elif kind == 'end':
            writer.end_chunk()
        else:
            channel, t, batch = args
            done = 0
            while done < len(batch):  # in pieces, as a chunk budget cuts a batch
                done, _ = writer.add_messages(channel, t, batch, done, budget=30)
    writer.finish()
    return stream.getvalue()


@pytest.mark.parametrize('compression', ['none', 'zstd', 'lz4'])
@pytest.mark.parametrize('seed', [1, 2, 3])
def test_the_bytes_are_the_mcap_librarys(compression, seed):
    calls = _calls(seed)
    own = _own_bytes(calls, compression)
    assert own == _library_bytes(calls, compression)
    reader = make_reader(io.BytesIO(own))
    messages = list(reader.iter_messages())
    assert len(messages) == sum(len(c[3]) for c in calls if c[0] == 'messages')


def test_an_empty_file_and_a_chunk_without_messages_are_the_librarys():
    calls = [('schema', 'std_msgs/msg/String', 'ros2msg', b'string data\n'),
             ('channel', '/a', 'cdr', 1, {}), ('end',), ('metadata', 'rosbag2', {'a': 'b'})]
    assert _own_bytes(calls, 'zstd') == _library_bytes(calls, 'zstd')


def test_a_budget_cuts_a_batch_at_the_message_that_reaches_it():
    writer = McapOut(io.BytesIO(), compression='none')
    writer.start('ros2', 'test')
    batch = [(b'x' * 10, None)] * 5  # 41 bytes a message with the record's fixed part
    assert writer.add_messages(1, 5, batch, 0, budget=42) == (2, 82)
    assert writer.add_messages(1, 5, batch, 2, budget=41) == (3, 41)
    assert writer.add_messages(1, 5, batch, 3) == (5, 82)
    assert writer.chunk_messages == 5


def test_a_bag_written_in_batches_or_drains_is_the_bag_written_message_by_message(tmp_path):
    from neony_ros.bag import BagReader, BagWriter, QosRecord
    rng = random.Random(7)
    t0 = 1_765_000_000_000_000_000
    batches = [(rng.choice(['/a', '/b']), t0 + k // 3 * 1000,  # a drain: 3 batches, one time
                [(bytes(rng.randrange(256) for _ in range(rng.randrange(4, 300))),
                  rng.choice([None, t0])) for _ in range(rng.randrange(1, 9))])
               for k in range(200)]
    folders = []
    for how in ('single', 'batch', 'drain'):
        folder = tmp_path / how / 'bag'
        with BagWriter(folder, compression='zstd', chunk_size=2000,
                       max_chunk_age_s=3600) as writer:
            for topic in ('/a', '/b'):
                writer.add_topic(topic, 'std_msgs/msg/String', [QosRecord(depth=10)])
            for topic, t, batch in batches:
                if how == 'batch':
                    writer.write_many(topic, t, batch)
                elif how == 'drain':
                    continue
                else:
                    for data, publish in batch:
                        writer.write(topic, data, t, publish)
            if how == 'drain':
                for k in range(0, len(batches), 3):
                    writer.write_batches(batches[k][1], [(topic, batch)
                                                         for topic, _, batch in batches[k:k + 3]])
        folders.append(folder)
    single, batch, drain = folders
    for other in (batch, drain):
        assert (single / 'bag_0.mcap').read_bytes() == (other / 'bag_0.mcap').read_bytes()
        assert (single / 'metadata.yaml').read_text() == (other / 'metadata.yaml').read_text()
    expected = [(topic, data, t, t if publish is None else publish)
                for topic, t, items in batches for data, publish in items]
    assert list(BagReader(batch).records()) == expected
