"""Every neony_launch option is honoured or refused in every mode: one table says which.

``neony_ros.launch.cli.OPTION_MODES`` names the mode of each option that belongs to one mode
(experiment runs with ``--protocol``, or the quick look); the parser's help and these tests
read it. Given in the other mode, such an option would be ignored, so it is refused with one
sentence and exit 2, before anything starts.
"""


import pytest

from neony_ros.launch.cli import make_parser, OPTION_MODES, QUICK, RUNS

# A value each option accepts (None: a flag).
SAMPLE = {'condition': 'elation', 'group': 'non_walker', 'seeds': '3', 'seed0': '2',
          'epochs': '4', 'trials_per_epoch': '5', 'onset_epoch': '1', 'elation_from_epoch': '1',
          'sweep': 'decision.tau_min=0.5,1', 'jobs': '2', 'engine': 'local',
          'ray_address': '127.0.0.1:6379', 'compose': None, 'no_report': None,
          'resume': None, 'fail_fast': None,
          'trials': '5', 'seed': '1', 'nodes': 'sim_node'}




def _flag(name):
    return '--' + name.replace('_', '-')


def test_the_table_names_options_the_parser_has_and_each_has_a_sample():
    dests = {a.dest for a in make_parser()._actions}
    assert set(OPTION_MODES) <= dests
    assert set(SAMPLE) == set(OPTION_MODES)


@pytest.mark.parametrize('name', sorted(n for n, m in OPTION_MODES.items() if m == RUNS))
def test_an_experiment_runs_option_is_refused_by_the_quick_look(launcher, tmp_path, name):
    value = [] if SAMPLE[name] is None else [SAMPLE[name]]
    code, line = launcher('--trials', '5', _flag(name), *value, '--out', tmp_path)
    assert code == 2
    assert line.startswith(f'neony_launch: error: {_flag(name)} belongs to experiment runs'), line
    assert list(tmp_path.iterdir()) == [], 'nothing is written'


@pytest.mark.parametrize('name', sorted(n for n, m in OPTION_MODES.items() if m == QUICK))
def test_a_quick_look_option_is_refused_by_experiment_runs(launcher, tmp_path, name):
    code, line = launcher('--protocol', 'robot', _flag(name), SAMPLE[name], '--out', tmp_path)
    assert code == 2
    assert line.startswith(f'neony_launch: error: {_flag(name)} belongs to the quick look'), line
    assert list(tmp_path.iterdir()) == [], 'nothing is written'


def test_the_help_says_the_mode_of_each_one_mode_option():
    text = ' '.join(make_parser().format_help().split())
    for name, mode in OPTION_MODES.items():
        assert f'[{"experiment runs" if mode == RUNS else "quick look"}]' in text
    helps = {a.dest: a.help for a in make_parser()._actions}
    for name, mode in OPTION_MODES.items():
        assert helps[name].endswith('[experiment runs]' if mode == RUNS else '[quick look]'), name
