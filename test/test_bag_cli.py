"""``neony_bag``: info prints what ros2 bag info prints, export writes CSV, bad input exits 2."""

import csv
from pathlib import Path
import shutil
import signal
import subprocess
import sys

from bag_samples import interleaved, samples, T0, wire_bytes
import pytest
from rclpy.node import Node
from std_msgs.msg import String

from neony_ros.bag import BagError, BagReader, BagWriter, QosRecord
from neony_ros.bag_verbs import build_parser, main
from neony_ros.bag_verbs.export import flatten
from neony_ros.bag_verbs.play import play_ros_args
from neony_ros.bag_verbs.record import record_ros_args
from neony_ros.ros.inprocess import InProcessGraph
from neony_ros.ros.topics import PLAYER_RESUME

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope='module')
def sample_list():
    return samples()


@pytest.fixture(scope='module')
def stream(sample_list):
    return interleaved(sample_list, wire_bytes(sample_list), step_ns=250_000_000)


@pytest.fixture
def bag(tmp_path, sample_list, stream):
    folder = tmp_path / 'run'
    with BagWriter(folder) as writer:
        for s in sample_list:
            writer.add_topic(s.topic, s.type_name, s.qos)
        for topic, data, t in stream:
            writer.write(topic, data, t)
    return folder


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


# -- info ------------------------------------------------------------------------------------

def test_a_run_folder_or_a_set_folder_given_as_a_bag_is_told_where_the_bag_is(capsys, tmp_path):
    for seed in (0, 1):
        (tmp_path / 'set' / f'robot-elation-seed{seed}' / 'bag').mkdir(parents=True)
    run_folder = tmp_path / 'set' / 'robot-elation-seed0'
    code, out, err = run(capsys, 'info', str(run_folder))
    assert (code, out) == (2, '')
    assert err == (f'neony_bag info: {run_folder} is not a bag: it holds neither metadata.yaml '
                   f'nor .mcap files; it is a run folder: its bag is {run_folder / "bag"}.\n')
    code, out, err = run(capsys, 'info', str(tmp_path / 'set'))
    assert code == 2 and err == (
        f'neony_bag info: {tmp_path / "set"} is not a bag: it holds neither metadata.yaml nor '
        f'.mcap files; it is a folder of 2 run(s): give a run folder ({run_folder}; neony_report '
        f'takes several, e.g. {tmp_path / "set" / "robot-*"}) or its bag ({run_folder / "bag"}).'
        '\n')


def test_a_bad_neony_bag_command_line_is_one_line_without_the_usage_block(capsys):
    with pytest.raises(SystemExit) as info:
        main(['info'])
    err = capsys.readouterr().err
    assert info.value.code == 2 and err == ('neony_bag info: error: the following arguments are '
                                            'required: bag\n')

def test_info_prints_ros2_bag_infos_fields_in_its_layout(capsys, bag, sample_list, stream):
    code, out, err = run(capsys, 'info', str(bag))
    assert code == 0 and err == ''
    lines = out.split('\n')
    assert lines[0] == ''
    assert lines[1] == 'Files:             run_0.mcap'
    size = sum(p.stat().st_size for p in bag.iterdir())
    assert lines[2] == f'Bag size:          {size / 1024:.1f} KiB'
    assert lines[3] == 'Storage id:        mcap'
    assert lines[4] == 'ROS Distro:        jazzy'
    duration = stream[-1][2] - T0
    assert lines[5] == f'Duration:          {duration // 10**9}.{duration % 10**9:09d}s'
    assert lines[6].startswith('Start:             ') and lines[6].endswith(
        f'({T0 // 10**9}.{T0 % 10**9:09d})')
    assert lines[7].startswith('End:               ')
    assert lines[8] == f'Messages:          {len(stream)}'
    topic_lines = [lines[9][len('Topic information: '):]] + [x[19:] for x in lines[10:14]]
    assert lines[9].startswith('Topic information: Topic: ')
    assert all(x.startswith(' ' * 19 + 'Topic: ') for x in lines[10:14])
    expected = sorted(f'Topic: {s.topic} | Type: {s.type_name} | Count: {len(s.messages)} | '
                      'Serialization Format: cdr' for s in sample_list)
    assert sorted(topic_lines) == expected
    assert lines[14:] == ['Service:           0', 'Service information: ', '']


def test_info_lists_split_files_and_topic_names(capsys, tmp_path):
    with BagWriter(tmp_path / 's') as writer:
        writer.add_topic('/x', 'std_msgs/msg/Float64', [QosRecord()])
        writer.write('/x', bytes(12), T0)
        writer.split()
        writer.write('/x', bytes(12), T0 + 1)
    code, out, _ = run(capsys, 'info', str(tmp_path / 's'))
    assert code == 0
    assert out.split('\n')[1:3] == ['Files:             s_0.mcap', ' ' * 19 + 's_1.mcap']
    code, out, _ = run(capsys, 'info', '-t', str(tmp_path / 's'))
    assert (code, out) == (0, '/x\n')


def test_info_on_an_unfinished_bag_says_so_in_one_sentence(capsys, tmp_path, bag):
    data = (bag / 'run_0.mcap').read_bytes()
    shutil.copytree(bag, tmp_path / 'cut')
    (tmp_path / 'cut' / 'metadata.yaml').unlink()
    # cut inside the summary: the data section and its chunks are whole, the summary is not
    (tmp_path / 'cut' / 'run_0.mcap').write_bytes(data[:len(data) - 100])
    code, out, _ = run(capsys, 'info', str(tmp_path / 'cut'))
    assert code == 0
    last = out.rstrip('\n').split('\n')[-1]
    assert last.startswith('This bag was not finished by its writer: ')
    assert 'run_0.mcap has no summary' in last and 'has no metadata.yaml' in last
    assert 'Messages:          20' in out
    assert 'ROS Distro:        jazzy' in out  # from the file's rosbag2 record


@pytest.mark.parametrize('make, sentence', [
    (lambda d: d / 'nothing_here', 'does not exist: give a bag folder or an .mcap file.'),
    (lambda d: (d / 'notes.txt', (d / 'notes.txt').write_text('hi'))[0],
     'is not an MCAP file (it does not start with the MCAP magic).'),
    (lambda d: (d / 'empty', (d / 'empty').mkdir())[0],
     'is not a bag: it holds neither metadata.yaml nor .mcap files.'),
])
def test_info_on_what_is_not_a_bag_prints_one_sentence_and_exits_2(capsys, tmp_path, make,
                                                                  sentence):
    path = make(tmp_path)
    code, out, err = run(capsys, 'info', str(path))
    assert code == 2 and out == ''
    assert err == f'neony_bag info: {path} {sentence}\n'


def test_info_on_a_truncated_file_without_chunks_exits_2(capsys, tmp_path, bag):
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes((bag / 'run_0.mcap').read_bytes()[:60])
    code, _out, err = run(capsys, 'info', str(cut))
    assert code == 2
    assert err == (f'neony_bag info: {cut} holds no complete MCAP chunk: truncated, or not a '
                   'bag.\n')


def test_console_script_neony_bag_runs_info(bag):
    exe = Path(sys.executable).with_name('neony_bag')
    out = subprocess.run([str(exe), 'info', str(bag)], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0 and 'Messages:          20' in out.stdout


# -- export ----------------------------------------------------------------------------------

def test_export_writes_a_topics_fields_as_columns_with_log_time(capsys, tmp_path, bag, stream):
    out_csv = tmp_path / 'js.csv'
    code, out, _ = run(capsys, 'export', str(bag), '--topics', '/joint_states', '--csv',
                       str(out_csv))
    assert code == 0
    assert out == f'/joint_states: 4 rows x 11 columns -> {out_csv}\n'
    with out_csv.open() as f:
        rows = list(csv.reader(f))
    header = rows[0]
    assert header == ['log_time_ns', 'log_time_s', 'header.stamp.sec', 'header.stamp.nanosec',
                      'header.frame_id', 'name.0', 'name.1', 'position.0', 'position.1',
                      'velocity.0', 'velocity.1']  # effort is empty in every message
    times = [t for topic, _d, t in stream if topic == '/joint_states']
    assert [int(r[0]) for r in rows[1:]] == times
    assert rows[1][1] == f'{times[0] // 10**9}.{times[0] % 10**9:09d}'
    last = dict(zip(header, rows[-1]))
    assert (last['name.0'], last['name.1']) == ('hip', 'knee')
    assert (float(last['position.1']), float(last['velocity.0'])) == (0.1, 1.0)
    first = dict(zip(header, rows[1]))
    assert first['name.0'] == '' and first['position.0'] == ''  # the empty JointState


def test_export_of_several_topics_writes_one_csv_each_named_after_the_topic(capsys, tmp_path,
                                                                           bag):
    code, out, _ = run(capsys, 'export', str(bag), '--topics', '/affect/frustration', '/q',
                       '--csv', str(tmp_path / 'run.csv'))
    assert code == 0
    frustration = tmp_path / 'run_affect_frustration.csv'
    q = tmp_path / 'run_q.csv'
    assert out.splitlines() == [f'/affect/frustration: 5 rows x 3 columns -> {frustration}',
                                f'/q: 3 rows x 5 columns -> {q}']
    with frustration.open() as f:
        rows = list(csv.DictReader(f))
    assert [float(r['data']) for r in rows] == [0.0, 0.632, 0.865, -1.5, 1e-300]
    with q.open() as f:
        header = next(csv.reader(f))
    assert header == ['log_time_ns', 'log_time_s', 'q=0', 'q=1', 'q=2']  # its one axis, 'q'


def test_export_names_a_labelled_array_s_columns_from_its_labels():
    from std_msgs.msg import Float64MultiArray, Int32MultiArray, MultiArrayDimension

    from neony_ros.bag_verbs.export import flatten
    from neony_ros.ros.messages import labelled_array
    outcome = Int32MultiArray(data=[7, -1, 0, 2])
    outcome.layout.dim.append(MultiArrayDimension(label='trial,outcome,run,state', size=4,
                                                  stride=4))
    assert flatten(outcome) == {'trial': 7, 'outcome': -1, 'run': 0, 'state': 2}
    q = labelled_array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]],
                       ['distance_state', 'option:reach,walk,none'])
    columns = flatten(q)
    assert list(columns)[:4] == ['distance_state=0,option=reach', 'distance_state=0,option=walk',
                                 'distance_state=0,option=none', 'distance_state=1,option=reach']
    assert columns['distance_state=1,option=none'] == '6.0'
    # labels that do not name every entry: flattened field by field, as any message
    odd = Float64MultiArray(data=[1.0, 2.0])
    odd.layout.dim.append(MultiArrayDimension(label='a,b,c', size=3, stride=3))
    assert flatten(odd)['data.1'] == '2.0' and flatten(odd)['layout.dim.0.label'] == 'a,b,c'


def test_export_of_an_unknown_topic_exits_2_and_writes_nothing(capsys, tmp_path, bag):
    code, out, err = run(capsys, 'export', str(bag), '--topics', '/q', '/nope', '--csv',
                         str(tmp_path / 'x.csv'))
    assert code == 2 and out == ''
    assert err.startswith('neony_bag export: Topic /nope is not in the bag; it has ')
    assert err.count('\n') == 1
    assert not list(tmp_path.glob('*.csv'))


def test_export_to_a_csv_path_that_cannot_be_written_exits_2_and_writes_nothing(
        capsys, tmp_path, bag):
    (tmp_path / 'a_file').write_text('')
    (tmp_path / 'a_folder').mkdir()
    for csv_path, sentence in (
            (tmp_path / 'a_folder', f'--csv {tmp_path / "a_folder"} is a folder; give the name '
                                    'of a .csv file.'),
            (tmp_path / 'a_file' / 'x.csv', f'--csv {tmp_path / "a_file" / "x.csv"} cannot be '
                                            f'written: {tmp_path / "a_file"} is a file, not a '
                                            'folder.')):
        code, out, err = run(capsys, 'export', str(bag), '--topics', '/q', '--csv',
                             str(csv_path))
        assert (code, out, err) == (2, '', f'neony_bag export: {sentence}\n')
    assert not list(tmp_path.rglob('*.csv'))


def test_flatten_names_nested_fields_and_array_elements():
    from nav_msgs.msg import Odometry
    flat = flatten(Odometry())
    assert list(flat)[:4] == ['header.stamp.sec', 'header.stamp.nanosec', 'header.frame_id',
                              'child_frame_id']
    assert 'pose.pose.orientation.w' in flat and 'pose.covariance.35' in flat
    assert flat['pose.covariance.0'] == '0.0'  # numpy scalars as plain numbers


# -- recover ----------------------------------------------------------------------------------

def test_recover_turns_a_killed_recorders_bag_into_a_finished_one(capsys, tmp_path, bag):
    data = (bag / 'run_0.mcap').read_bytes()
    (tmp_path / 'killed').mkdir()
    (tmp_path / 'killed' / 'run_0.mcap').write_bytes(data[:len(data) - 100])  # no summary
    code, out, _ = run(capsys, 'recover', str(tmp_path / 'killed'), '-o',
                       str(tmp_path / 'fixed'))
    assert code == 0
    lines = out.splitlines()
    assert lines[0].startswith('This bag was not finished by its writer: ')
    assert lines[1] == f'{tmp_path / "fixed"}: 20 messages on 5 topics, a finished bag.'
    code, out, _ = run(capsys, 'info', str(tmp_path / 'fixed'))
    assert code == 0 and 'Messages:          20' in out and 'not finished' not in out
    code, _out, err = run(capsys, 'recover', str(bag), '-o', str(bag))
    assert code == 2 and err == (f'neony_bag recover: {bag} is the bag being copied: choose '
                                 'a new folder for the copy.\n')


def test_recover_into_a_non_empty_folder_exits_2_and_leaves_it_alone(capsys, tmp_path, bag):
    (tmp_path / 'full').mkdir()
    (tmp_path / 'full' / 'keep.txt').write_text('mine')
    code, out, err = run(capsys, 'recover', str(bag), '-o', str(tmp_path / 'full'))
    assert code == 2 and err == (f'neony_bag recover: {tmp_path / "full"} already exists and '
                                 'is not an empty folder: choose a new bag folder.\n')
    assert [p.name for p in (tmp_path / 'full').iterdir()] == ['keep.txt']


# -- record and play --------------------------------------------------------------------------

def parse(*argv):
    return build_parser().parse_args(list(argv))


def test_record_options_become_recorder_node_parameters():
    args = parse('record', '-o', 'runs/x', '/a', '/b', '--exclude', '/rosout.*',
                 '--exclude', "it's", '--compression-format', 'zstd', '--chunk-size', '4096')
    assert record_ros_args(args) == [
        '--ros-args', '-p', 'output:=runs/x', '-p', "topics:=['/a', '/b']",
        '-p', "exclude:=['/rosout.*', 'it''s']", '-p', 'compression:=zstd',
        '-p', 'chunk_size:=4096']
    assert record_ros_args(parse('record')) == ['--ros-args']  # the node's defaults
    assert record_ros_args(parse('record', '--use-sim-time', '--ros-args', '-r', '__ns:=/x')) \
        == ['--ros-args', '-p', 'use_sim_time:=true', '-r', '__ns:=/x']


def test_play_options_become_player_node_parameters():
    args = parse('play', 'runs/x/bag', '--rate', '10', '--loop', '--topics', '/a',
                 '--start-offset', '2.5', '--clock', '--paused')
    assert play_ros_args(args) == [
        '--ros-args', '-p', 'bag:=runs/x/bag', '-p', 'rate:=10.0', '-p', 'loop:=true',
        '-p', "topics:=['/a']", '-p', 'start_offset_s:=2.5', '-p', 'clock:=true',
        '-p', 'paused:=true']
    assert play_ros_args(parse('play', 'b')) == ['--ros-args', '-p', 'bag:=b', '-p',
                                                 'rate:=1.0']


@pytest.mark.parametrize('argv', [
    ['record', '--chunk-size', '0'], ['record', '--compression-format', 'gzip'],
    ['play', 'b', '--rate', '0'], ['play', 'b', '--start-offset', '-1'],
])
def test_bad_record_and_play_options_exit_2(capsys, argv):
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 2
    assert capsys.readouterr().err.strip().splitlines()[-1].startswith('neony_bag ')


def test_play_refuses_a_non_bag_and_an_unknown_topic_before_starting_ros(capsys, tmp_path,
                                                                         bag):
    code, _out, err = run(capsys, 'play', str(tmp_path / 'missing'))
    assert code == 2 and 'does not exist' in err
    code, _out, err = run(capsys, 'play', str(bag), '--topics', '/nope')
    assert code == 2
    assert err.startswith('neony_bag play: Topic /nope is not in the bag; it has ')



def _count_in_bag(folder: Path, topic: str) -> int:
    """Messages of ``topic`` already in the complete chunks of a bag being recorded."""
    try:
        info = BagReader(folder).topics.get(topic)
    except BagError:  # nothing complete yet
        return 0
    return info.message_count if info else 0


def test_record_then_play_through_the_console_script(tmp_path):
    """neony_bag record captures a publisher's messages; neony_bag play publishes them again."""
    exe = str(Path(sys.executable).with_name('neony_bag'))
    out = tmp_path / 'rec'
    graph = InProcessGraph(probe_name='bag_cli_probe')
    try:
        node = graph.add(Node('bag_cli_talker', context=graph.context))
        pub = node.create_publisher(String, '/chatter', 10)
        recorder = subprocess.Popen([exe, 'record', '-o', str(out), '/chatter',
                                     '--compression-format', 'zstd'],
                                    stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            assert graph.spin_until(lambda: pub.get_subscription_count() > 0, 20.0)
            for i in range(10):
                pub.publish(String(data=f'hello {i}'))
            # the recorder writes a chunk within 1 s (max_chunk_age_s): wait for it in the file
            assert graph.spin_until(lambda: _count_in_bag(out, '/chatter') == 10, 20.0)
        finally:
            recorder.send_signal(signal.SIGINT)
            log, _ = recorder.communicate(timeout=20)
        assert recorder.returncode == 0, log
        reader = BagReader(out)
        assert reader.complete and reader.topics['/chatter'].message_count == 10
        assert [m.data for _t, m, _l in reader.deserialized()] == [f'hello {i}'
                                                                 for i in range(10)]

        got = []
        sub = graph.probe.create_subscription(String, '/chatter',
                                              lambda m: got.append(m.data), 10)
        player = subprocess.Popen([exe, 'play', str(out), '--rate', '4', '--paused'],
                                  stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            # paused until this subscription is matched: a volatile topic's early messages
            # would otherwise go to nobody on a slow machine
            assert graph.spin_until(lambda: sub.get_publisher_count() > 0, 30.0)
            assert graph.trigger(PLAYER_RESUME.name, timeout_s=30.0).success
            graph.spin_until(lambda: player.poll() is not None and len(got) == 10, 30.0)
        finally:
            if player.poll() is None:
                player.send_signal(signal.SIGINT)
            log, _ = player.communicate(timeout=20)
        assert player.returncode == 0, log
        assert got == [f'hello {i}' for i in range(10)]
    finally:
        graph.close()
