"""Run sets that survive, without a graph: --resume's plan, the set's last line, the report.

The faults themselves, through real run sets, are in test_faults.py.
"""

import csv
import json
from pathlib import Path

import pytest
from test_report import report_cli, synthetic_messages, write_run_folder
import yaml

from neony_ros.launch.resume import bag_files, plan_resume
from neony_ros.launch.spec import effective_params, Failure, RunSpec, set_end_line
from neony_ros.params import UsageError
from neony_ros.paths import default_params_file


def _spec(seed, out, epochs=4, **kw):
    return RunSpec(protocol='robot', condition='elation', seed=seed, epochs=epochs, out=str(out),
                   params_file=str(default_params_file()),
                   experimenter={'trials_per_epoch': 2, 'onset_epoch': 1}, **kw)


def _made(spec, finished=True, ended=True, bag=b'one bag'):
    """Leave ``spec``'s folder as a run leaves it: params.yaml, a bag, summary.json."""
    folder = Path(spec.out) / spec.name
    (folder / 'bag').mkdir(parents=True)
    (folder / 'params.yaml').write_text(yaml.safe_dump(effective_params(spec, folder / 'bag')))
    (folder / 'bag' / 'bag_0.mcap').write_bytes(bag)
    summary = {'run': spec.name, 'finished': finished, 'ended': ended}
    if ended:
        summary['bag_files'] = bag_files(folder / 'bag')
    (folder / 'summary.json').write_text(json.dumps(summary))
    return folder


def test_resume_keeps_only_finished_runs_whose_bag_is_the_one_their_summary_describes(tmp_path):
    specs = [_spec(k, tmp_path) for k in range(5)]
    _made(specs[0])                                # finished: kept
    _made(specs[1], finished=False)                # a failed run
    _made(specs[2], finished=False, ended=False)   # its launcher was killed
    changed = _made(specs[3])                      # finished, but its bag changed since
    (changed / 'bag' / 'bag_0.mcap').write_bytes(b'another bag')
    kept, again = plan_resume(specs)               # specs[4]: never started
    assert [s.name for s in kept] == ['robot-elation-seed0']
    assert [(s.name, why) for s, why in again] == [
        ('robot-elation-seed1', 'its summary.json says it did not finish'),
        ('robot-elation-seed2', 'its summary.json says it did not finish'),
        ('robot-elation-seed3', 'its bag is not the one its summary.json describes '
                                '(bag_0.mcap has 11 bytes, was 7)'),
        ('robot-elation-seed4', 'it has no folder yet')]
    assert all(s.force for s, _ in again)  # each replaces what its folder holds


def test_a_bag_of_the_same_size_with_other_bytes_is_not_the_bag_its_summary_describes(tmp_path):
    spec = _spec(0, tmp_path)
    folder = _made(spec, bag=b'aaaa')
    (folder / 'bag' / 'bag_0.mcap').write_bytes(b'aaab')
    _, again = plan_resume([spec])
    assert again[0][1] == ('its bag is not the one its summary.json describes (bag_0.mcap has '
                           'other bytes)')


def test_resume_refuses_a_folder_made_with_other_parameters_in_one_sentence(tmp_path):
    _made(_spec(0, tmp_path, epochs=4))
    with pytest.raises(UsageError) as info:
        plan_resume([_spec(0, tmp_path, epochs=6)])
    assert str(info.value) == (
        f'--resume: {tmp_path / "robot-elation-seed0"} was made with other parameters than this '
        'command asks for (experimenter.epochs is 4 there, 6 here); give the command that made '
        'it, or choose another --out (or --force to replace the runs).')


def test_resume_compares_parameters_but_not_where_the_bag_was_written(tmp_path):
    _made(_spec(0, tmp_path))
    # The same --out spelt relatively (the launcher's Ray engine makes it absolute): same run.
    relative = Path('..') / tmp_path.relative_to(tmp_path.anchor)
    kept, _ = plan_resume([_spec(0, Path(tmp_path.anchor) / relative)])
    assert len(kept) == 1


def test_the_launcher_refuses_resume_with_other_parameters_or_with_force(launcher, tmp_path):
    _made(_spec(0, tmp_path, epochs=4))
    base = ('--protocol', 'robot', '--condition', 'elation', '--trials-per-epoch', '2',
            '--onset-epoch', '1', '--out', tmp_path, '--resume')
    code, last = launcher(*base, '--epochs', '6')
    assert code == 2 and last.startswith(
        f'neony_launch: error: --resume: {tmp_path / "robot-elation-seed0"} was made with other '
        'parameters than this command asks for (experimenter.epochs is 4 there, 6 here)'), last
    code, last = launcher(*base, '--epochs', '4', '--force')
    assert (code, last) == (2, 'neony_launch: error: --resume keeps the finished runs and '
                               '--force replaces every run; give one of the two.')


def test_a_set_s_last_line_lists_each_failed_run_with_its_reason_without_the_nodes_output():
    failures = [Failure('robot-elation-seed0', 'robot-elation-seed0: walking_node (node '
                        'walking) was killed by SIGKILL during epoch 2 of 4; its last output:\n'
                        '[INFO] ready'),
                Failure('robot-elation-seed3', 'node(s) sim not up within 60 s.')]
    assert failures[1].line == 'robot-elation-seed3: node(s) sim not up within 60 s.'
    assert set_end_line(failures, 5) == (
        'neony_launch: 2 of 5 run(s) failed: robot-elation-seed0 (walking_node (node walking) '
        'was killed by SIGKILL during epoch 2 of 4); robot-elation-seed3 (node(s) sim not up '
        'within 60 s); the same command with --resume runs them again and keeps the finished '
        'ones.')
    assert set_end_line(failures[:1], 5, not_started=3).endswith(
        'epoch 2 of 4); 3 other run(s) stopped or never started (--fail-fast); the same '
        'command with --resume runs them again and keeps the finished ones.')


def _report_folders(tmp_path):
    """Two finished runs and one whose summary.json says it did not finish (epoch 2 of 6)."""
    folders = []
    for seed, finished in ((0, True), (1, True), (2, False)):
        msgs = synthetic_messages('elation', seed)
        if not finished:  # it stopped during its second epoch
            cut = next(k for k, (t, m) in enumerate(msgs) if t == '/experiment/epoch'
                       and m.data == 3)
            msgs = msgs[:cut]
        folder = write_run_folder(tmp_path / f'robot-elation-seed{seed}', msgs)
        (folder / 'summary.json').write_text(json.dumps({
            'run': folder.name, 'seed': seed, 'finished': finished, 'ended': True,
            'epochs_run': 6 if finished else 2, 'spec': {'epochs': 6}}))
        folders.append(folder)
    return folders


def test_the_report_leaves_out_a_run_that_did_not_finish_and_says_so_in_one_line_and_on_the_page(
        capsys, tmp_path):
    folders = _report_folders(tmp_path)
    code, out, err = report_cli(capsys, *folders, '--out', tmp_path / 'r')
    assert code == 0, err
    line = ('neony_report: left out robot-elation-seed2: its summary.json says it did not finish '
            '(it stopped during epoch 2 of 6); --include-unfinished keeps it, marked.')
    assert out.count(line) == 1, out
    rows = json.loads((tmp_path / 'r' / 'summary.json').read_text())['runs']
    assert [r['run'] for r in rows] == ['robot-elation-seed0', 'robot-elation-seed1']
    assert 'left out robot-elation-seed2' in (tmp_path / 'r' / 'index.html').read_text()


def test_include_unfinished_keeps_the_run_marked_in_every_table(capsys, tmp_path):
    folders = _report_folders(tmp_path)
    code, out, err = report_cli(capsys, *folders, '--out', tmp_path / 'r', '--include-unfinished')
    assert code == 0, err
    assert ('neony_report: 1 unfinished run(s) reported (--include-unfinished), each marked '
            'finished=False in every table: robot-elation-seed2.') in out
    for table in ('summary.csv', 'parameters.csv'):
        with open(tmp_path / 'r' / table) as stream:
            marks = {row['run']: row['finished'] for row in csv.DictReader(stream)}
        assert marks == {'robot-elation-seed0': 'True', 'robot-elation-seed1': 'True',
                         'robot-elation-seed2': 'False'}, table
    page = (tmp_path / 'r' / 'index.html').read_text()
    assert 'Counts 1 unfinished run(s) (finished=False): robot-elation-seed2.' in page  # claims
    assert 'elation (counts unfinished runs)' in page  # the parameter sets' table


def test_a_report_of_runs_none_of_which_finished_is_one_sentence_and_exit_2(capsys, tmp_path):
    unfinished = _report_folders(tmp_path)[2:]
    code, out, err = report_cli(capsys, *unfinished, '--out', tmp_path / 'r')
    assert (code, out) == (2, [])
    assert err == ['neony_report: no finished run to report: robot-elation-seed2 did not finish '
                   '(its summary.json says so); run it again (neony_launch ... --resume) or '
                   'pass --include-unfinished to report it, marked.']
    assert not (tmp_path / 'r').exists()


def test_resume_of_a_sweep_whose_runs_all_finished_runs_nothing_and_keeps_every_folder(
        launcher, tmp_path, capsys):
    grid = ({'decision.tau_min': 0.5}, {'decision.tau_min': 1.0})
    folders = [_made(_spec(0, tmp_path, grid=point)) for point in grid]
    before = [sorted((p.name, p.stat().st_mtime_ns) for p in f.rglob('*')) for f in folders]
    from neony_ros.launch import main  # the launcher fixture restores its signal handlers
    code = main(['--protocol', 'robot', '--condition', 'elation', '--epochs', '4',
                 '--trials-per-epoch', '2', '--onset-epoch', '1', '--sweep',
                 'decision.tau_min=0.5,1.0', '--out', str(tmp_path), '--resume', '--no-report'])
    out, err = capsys.readouterr()
    assert (code, err) == (0, '')
    assert out.splitlines() == ['neony_launch: --resume: 2 of 2 run(s) finished and kept '
                                '(summary.json and bag checked); 0 to run again.']
    assert [sorted((p.name, p.stat().st_mtime_ns) for p in f.rglob('*'))
            for f in folders] == before


def test_a_run_whose_launcher_was_killed_is_left_out_without_its_bag_being_read(
        capsys, tmp_path):
    finished = _report_folders(tmp_path)[:2]
    killed = tmp_path / 'robot-elation-seed3'
    (killed / 'bag').mkdir(parents=True)
    (killed / 'bag' / 'bag_0.mcap').write_bytes(b'cut short')  # not a bag the reader can read
    (killed / 'summary.json').write_text(json.dumps(  # what a run writes when it starts
        {'run': killed.name, 'finished': False, 'ended': False, 'spec': {'epochs': 6}}))
    code, out, err = report_cli(capsys, *finished, killed, '--out', tmp_path / 'r')
    assert code == 0, err
    assert ('neony_report: left out robot-elation-seed3: its summary.json says it did not finish '
            '(it has not ended: it still runs, or its launcher was stopped or killed); '
            '--include-unfinished keeps it, marked.') in out
