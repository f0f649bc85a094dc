"""chain_study's verdicts from its points' report summaries (no runs: summary.json files)."""

import json

import pytest

from neony_ros.experiments import chain_study as cs


def _write(out, point, condition, seeds, walk, none, elated_before=0.0):
    path = out / point / 'report' / 'summary.json'
    rows = json.loads(path.read_text())['runs'] if path.exists() else []
    for seed in range(seeds):
        rows.append({'condition': condition, 'seed': seed, 'after_onset_walk': walk,
                     'after_onset_none': none, 'walks_after_onset': 5,
                     'first_walk_success': None, 'q_far_walk_at_onset': -28.0,
                     'elated_before_onset': elated_before, 'elated_after_onset': 0.0,
                     'switch_epoch': None})
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({'runs': rows}))


def test_a_point_holds_only_when_both_conditions_meet_their_targets_in_8_of_10_seeds(
        tmp_path, capsys):
    _write(tmp_path, 'centre', 'no_elation', 10, walk=0.01, none=0.95)
    _write(tmp_path, 'centre', 'dynamic', 10, walk=0.7, none=0.2)
    # A point of the centre's no_elation key reads the centre's no_elation runs.
    _write(tmp_path, 'duration_trials=50', 'dynamic', 10, walk=0.1, none=0.9)
    # Elated too often before the onset: fails although both shares meet their targets.
    _write(tmp_path, 'spell_scope=global', 'dynamic', 10, walk=0.7, none=0.2,
           elated_before=0.2)
    verdicts = {v['point']: v for v in cs.table(tmp_path, 'v3')}
    assert verdicts['centre']['holds'] and verdicts['centre']['dynamic_seeds'] == 10
    assert not verdicts['duration_trials=50']['holds']
    assert verdicts['duration_trials=50']['no_elation_seeds'] == 10
    assert not verdicts['spell_scope=global']['holds']
    out = capsys.readouterr().out
    assert 'tau_gain=6: not run' in out and 'centre: no_elation none >= 0.8 in 10 of 10' in out


@pytest.mark.parametrize('grid', sorted(cs.GRIDS))
def test_each_grid_is_its_centre_with_one_change_a_point_and_no_elation_runs_once_a_key(grid):
    centre, variations = cs.GRIDS[grid]
    points = cs.points(grid)
    assert points['centre'] == centre
    for name, point in points.items():
        assert {k: v for k, v in point.items() if centre.get(k) != v} == \
            {k: v for k, v in variations[name].items() if centre.get(k) != v}
    plan = cs.plan(grid)
    with_no_elation = [name for name, conditions, _ in plan if 'no_elation' in conditions]
    assert len(with_no_elation) == len({cs.no_elation_key(p) for p in points.values()})


def test_earlier_grids_name_the_skill_they_ran_on_so_that_new_defaults_do_not_change_them():
    from neony_ros.model.walking import WalkingConfig
    v1, v2 = cs.points('v1')['centre'], cs.points('v2')['centre']
    assert v1['walking.stepping_prior'] == 0.0 and v1['walking.practice_exponent'] == 1.0
    assert v1['walking.practice_walks'] == 200.0 and v1['walking.learning_rate'] == 0.2
    assert v2['walking.stepping_prior'] == 20.0 and v2['walking.learning_rate'] == 0.2
    # The grid make chain runs is on the defaults: it names no skill parameter at its centre.
    assert not any(k.startswith('walking.') for k in cs.points(cs.GRID)['centre'])
    defaults = WalkingConfig()
    assert (defaults.stepping_prior, defaults.learning_rate) == (30.0, 0.1)


def test_a_point_not_in_the_grid_is_refused_in_one_sentence(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        cs.main(['--out', str(tmp_path), '--grid', 'v2', '--points', 'practice_walks=400'])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert 'no point practice_walks=400 in grid v2' in err and 'usage' not in err


def test_the_markdown_table_gives_every_point_of_the_grid_run_or_not(tmp_path):
    _write(tmp_path, 'centre', 'no_elation', 10, walk=0.01, none=0.95)
    _write(tmp_path, 'centre', 'dynamic', 10, walk=0.7, none=0.2)
    rows = cs.markdown(tmp_path, 'v3').splitlines()[2:]
    assert len(rows) == len(cs.points('v3'))
    centre = rows[0].split(' | ')
    assert centre[0] == '| `centre`' and centre[1] == '10 of 10 (0.95-0.95)'
    assert centre[2] == '10 of 10 (0.70-0.70)' and rows[0].endswith('| **yes** |')
    assert rows[1] == '| `tau_gain=6` | not run | | | | | | |'
