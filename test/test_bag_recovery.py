"""Bags their writer did not finish: copied while open, killed, split mid-way; recovered."""

from pathlib import Path
import random
import shutil
import signal
import subprocess
import sys

from bag_samples import T0
import pytest
from rosbags.rosbag2 import Reader as RosbagsReader

from neony_ros.bag import BagError, BagReader, BagWriter, QosRecord

REPO = Path(__file__).resolve().parent.parent


def open_bag(folder, sample_list, stream):
    """Write every sample into a bag at ``folder`` and end its open chunk; return the writer."""
    writer = BagWriter(folder, chunk_size=1500, compression='zstd')
    for s in sample_list:
        writer.add_topic(s.topic, s.type_name, s.qos)
    for topic, data, t in stream:
        writer.write(topic, data, t)
    assert writer.flush_due(now_s=1e12)  # ends the open chunk: everything is in the file now
    return writer


def test_bag_copied_before_close_is_read_from_its_complete_chunks_with_a_notice(
        tmp_path, sample_list, stream):
    folder = tmp_path / 'live'
    writer = open_bag(folder, sample_list, stream)
    writer.write(*stream[0][:2], stream[-1][2] + 1)  # left in the open chunk: lost below
    shutil.copytree(folder, tmp_path / 'copy')
    writer.close()
    reader = BagReader(tmp_path / 'copy')
    assert not reader.complete
    assert reader.notice.startswith('This bag was not finished by its writer: ')
    assert 'has no metadata.yaml' in reader.notice and 'were read by a scan' in reader.notice
    assert reader.notice.count('.') == 1 + reader.notice.count('.mcap') + \
        reader.notice.count('.yaml')  # one sentence
    assert list(reader.messages()) == stream
    assert {n: t.message_count for n, t in reader.topics.items()} == \
        {s.topic: len(s.messages) for s in sample_list}
    assert reader.topics['/neony/log'].offered_qos == sample_list[3].qos


def test_recover_copies_an_unfinished_bag_into_one_rosbags_opens(tmp_path, sample_list,
                                                                  stream):
    from neony_ros.bag.recover import recover
    folder = tmp_path / 'live'
    writer = BagWriter(folder, chunk_size=1500)
    for s in sample_list:
        writer.add_topic(s.topic, s.type_name, s.qos)
    for k, (topic, data, t) in enumerate(stream):
        writer.write(topic, data, t, publish_time_ns=t - 1000 * k)
    writer.flush_due(now_s=float('inf'))
    shutil.copytree(folder, tmp_path / 'killed')
    writer.close()
    with pytest.raises(FileNotFoundError, match='Expected metadata file'):
        RosbagsReader(tmp_path / 'killed')  # rosbags refuses it as it is
    source = recover(tmp_path / 'killed', tmp_path / 'whole', compression='zstd')
    assert not source.complete
    whole = BagReader(tmp_path / 'whole')
    assert whole.complete and whole.notice is None
    assert list(whole.records()) == [(topic, data, t, t - 1000 * k)
                                     for k, (topic, data, t) in enumerate(stream)]
    assert {n: (t.offered_qos, t.type_hash, t.definition) for n, t in whole.topics.items()} == \
        {n: (t.offered_qos, t.type_hash, t.definition) for n, t in source.topics.items()}
    with RosbagsReader(tmp_path / 'whole') as theirs:
        assert [(c.topic, bytes(raw), t) for c, t, raw in theirs.messages()] == stream
    with pytest.raises(BagError, match='is the bag being copied'):
        recover(tmp_path / 'whole', tmp_path / 'whole')


def test_flush_due_ends_only_chunks_older_than_the_age_bound(tmp_path):
    writer = BagWriter(tmp_path / 'age', max_chunk_age_s=5.0)
    writer.add_topic('/x', 'std_msgs/msg/Float64', [QosRecord()])
    assert not writer.flush_due()  # nothing open
    writer.write('/x', bytes(12), 1)
    assert not writer.flush_due()
    assert writer.flush_due(now_s=float('inf'))
    assert not writer.flush_due(now_s=float('inf'))
    writer.close()


KILLED_WRITER = """
import sys, time
from neony_ros.bag import BagWriter, QosRecord
w = BagWriter(sys.argv[1], max_chunk_age_s=0.05, compression='lz4')
w.add_topic('/x', 'std_msgs/msg/Float64', [QosRecord()])
i = 0
while True:
    w.write('/x', i.to_bytes(4, 'little') + bytes(8), 1000 + i)
    i += 1
    if i == 500:
        time.sleep(0.06)
        w.flush_due()
        print('flushed', i, flush=True)
"""


def test_writer_killed_with_sigkill_leaves_complete_chunks_readable(tmp_path):
    folder = tmp_path / 'killed'
    proc = subprocess.Popen([sys.executable, '-c', KILLED_WRITER, str(folder)],
                            stdout=subprocess.PIPE, text=True, cwd=REPO)
    try:
        line = proc.stdout.readline()
        assert line.split() == ['flushed', '500']
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    assert proc.returncode == -signal.SIGKILL
    reader = BagReader(folder)
    assert not reader.complete and 'no summary' in reader.notice
    count = reader.topics['/x'].message_count
    assert count >= 500
    values = [int.from_bytes(data[:4], 'little') for _t, data, _l in reader.messages()]
    assert values == list(range(count))  # no gap, nothing invented


def test_file_with_no_complete_chunk_is_a_bag_error(tmp_path, bag):
    data = (bag / 'run_bag_0.mcap').read_bytes()
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(data[:40])  # magic and part of the header: no chunk
    with pytest.raises(BagError, match='holds no complete MCAP chunk'):
        BagReader(cut)
    garbage = tmp_path / 'garbage.mcap'
    garbage.write_bytes(data[:8] + random.Random(7).randbytes(4000))
    with pytest.raises(BagError, match='holds no complete MCAP chunk'):
        BagReader(garbage)


def test_writer_killed_as_it_split_leaves_the_earlier_files_readable(tmp_path):
    folder = tmp_path / 'split_killed'
    writer = BagWriter(folder)
    writer.add_topic('/x', 'std_msgs/msg/Float64', [QosRecord()])
    writer.write('/x', bytes(12), T0)
    writer.split()
    writer.close()
    (folder / 'metadata.yaml').unlink()
    (folder / 'split_killed_1.mcap').write_bytes(b'\x89MC')  # killed while creating it
    reader = BagReader(folder)
    assert list(reader.messages()) == [('/x', bytes(12), T0)]
    assert 'split_killed_1.mcap has no summary, so its 0 complete chunks were' in reader.notice




def test_the_launcher_keeps_a_run_whose_bag_was_finished_and_fails_one_whose_bag_was_not(
        tmp_path, sample_list, stream):
    """A recorder that exits 1 in its DDS teardown after closing its bag keeps the run.

    ``launch.run._bag_is_final`` is what the launcher asks when the recorder's exit code is
    not a clean one: a closed bag is final, a copy taken while it was open is not.
    """
    from neony_ros.launch.run import _bag_is_final
    folder = tmp_path / 'bag'
    writer = open_bag(folder, sample_list, stream)
    shutil.copytree(folder, tmp_path / 'open')
    writer.close()
    assert _bag_is_final(folder)
    assert not _bag_is_final(tmp_path / 'open')
    assert not _bag_is_final(tmp_path / 'missing')
