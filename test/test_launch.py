"""neony_launch: whole-graph experiment runs, their bags and summaries, and how they end."""

import json
import os
from pathlib import Path
import shutil
import signal
import time

import pytest
import rclpy
from rclpy.signals import SignalHandlerOptions

from harness import executable, start_process, stop_process
from neony_ros.analysis.runs import RunData
from neony_ros.bag import BagReader
from neony_ros.bench.soak import compare_counts
from neony_ros.config.registry import GRAPH_EXECUTABLES, GRAPH_NAMES
from neony_ros.launch import installed_executables
from neony_ros.ros.counting import parse_published

# The shortest run that still has a young and a mature epoch: 2 epochs x 2 trials, onset after 1.
SHORT = ('--protocol', 'robot', '--epochs', '2', '--trials-per-epoch', '2', '--onset-epoch', '1')


def run_launcher(*args, timeout_s=240.0):
    proc = start_process([executable('neony_launch'), *args])
    try:
        out, _ = proc.communicate(timeout=timeout_s)
    finally:
        stop(proc)
    return proc.returncode, out


def stop(proc):
    """Leave no launcher behind, whatever the test did (its nodes follow it)."""
    stop_process(proc, timeout_s=10.0)


def bag_run(folder: Path) -> RunData:
    """Return the run's trials as its bag holds them."""
    data = RunData()
    with BagReader(folder / 'bag') as reader:
        assert reader.complete, reader.notice
        for topic, msg, t_ns in reader.deserialized():
            data.add(topic, msg, t_ns)
    return data


def children(pid: int) -> dict:
    """{pid: command name} of the direct children of ``pid`` (from /proc)."""
    out = {}
    for entry in os.listdir('/proc'):
        if entry.isdigit():
            try:
                stat = Path(f'/proc/{entry}/stat').read_text()
            except OSError:
                continue
            name, rest = stat[stat.index('(') + 1:stat.rindex(')')], stat[stat.rindex(')') + 2:]
            if int(rest.split()[1]) == pid:
                out[int(entry)] = name
    return out


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    state = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()[0]
    return state != 'Z'


@pytest.fixture(scope='module')
def runs(tmp_path_factory):
    """One run in the caller's domain, and seeds 0 and 1 with --jobs 2 in domains of their own.

    The pair's report is made by test_neony_report_reads_real_run_bags_into_figures_and_tables
    (with the single run's): the launcher's own report is the single run's.
    """
    out = tmp_path_factory.mktemp('launch')
    single = run_launcher(*SHORT, '--condition', 'no_elation', '--out', str(out / 'single'))
    pair = run_launcher(*SHORT, '--condition', 'no_elation', '--seeds', '2', '--jobs', '2',
                        '--no-report', '--out', str(out / 'pair'))  # its runs are reported below
    return out, single, pair


def test_a_short_run_exits_0_with_a_finalised_bag_a_summary_and_a_report(runs):
    out, (code, text), _ = runs
    assert code == 0, text
    folder = out / 'single' / 'robot-no_elation-seed0'
    assert f'ROS_DOMAIN_ID={os.environ["ROS_DOMAIN_ID"]}' in text
    assert str(folder / 'bag') in text
    summary = json.loads((folder / 'summary.json').read_text())
    assert summary['finished'] and summary['done'] and summary['bag_complete']
    assert summary['trials'] == 4 and len(summary['per_epoch']) == 2
    assert summary['real_time_factor'] > 0 and summary['wall_time_s'] > 0
    assert (folder / 'params.yaml').exists()
    data = bag_run(folder)
    assert data.done and data.n_trials == 4 and data.protocol == 'robot'
    assert [e['choices'] for e in summary['per_epoch']] == [
        {o: int(v * 2) for o, v in zip(('reach', 'walk', 'none'), row)}
        for row in data.choice_shares(2)]
    assert (out / 'single' / 'report' / 'choices_no_elation.png').exists()
    assert 'Traceback' not in text


def test_the_bag_holds_every_message_each_node_published_on_a_lossless_topic(runs):
    """What each node says it published (its line once stopped) is what the bag holds."""
    out, (code, text), _ = runs
    assert code == 0, text
    folder = out / 'single' / 'robot-no_elation-seed0'
    published = {node: parse_published((folder / 'logs' / f'{node}.log').read_text())
                 for node in GRAPH_NAMES}
    assert all(counts is not None for counts in published.values()), published
    with BagReader(folder / 'bag') as bag:
        in_bag = {topic: info.message_count for topic, info in bag.topics.items()}
    rows = compare_counts(published, in_bag)
    checked = {topic for topic, _kind, _n, _m, lossless, _ok in rows if lossless}
    assert {'/object/place', '/experiment/trial', '/decision/inputs', '/affect/state',
            '/decision/outcome', '/neony/motion_result/reaching'} <= checked
    assert [r for r in rows if not r[5]] == []


def test_two_runs_at_once_use_two_domains_and_hear_none_of_each_others_messages(runs):
    out, _, (code, text) = runs
    assert code == 0, text
    domains = {json.loads((out / 'pair' / f'robot-no_elation-seed{k}' / 'summary.json')
                          .read_text())['domain_id'] for k in (0, 1)}
    assert len(domains) == 2 and int(os.environ['ROS_DOMAIN_ID']) not in domains
    for k in (0, 1):
        data = bag_run(out / 'pair' / f'robot-no_elation-seed{k}')
        # Each message of the other run would show up as a repeated or extra trial.
        assert data.trial_tags == [[1, 1], [1, 2], [2, 1], [2, 2]]
        assert sorted(data.outcomes) == [1, 2, 3, 4] and data.n_trials == 4
        assert set(data.affect) - {0} == {1, 2, 3, 4}  # 0: the state before any trial


def test_the_same_seed_gives_the_same_choices_in_another_run_and_domain(runs):
    out, _, _ = runs
    first = bag_run(out / 'single' / 'robot-no_elation-seed0')
    again = bag_run(out / 'pair' / 'robot-no_elation-seed0')
    assert first.choices == again.choices
    assert first.outcomes == again.outcomes


def _start_long_run(tmp_path, *more):
    proc = start_process([executable('neony_launch'), '--protocol', 'robot', '--condition',
                          'elation', '--epochs', '50', '--out', str(tmp_path), *more])
    lines = []
    logs = tmp_path / 'robot-elation-seed0' / 'logs'
    try:
        for line in proc.stdout:  # until the experiment is under way (its start line) ...
            lines.append(line)
            if 'epoch 1/50' in line:
                break
        # ... and its first epoch is over: the experimenter's log line (a log has no line
        # per epoch from the launcher; a file in another process tree: nothing to await)
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None and not any(
                'epoch 1/50' in p.read_text(errors='replace') for p in logs.glob('*.log')
                if p.name in ('experimenter.log', 'container.log')):
            time.sleep(0.2)
        assert proc.poll() is None, ''.join(lines)
    except BaseException:  # a failed or timed-out start leaves no launcher behind
        stop(proc)
        raise
    return proc, lines


def kill_child(proc, prefix: str) -> tuple:
    """SIGKILL the launcher's child whose name starts with ``prefix``; (its pid, the output).

    The launcher must then end on its own with a non-zero code.
    """
    pid = next(pid for pid, name in children(proc.pid).items() if name.startswith(prefix))
    os.kill(pid, signal.SIGKILL)
    out, _ = proc.communicate(timeout=30)
    assert proc.returncode not in (0, None), out
    return pid, out


def test_a_node_killed_mid_run_stops_everything_names_it_and_leaves_a_readable_bag(tmp_path):
    proc, lines = _start_long_run(tmp_path)
    try:
        nodes = children(proc.pid)
        walking = next(pid for pid, name in nodes.items() if name.startswith('walking_node'))
        os.kill(walking, signal.SIGKILL)
        t0 = time.monotonic()
        while [pid for pid in nodes if alive(pid)] and time.monotonic() - t0 < 30:
            time.sleep(0.05)  # polling other processes' state: nothing to await
        assert time.monotonic() - t0 < 5.0  # every node gone (the report of the run follows)
        out, _ = proc.communicate(timeout=30)
        assert proc.returncode not in (0, None)
        assert 'walking_node (node walking) was killed by SIGKILL' in out
        assert not [pid for pid in nodes if alive(pid)]
        with BagReader(tmp_path / 'robot-elation-seed0' / 'bag') as reader:
            assert reader.complete, reader.notice  # the recorder was stopped, not killed
            assert reader.topics['/experiment/trial'].message_count >= 1
    finally:
        stop(proc)


@pytest.mark.parametrize('form', [(), ('--compose',)], ids=['processes', 'composed'])
def test_ctrl_c_stops_every_node_within_5_s_with_one_line_and_code_130(tmp_path, form):
    proc, lines = _start_long_run(tmp_path, *form)
    try:
        nodes = children(proc.pid)
        if form:  # one process hosts the nodes
            assert [n for n in nodes.values() if n.startswith('neony_contain')], nodes
        proc.send_signal(signal.SIGINT)
        t0 = time.monotonic()
        out, _ = proc.communicate(timeout=30)
        assert time.monotonic() - t0 < 5.0
        assert proc.returncode == 130, out
        assert 'Traceback' not in out
        said = [line for line in out.splitlines() if 'interrupted' in line]
        assert len(said) == 1 and said[0].startswith('neony_launch: interrupted'), out
        assert not [pid for pid in nodes if alive(pid)]
        with BagReader(tmp_path / 'robot-elation-seed0' / 'bag') as reader:
            assert reader.complete, reader.notice
    finally:
        stop(proc)


def test_ctrl_c_with_two_runs_at_once_stops_both_graphs_and_finalises_both_bags(tmp_path):
    proc, lines = _start_long_run(tmp_path, '--seeds', '2', '--jobs', '2')
    try:
        workers = [pid for pid in children(proc.pid)  # not multiprocessing's resource tracker
                   if b'spawn_main' in Path(f'/proc/{pid}/cmdline').read_bytes()]
        nodes = [pid for worker in workers for pid in children(worker)]
        assert len(workers) == 2 and all(children(w) for w in workers)  # two graphs under way
        proc.send_signal(signal.SIGINT)
        t0 = time.monotonic()
        out, _ = proc.communicate(timeout=30)
        assert time.monotonic() - t0 < 5.0
        assert proc.returncode == 130, out
        assert 'Traceback' not in out
        assert not [pid for pid in [*workers, *nodes] if alive(pid)]
        for k in (0, 1):
            with BagReader(tmp_path / f'robot-elation-seed{k}' / 'bag') as reader:
                assert reader.complete, reader.notice
    finally:
        stop(proc)


def test_a_graph_already_on_the_domain_is_refused_with_one_sentence(tmp_path):
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    squatter = rclpy.create_node('decision', context=context)
    try:
        code, out = run_launcher(*SHORT, '--out', str(tmp_path), timeout_s=60)
    finally:
        squatter.destroy_node()
        rclpy.try_shutdown(context=context)
    assert code == 2, out
    assert 'already has a running graph (node(s) decision visible): refusing to join it' in out
    assert not (tmp_path / 'robot-no_elation-seed0' / 'bag').exists()


def test_trials_mode_starts_the_graph_without_the_experimenter_and_records(tmp_path):
    code, out = run_launcher('--trials', '3', '--timeout', '30', '--out', str(tmp_path))
    assert code == 0, out
    installed = installed_executables()
    started = out.split('started ', 1)[1].split(' (')[0].split(', ')
    for exe in GRAPH_EXECUTABLES:
        if exe in installed and exe != 'experimenter_node':
            assert exe in started, out
    assert 'experimenter_node' not in started
    assert len([line for line in out.splitlines() if line.startswith('trial ')]) == 3
    with BagReader(tmp_path / 'trials-seed0' / 'bag') as reader:
        assert reader.complete
        assert reader.topics['/decision/choice'].message_count == 3
    assert 'Traceback' not in out
    # the nodes' own lines are in the run's logs, not on the user's terminal
    assert 'published per topic' not in out
    logs = tmp_path / 'trials-seed0' / 'logs'
    assert f'neony_launch: node logs in {logs}' in out
    assert parse_published((logs / 'decision.log').read_text())['/decision/choice'] == 3


def test_a_quick_look_without_out_logs_to_a_temporary_folder_it_removes_when_it_succeeds():
    code, out = run_launcher('--trials', '2', '--timeout', '30')
    assert code == 0, out
    assert 'published per topic' not in out and '[INFO]' not in out
    line = out.split('neony_launch: node logs in ', 1)[1].splitlines()[0]
    assert line.endswith(' (removed at the end unless the quick look fails)')
    assert not Path(line.split(' (', 1)[0]).exists(), 'the temporary log folder was left behind'


def test_a_failed_quick_look_without_out_keeps_its_logs_and_says_where(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('affect:\n  ros__parameters:\n    leak_rate: -5.0\n')
    code, out = run_launcher('--trials', '2', '--timeout', '30', '--params-file', str(bad))
    assert code == 1, out
    kept = Path(out.split("neony_launch: the nodes' logs are kept in ", 1)[1].splitlines()[0])
    try:
        assert "parameter 'leak_rate' is -5.0" in (kept / 'affect.log').read_text()
    finally:
        shutil.rmtree(kept, ignore_errors=True)


def test_ctrl_c_during_trials_is_one_line_and_code_130():
    proc = start_process([executable('neony_launch'), '--trials', '500', '--timeout', '30'])
    try:
        for line in proc.stdout:
            if line.startswith('trial   2'):
                break
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=30)
    finally:
        stop(proc)
    assert proc.returncode == 130, out
    assert 'Traceback' not in out and 'ExternalShutdownException' not in out
    assert out.count('interrupted') == 1


def test_launcher_refuses_an_unknown_node_with_one_sentence():
    code, out = run_launcher('--nodes', 'affect_node,brain_node')
    assert code == 2
    assert 'unknown node executable(s) brain_node' in out


def test_launcher_refuses_an_unknown_condition_with_one_sentence(tmp_path):
    code, out = run_launcher('--protocol', 'robot', '--condition', 'joy', '--out', str(tmp_path))
    assert code == 2
    assert ("--condition 'joy' is not a condition; allowed: no_elation, elation, dynamic, "
            'any_spell.') in out


def test_a_node_that_fails_to_start_fails_the_launch(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('affect:\n  ros__parameters:\n    leak_rate: -5.0\n')
    code, out = run_launcher('--nodes', 'affect_node', '--params-file', str(bad))
    assert code != 0
    assert "parameter 'leak_rate' is -5.0" in out
    assert 'affect_node (node affect) exited with code 2' in out


def test_no_node_outlives_a_killed_launcher(tmp_path):
    proc = start_process([executable('neony_launch'), '--nodes', 'affect_node'])
    deadline = time.monotonic() + 30
    while not children(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.05)  # polling /proc: a child's birth has no event to await
    nodes = children(proc.pid)
    assert nodes
    proc.kill()
    proc.wait()
    deadline = time.monotonic() + 5
    while any(alive(p) for p in nodes) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not [p for p in nodes if alive(p)]


def test_neony_report_reads_real_run_bags_into_figures_and_tables(runs, tmp_path):
    out, _, _ = runs
    folders = [out / 'single' / 'robot-no_elation-seed0',
               out / 'pair' / 'robot-no_elation-seed0', out / 'pair' / 'robot-no_elation-seed1']
    proc = start_process([executable('neony_report'), *map(str, folders),
                          '--out', str(tmp_path)])
    text, _ = proc.communicate(timeout=120)
    assert proc.returncode == 0, text
    rows = json.loads((tmp_path / 'summary.json').read_text())['runs']
    assert [r['trials'] for r in rows] == [4, 4, 4]
    assert all(r['bag_complete'] for r in rows)
    assert json.loads((tmp_path / 'summary.json').read_text())['groups']['no_elation'][
        'seeds'] == 3
    assert (tmp_path / 'choices_no_elation.png').stat().st_size > 0


def test_a_killed_recorder_is_named_and_the_report_reads_its_unfinished_bag(tmp_path):
    proc, lines = _start_long_run(tmp_path)
    try:
        # A killed recorder loses at most its open chunk (max_chunk_age_s): wait for a first
        # chunk in the file (beyond the header's few hundred bytes) before killing it.
        mcap = tmp_path / 'robot-elation-seed0' / 'bag' / 'bag_0.mcap'
        deadline = time.monotonic() + 30.0
        while mcap.stat().st_size < 2048 and time.monotonic() < deadline:
            time.sleep(0.05)  # the file grows in another process: nothing to await
        assert mcap.stat().st_size >= 2048, 'no chunk written within 30 s'
        _, out = kill_child(proc, 'recorder_node')
        assert 'recorder_node (node recorder) was killed by SIGKILL' in out
        folder = tmp_path / 'robot-elation-seed0'
        report = start_process([executable('neony_report'), str(folder), '--out',
                                str(tmp_path / 'again'), '--include-unfinished'])
        text, _ = report.communicate(timeout=120)
        assert report.returncode == 0, text
        assert 'the bag is unfinished' in text
        row = json.loads((tmp_path / 'again' / 'summary.json').read_text())['runs'][0]
        assert row['finished'] is False  # the failed run, kept by --include-unfinished
        with BagReader(folder / 'bag') as reader:  # a SIGKILL loses the last second's chunk only
            assert not reader.complete
            held = reader.topics['/decision/choice'].message_count \
                if '/decision/choice' in reader.topics else 0
        assert row['bag_complete'] is False and row['trials'] == held
    finally:
        stop(proc)
