"""neony_launch --sweep: the grid's runs, their names and params, the report's pools, bad input."""

import csv
import io
import json
from pathlib import Path
import signal
import sys

import pytest
from test_launch import run_launcher, SHORT
from test_report import synthetic_run
import yaml

from neony_ros import launch
from neony_ros.analysis.report import write_figures
from neony_ros.launch import build_specs, effective_params, make_parser, params_header

GRID = ('--sweep', 'decision.tau_min=0.5,1.0', '--sweep', 'decision.tau_gain=10,20')


def specs_of(*argv, out='runs'):
    parser = make_parser()
    args, _ = parser.parse_known_args(list(argv))
    args.out = Path(out)
    return build_specs(args, parser)


def test_a_sweep_runs_every_condition_and_seed_at_every_grid_point():
    specs = specs_of('--protocol', 'robot', '--condition', 'elation', '--condition',
                     'no_elation', '--seeds', '2', *GRID)
    assert len(specs) == 2 * 2 * 4
    assert len({s.name for s in specs}) == len(specs)
    assert [s.name for s in specs[:8]] == [
        f'robot-elation-tau_min={m},tau_gain={g}-seed{k}'
        for m in ('0.5', '1') for g in ('10', '20') for k in (0, 1)]
    assert {tuple(s.grid.items()) for s in specs} == {
        (('decision.tau_min', m), ('decision.tau_gain', g))
        for m in (0.5, 1.0) for g in (10.0, 20.0)}


def test_a_grid_point_is_in_the_run_params_file_and_its_header(tmp_path):
    spec = specs_of('--protocol', 'robot', '--set', 'walking.step_budget=2', *GRID)[3]
    decision = effective_params(spec, tmp_path / 'bag')['decision']['ros__parameters']
    assert (decision['tau_min'], decision['tau_gain']) == (1.0, 20.0)
    header = params_header(spec)
    assert header.startswith('#') and 'tau_min=1,tau_gain=20' in header
    text = header + yaml.safe_dump(effective_params(spec, tmp_path / 'bag'))
    assert yaml.safe_load(text)['walking']['ros__parameters']['step_budget'] == 2


def test_without_a_sweep_the_runs_are_named_and_built_as_before():
    specs = specs_of('--protocol', 'robot', '--condition', 'elation', '--seeds', '2')
    assert [s.name for s in specs] == ['robot-elation-seed0', 'robot-elation-seed1']
    assert all(s.grid == {} for s in specs)
    assert params_header(specs[0]) == ''


def test_two_nodes_sharing_a_parameter_name_are_told_apart_in_the_name():
    specs = specs_of('--protocol', 'robot', '--sweep', 'walking.learning_rate=0.1,0.2',
                     '--sweep', 'decision.learning_rate=0.3')
    assert specs[0].name == ('robot-no_elation-walking.learning_rate=0.1,'
                             'decision.learning_rate=0.3-seed0')


@pytest.fixture
def launcher_signals():
    """Give the test process its Ctrl-C and SIGTERM handlers back (main() takes them)."""
    saved = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    yield
    for sig, handler in saved.items():
        signal.signal(sig, handler)


@pytest.mark.parametrize('argv, sentence', [
    (['--sweep', 'decison.tau_min=0.5,1'],
     "--sweep decison.tau_min=0.5,1: 'decison' is not a node of the graph; nodes: sim, "),
    (['--sweep', 'decision.tau_mni=0.5,1'],
     "--sweep decision.tau_mni=0.5,1: node 'decision' has no parameter 'tau_mni'; its "
     'parameters are '),
    (['--sweep', 'decision.tau_min=0.5,0'],
     "--sweep decision.tau_min=0.5,0: parameter 'tau_min' is 0.0, below 0.001; allowed: "),
    (['--sweep', 'decision.tau_min=fast,1'], "parameter 'tau_min' must be a number"),
    (['--sweep', 'decision.tau_min='],
     '--sweep decision.tau_min=: a value is empty; give the values as V1,V2,...'),
    (['--sweep', 'decision.tau_min=0.5,,1'], 'a value is empty'),
    (['--set', 'decision.tau_min=0.5', '--sweep', 'decision.tau_min=1,2'],
     '--sweep decision.tau_min=1,2: decision.tau_min is also fixed by --set; give it with '
     'one of the two.'),
    (['--sweep', 'decision.tau_min=1', '--sweep', 'decision.tau_min=2'],
     'decision.tau_min is swept twice; give all its values in one --sweep.'),
    (['--sweep', 'decision.tau_min=1,1.0'], 'the value 1 is given twice'),
    (['--sweep', 'decision.seed=1,2'],
     'decision.seed is set by --seeds and --seed0 for each run; sweep it there'),
    (['--sweep', 'experimenter.condition=elation'], 'is set by --condition for each run'),
    (['--sweep', 'tau_min=1,2'], "--sweep wants NODE.PARAM=V1,V2,... (e.g. "
                                 "decision.tau_min=0.5,1.0), got 'tau_min=1,2'."),
    (['--set', 'decision.tau_mni=1'],
     "--set decision.tau_mni=1: node 'decision' has no parameter 'tau_mni'"),
    (['--engine', 'spark'], "--engine is 'spark'; allowed: local, ray."),
    (['--ray-address', '127.0.0.1:6379'], '--ray-address belongs to --engine ray.'),
])
def test_bad_sweeps_and_engines_are_one_sentence_and_exit_2(argv, sentence, capsys, tmp_path,
                                                            launcher_signals):
    with pytest.raises(SystemExit) as info:
        launch.main(['--protocol', 'robot', '--out', str(tmp_path), *argv])
    assert info.value.code == 2
    said = capsys.readouterr().err.strip().splitlines()[-1]
    assert said.startswith('neony_launch: error: ') and sentence in said, said
    assert said.endswith('.') and not list(tmp_path.iterdir())


def test_engine_ray_without_ray_installed_says_how_to_install_it(capsys, tmp_path,
                                                                monkeypatch, launcher_signals):
    monkeypatch.setitem(sys.modules, 'ray', None)  # what `import ray` meets without the extra
    for name in launch.RAY_LOCAL_ENV:  # main() sets them before it imports Ray: undo after
        monkeypatch.setenv(name, '0')
    with pytest.raises(SystemExit) as info:
        launch.main(['--protocol', 'robot', '--engine', 'ray', '--out', str(tmp_path)])
    assert info.value.code == 2
    said = capsys.readouterr().err.strip().splitlines()[-1]
    assert said == ("neony_launch: error: --engine ray needs Ray, which is not installed: "
                    "pip install '.[ray]' in the source tree (Ray 2.61.0).")


def test_sweep_belongs_to_experiment_runs(capsys, launcher_signals):
    with pytest.raises(SystemExit) as info:
        launch.main(['--trials', '3', '--sweep', 'decision.tau_min=1,2'])
    assert info.value.code == 2
    assert '--sweep belongs to experiment runs' in capsys.readouterr().err


def _swept(condition, seed, **grid):
    run = synthetic_run(condition, seed)
    run.extra = {'grid': grid}
    return run


def test_the_report_pools_a_sweep_by_condition_and_grid_point(tmp_path):
    runs = [_swept(c, k, **{'decision.tau_min': m}) for c in ('elation', 'no_elation')
            for m in (0.5, 2.0) for k in (0, 1)]
    written = write_figures(runs, tmp_path)
    groups = json.loads((tmp_path / 'summary.json').read_text())['groups']
    assert list(groups) == ['no_elation tau_min=0.5', 'elation tau_min=0.5',
                            'no_elation tau_min=2', 'elation tau_min=2']
    assert groups['elation tau_min=2']['seeds'] == 2
    assert groups['elation tau_min=2']['grid'] == {'decision.tau_min': 2.0}
    assert groups['elation tau_min=2']['condition'] == 'elation'
    with open(tmp_path / 'summary.csv') as stream:
        rows = list(csv.DictReader(stream))
    assert [r['grid'] for r in rows] == ['tau_min=0.5'] * 2 + ['tau_min=2'] * 2 + [
        'tau_min=0.5'] * 2 + ['tau_min=2'] * 2
    assert tmp_path / 'choices_elation_tau_min=2.png' in written
    assert (tmp_path / 'conditions.png').stat().st_size > 0


def test_a_report_without_a_sweep_has_no_grid_column_and_pools_by_condition(tmp_path):
    write_figures([synthetic_run('elation', k) for k in (0, 1)], tmp_path)
    with open(tmp_path / 'summary.csv') as stream:
        assert 'grid' not in next(csv.reader(stream))
    groups = json.loads((tmp_path / 'summary.json').read_text())['groups']
    assert list(groups) == ['elation'] and 'grid' not in groups['elation']


def test_a_swept_run_set_on_the_local_pool_writes_one_folder_per_grid_point(tmp_path):
    code, out = run_launcher(*SHORT, '--condition', 'no_elation', '--jobs', '2',
                             '--sweep', 'decision.tau_min=0.5,2', '--out', str(tmp_path))
    assert code == 0, out
    names = ['robot-no_elation-tau_min=0.5-seed0', 'robot-no_elation-tau_min=2-seed0']
    for name, value in zip(names, (0.5, 2.0)):
        folder = tmp_path / name
        summary = json.loads((folder / 'summary.json').read_text())
        assert summary['finished'] and summary['bag_complete'] and summary['trials'] == 4
        assert summary['grid'] == {'decision.tau_min': value}
        params = (folder / 'params.yaml').read_text()
        assert params.startswith('# neony_launch --sweep grid point: tau_min=')
        assert yaml.safe_load(params)['decision']['ros__parameters']['tau_min'] == value
    # The set's report (neony_report's write_report) pools the runs by grid point.
    groups = json.loads((tmp_path / 'report' / 'summary.json').read_text())['groups']
    assert list(groups) == ['no_elation tau_min=0.5', 'no_elation tau_min=2']
    assert (tmp_path / 'report' / 'choices_no_elation_tau_min=2.png').exists()


def test_a_sweep_of_many_points_keeps_every_point_in_the_tables_and_says_what_figures_show(
        tmp_path):
    runs = [_swept('elation', 0, **{'decision.tau_min': 0.5 + k}) for k in range(13)]
    said = []
    write_figures(runs, tmp_path, log=said.append)
    assert said == ['neony_report: 13 grid points: the side-by-side figures show the first 12; '
                    'every point has its choices_*.png and its rows in summary.csv and '
                    'summary.json.']
    assert len(list(tmp_path.glob('choices_*.png'))) == 13
    assert len(json.loads((tmp_path / 'summary.json').read_text())['groups']) == 13


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def _two_runs(progress):
    progress.event({'run': 'a', 'epoch': 1, 'epochs': 2})
    progress.event({'run': 'a', 'epoch': 2, 'epochs': 2})
    progress.finish_run('a', 2)
    progress.event({'run': 'b', 'epoch': 1, 'epochs': 2})
    progress.finish_run('b', 2)


def test_progress_is_a_line_per_run_start_in_a_log_and_a_bar_on_a_terminal():
    from types import SimpleNamespace

    from neony_ros.launch.pool import Progress
    specs = [SimpleNamespace(name='a', epochs=2), SimpleNamespace(name='b', epochs=2)]
    log = io.StringIO()
    _two_runs(Progress(specs, stream=log))
    lines = log.getvalue().splitlines()
    assert [line.split(' | ETA')[0] for line in lines] == [  # not a line per epoch
        'neony_launch: runs 0/2 | a epoch 1/2', 'neony_launch: runs 1/2 | b epoch 1/2']
    terminal = _Terminal()
    _two_runs(Progress(specs, stream=terminal))
    shown = terminal.getvalue()
    assert '1/4 epochs | runs 0/2 | a epoch 2/2' in shown
    assert shown.rstrip().endswith('4/4 epochs | runs 1/2 | b epoch 1/2 | ETA 00:00')
