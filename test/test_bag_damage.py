"""Damaged bags are bad input: a result or one sentence (exit 2), never a traceback or a hang.

Each test damages copies of one small lz4 bag (written with the package's BagWriter, no ROS
graph) at random, seeded, many times over: bytes overwritten inside its chunks or anywhere,
the file cut at a random byte, metadata.yaml cut or garbled. ``neony_bag info`` and ``export``
(and ``recover``, ``BagReader.deserialized``) run in this process on every copy.
"""

import csv
from pathlib import Path
import shutil
import struct
import time

from geometry_msgs.msg import Point
from mcap.reader import make_reader
import numpy as np
import pytest
from rclpy.serialization import serialize_message
from std_msgs.msg import Float64, String

from neony_ros.bag import BagError, BagReader, BagWriter, QosRecord
from neony_ros.bag_verbs import main

T0 = 1_765_000_000_000_000_000
TOPICS = ('/affect/frustration', '/neony/log', '/object/position')
#: The bound on one verb's run on a damaged copy of the small bag (s): a hang fails it.
TIME_BOUND_S = 5.0
#: How many damaged copies each kind of damage gets.
DAMAGES = 50


@pytest.fixture(scope='module')
def pristine(tmp_path_factory) -> Path:
    """Write a finished lz4 bag: three topics, 600 messages in about 20 chunks of 2 KiB."""
    folder = tmp_path_factory.mktemp('damage') / 'bag'
    with BagWriter(folder, compression='lz4', chunk_size=2048) as writer:
        writer.add_topic(TOPICS[0], 'std_msgs/msg/Float64', [QosRecord(depth=1000)])
        writer.add_topic(TOPICS[1], 'std_msgs/msg/String', [QosRecord(depth=10)])
        writer.add_topic(TOPICS[2], 'geometry_msgs/msg/Point', [QosRecord(depth=5)])
        for i in range(200):
            t = T0 + i * 1_000_000
            writer.write(TOPICS[0], serialize_message(Float64(data=0.25 * i)), t)
            writer.write(TOPICS[1], serialize_message(String(data=f'line {i} ' * (i % 7))),
                         t + 1)
            writer.write(TOPICS[2], serialize_message(Point(x=0.1 * i, y=-1.0, z=2.0)), t + 2)
    return folder


def chunk_region(mcap: Path) -> tuple[int, int]:
    """[first chunk's start, last chunk's end) of a finished file, from its chunk indexes."""
    with mcap.open('rb') as stream:
        indexes = make_reader(stream).get_summary().chunk_indexes
    return (min(i.chunk_start_offset for i in indexes),
            max(i.chunk_start_offset + i.chunk_length for i in indexes))


def damaged_copy(pristine: Path, where: Path, kind: str, rng: np.random.Generator) -> str:
    """Copy the bag to ``where`` and damage it; return what was done (for a failure's text)."""
    shutil.copytree(pristine, where)
    mcap, meta = where / 'bag_0.mcap', where / 'metadata.yaml'
    data = bytearray(mcap.read_bytes())
    if kind in ('chunk bytes', 'any bytes'):
        low, high = chunk_region(mcap) if kind == 'chunk bytes' else (8, len(data))
        n = int(rng.integers(1, 17))
        offsets = rng.integers(low, high, size=n)
        for offset in offsets:
            data[offset] = int(rng.integers(0, 256))
        mcap.write_bytes(bytes(data))
        return f'{kind}: {n} bytes overwritten at {sorted(offsets.tolist())}'
    if kind == 'truncated':
        cut = int(rng.integers(0, len(data)))
        mcap.write_bytes(bytes(data[:cut]))
        return f'truncated at byte {cut} of {len(data)}'
    text = bytearray(meta.read_bytes())
    how = int(rng.integers(0, 3))
    if how == 0:
        cut = int(rng.integers(0, len(text)))
        meta.write_bytes(bytes(text[:cut]))
        return f'metadata.yaml cut at byte {cut}'
    n = int(rng.integers(1, 9))
    offsets = rng.integers(0, len(text), size=n)
    alphabet = b':-[]{}\n x"\'#&*!|>%@`\t' if how == 1 else bytes(range(256))
    for offset in offsets:
        text[offset] = alphabet[int(rng.integers(0, len(alphabet)))]
    meta.write_bytes(bytes(text))
    return f'metadata.yaml: {n} bytes overwritten at {sorted(offsets.tolist())}'


def run_verb(capsys, *argv) -> tuple[int, str, str, float]:
    start = time.monotonic()
    code = main([str(a) for a in argv])
    elapsed = time.monotonic() - start
    out, err = capsys.readouterr()
    return code, out, err, elapsed


def check_answer(verb: str, code: int, out: str, err: str, elapsed: float, what: str) -> None:
    """Assert a result (exit 0) or one sentence on stderr (exit 2); no traceback; in time."""
    context = f'{verb} on a bag with {what}: exit {code}, stderr {err!r}'
    assert elapsed < TIME_BOUND_S, f'{context}: took {elapsed:.1f} s'
    assert 'Traceback' not in out + err, context
    assert code in (0, 2), context
    if code == 2:
        assert err.startswith(f'neony_bag {verb}: ') and err.endswith('.\n'), context
        assert err.count('\n') == 1, context
    else:  # export says a notice (one line) on stderr; info prints it with its facts
        assert err.count('\n') <= (1 if verb == 'export' else 0), context


@pytest.mark.timeout(120)
@pytest.mark.parametrize('kind, seed', [('chunk bytes', 1), ('any bytes', 2),
                                        ('truncated', 3), ('metadata', 4)])
def test_info_and_export_of_a_damaged_bag_answer_with_a_result_or_one_sentence(
        capsys, tmp_path, pristine, kind, seed):
    rng = np.random.default_rng(seed)
    answers = {0: 0, 2: 0}
    for k in range(DAMAGES):
        bag = tmp_path / f'copy{k}'
        what = damaged_copy(pristine, bag, kind, rng)
        code, out, err, elapsed = run_verb(capsys, 'info', bag)
        check_answer('info', code, out, err, elapsed, what)
        answers[code] += 1
        csv_path = tmp_path / f'copy{k}.csv'
        code, out, err, elapsed = run_verb(capsys, 'export', bag, '--topics', *TOPICS,
                                           '--csv', csv_path)
        check_answer('export', code, out, err, elapsed, what)
        answers[code] += 1
        if code == 0:  # every topic's rows were written: what could be read
            for topic in TOPICS:
                with open(f'{csv_path.with_suffix("")}_{topic.strip("/").replace("/", "_")}'
                          '.csv', newline='') as stream:
                    assert next(csv.reader(stream))[:2] == ['log_time_ns', 'log_time_s']
        shutil.rmtree(bag)
    print(f'{kind}: {DAMAGES} damaged copies, answers {answers}')
    if kind == 'chunk bytes':  # the reported case: export meets the damaged chunk
        assert answers[2] > 0


def test_a_damaged_chunk_is_one_sentence_naming_the_file_the_chunk_and_recover(
        capsys, tmp_path, pristine):
    bag = tmp_path / 'bag'
    shutil.copytree(pristine, bag)
    mcap = bag / 'bag_0.mcap'
    low, high = chunk_region(mcap)
    data = bytearray(mcap.read_bytes())
    with mcap.open('rb') as stream:
        second = sorted(i.chunk_start_offset for i in make_reader(stream).get_summary()
                        .chunk_indexes)[1]
    data[second + 80:second + 88] = b'\xff' * 8  # inside its lz4 frame
    mcap.write_bytes(bytes(data))
    code, out, err, _ = run_verb(capsys, 'export', bag, '--topics', TOPICS[0], '--csv',
                                 tmp_path / 'x.csv')
    assert code == 2 and out == ''
    assert err.startswith(f'neony_bag export: {mcap} is damaged: its chunk at byte {second} ')
    assert err.endswith(', so its messages cannot be read; neony_bag recover copies every '
                        'message that can still be read into a new bag.\n')
    assert 'does not decompress (lz4: ' in err or 'fails its CRC check' in err
    with pytest.raises(BagError, match=f'its chunk at byte {second} '):
        for _ in BagReader(bag).deserialized():
            pass
    # recover copies every other chunk and says which one it could not
    code, out, err, _ = run_verb(capsys, 'recover', bag, '-o', tmp_path / 'copy')
    assert code == 0 and err == ''
    assert f'1 damaged chunk could not be read, so its messages are not in the copy: ' \
           f'bag_0.mcap at byte {second}.' in out
    copy = BagReader(tmp_path / 'copy')
    assert out.endswith(f'{tmp_path / "copy"}: {copy.message_count} messages on 3 topics, a '
                        'finished bag.\n')
    copy = BagReader(tmp_path / 'copy')
    assert copy.complete and 0 < copy.message_count < BagReader(pristine).message_count
    assert sum(1 for _ in copy.deserialized()) == copy.message_count


@pytest.mark.timeout(120)
@pytest.mark.parametrize('kind, seed', [('chunk bytes', 11), ('any bytes', 12),
                                        ('truncated', 13), ('metadata', 14)])
def test_reading_or_recovering_a_damaged_bag_raises_only_bag_error(
        capsys, tmp_path, pristine, kind, seed):
    """What neony_report meets: BagReader(...).deserialized() raises BagError or nothing."""
    rng = np.random.default_rng(seed)
    for k in range(DAMAGES // 4):
        bag = tmp_path / f'copy{k}'
        what = damaged_copy(pristine, bag, kind, rng)
        start = time.monotonic()
        try:
            reader = BagReader(bag)
            count = sum(1 for _ in reader.deserialized())
            assert count <= reader.message_count or not reader.complete, what
        except BagError as exc:
            assert '\n' not in str(exc) and str(exc).endswith('.'), (what, str(exc))
        code, out, err, elapsed = run_verb(capsys, 'recover', bag, '-o', tmp_path / f'new{k}')
        check_answer('recover', code, out, err, time.monotonic() - start, what)
        if code == 0:
            assert BagReader(tmp_path / f'new{k}').complete, what
        shutil.rmtree(bag)


def test_a_garbled_metadata_yaml_is_read_around_with_a_notice(capsys, tmp_path, pristine):
    bag = tmp_path / 'bag'
    shutil.copytree(pristine, bag)
    (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information:\n  version: 9\n  %\n')
    reader = BagReader(bag)
    assert not reader.complete and reader.message_count == 600
    assert reader.notice == (
        f'This bag is damaged: {bag}/metadata.yaml is not rosbag2 metadata: it is not YAML at '
        "line 3, column 3 (found character '%' that cannot start any token), so the .mcap "
        f'files of {bag} were read without it (neony_bag recover copies every message that '
        'can still be read into a new bag).')
    (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information:\n  version: 9\n')
    assert "metadata.yaml is not rosbag2 metadata: it has no key 'topics_with_message_count'" \
        in BagReader(bag).notice
    (bag / 'bag_0.mcap').unlink()
    code, out, err, _ = run_verb(capsys, 'info', bag)
    assert code == 2 and err == (
        f"neony_bag info: {bag}/metadata.yaml is not rosbag2 metadata: it has no key "
        "'topics_with_message_count', and the folder holds no .mcap file to read without it.\n")


def test_a_summary_that_fails_its_crc_is_read_by_a_scan_with_a_notice(capsys, tmp_path,
                                                                       pristine):
    bag = tmp_path / 'bag'
    shutil.copytree(pristine, bag)
    mcap = bag / 'bag_0.mcap'
    data = bytearray(mcap.read_bytes())
    footer = len(data) - 8 - 29  # the footer: opcode, length, summary start, offsets, CRC
    (summary_start,) = struct.unpack_from('<Q', data, footer + 9)
    data[(summary_start + footer) // 2] ^= 0xff  # a byte in the summary section
    mcap.write_bytes(bytes(data))
    code, out, err, _ = run_verb(capsys, 'info', bag)
    assert code == 0 and err == ''
    notice = out.rstrip('\n').split('\n')[-1]
    assert notice.startswith('This bag is damaged: the summary of bag_0.mcap fails its CRC '
                             'check, so its ')
    assert 'Messages:          600' in out
