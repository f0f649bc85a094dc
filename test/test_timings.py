"""`make paper`'s breakdown: its steps timed, its runs summed by kind (analysis/timings.py)."""

import json
import sys

from neony_ros.analysis import timings


def _run(root, name, wall, startup, experiment, sim_s, **summary):
    folder = root / name
    folder.mkdir(parents=True)
    (folder / 'summary.json').write_text(json.dumps({
        'run': name, 'finished': True, 'wall_time_s': wall, 'startup_s': startup,
        'experiment_wall_time_s': experiment, 'sim_time_s': sim_s, **summary}))
    return folder


def test_a_timed_step_is_logged_with_its_exit_code_and_passes_it_on(tmp_path):
    log = tmp_path / 'timings.jsonl'
    code = timings.main(['stage', '--log', str(log), '--name', 'robot conditions', '--',
                         sys.executable, '-c', 'raise SystemExit(3)'])
    assert code == 3
    timings.main(['stage', '--log', str(log), '--name', 'report', '--', sys.executable, '-c',
                  'pass'])
    steps = timings.read_stages(log)
    assert [(s['stage'], s['rc']) for s in steps] == [('robot conditions', 3), ('report', 0)]
    assert all(s['wall_s'] >= 0 for s in steps)


def test_runs_are_summed_by_kind_with_start_up_experiment_after_and_physics(tmp_path):
    _run(tmp_path, 'robot-elation-seed0', 10.0, 2.0, 7.0, 100.0, protocol='robot',
         condition='elation')
    _run(tmp_path, 'robot-elation-seed1', 12.0, 2.0, 9.0, 300.0, protocol='robot',
         condition='elation')
    _run(tmp_path / 'elation_from_40', 'robot-elation-seed0', 8.0, 2.0, 5.0, 50.0,
         protocol='robot', condition='elation', spec={'experimenter': {'elation_from_epoch': 40}})
    _run(tmp_path / 'sensitivity', 'infant-walker-seed0', 3.0, 1.5, 1.0, 5.0,
         protocol='infant', grid={'decision.learning_rate': 0.3})
    kinds = {k['kind']: k for k in timings.by_kind(timings.read_runs(tmp_path), 1e-3)}
    assert sorted(kinds) == ['infant (grid)', 'robot elation', 'robot elation from epoch 40']
    elation = kinds['robot elation']
    assert elation['runs'] == 2 and elation['wall_s'] == 22.0
    assert (elation['startup_s'], elation['experiment_s'], elation['after_s']) == (4.0, 16.0,
                                                                                   2.0)
    # 400 s of sim time at the default 5 ms timestep: 80,000 steps at 1 ms each
    assert elation['steps'] == 80_000 and elation['physics_s'] == 80.0


def test_the_breakdown_names_every_step_and_kind_and_the_reports_share(tmp_path, capsys):
    _run(tmp_path, 'robot-no_elation-seed0', 6.0, 2.0, 3.0, 20.0, protocol='robot',
         condition='no_elation')
    log = tmp_path / 'timings.jsonl'
    log.write_text(json.dumps({'stage': 'robot conditions', 'wall_s': 30.0, 'rc': 0}) + '\n'
                   + json.dumps({'stage': 'report', 'wall_s': 10.0, 'rc': 0}) + '\n'
                   + json.dumps({'stage': 'sensitivity: robot grid', 'wall_s': 60.0, 'rc': 1})
                   + '\n')
    assert timings.main(['report', '--log', str(log), '--title', 'make paper',
                         str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert 'make paper: where the time went (100 s = 1.7 min over 3 steps, 1 runs)' in out
    assert 'sensitivity: robot grid' in out and '(exit 1)' in out
    assert 'robot no_elation' in out and 'physics (raw mj_step' in out
    assert 'reports: 10.0 s over 1 step(s), 10.0 % of the wall time' in out
    assert timings.main(['report', '--log', str(log), '--steps', 'sensitivity:',
                         str(tmp_path)]) == 0
    assert 'over 1 steps' in capsys.readouterr().out


def test_nothing_to_report_is_one_sentence_and_exit_2(tmp_path, capsys):
    assert timings.main(['report', '--log', str(tmp_path / 'none.jsonl'), str(tmp_path)]) == 2
    assert 'neither steps' in capsys.readouterr().err
